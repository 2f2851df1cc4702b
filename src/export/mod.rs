//! Learned rule bases for other fuzzy tools and for people: fuzzylite's
//! FLL ([`fll`]), IEC 61131-7 FCL ([`fcl`]) and a readable text form
//! ([`text`]).
//!
//! All three start from the same [`Database`]: the distinct input terms the
//! rules use, labelled per variable (`L1`, `L2`, … in increasing order of
//! their points), and the distinct output values (`V1`, `V2`, … in
//! increasing order). The paper learns the number of labels of each
//! variable; the database counts them. A term that spans its variable's
//! whole universe means the rule ignores that variable: it gets no label
//! and the rule leaves the variable out (membership is 1 on every clamped
//! input, so leaving it out changes no output).

pub mod fcl;
pub mod fll;
pub mod rows;
pub mod text;

use crate::fuzzy::{Conjunction, RuleBase, Trapezoid};
use crate::problem::Variable;

/// One input variable's labels.
#[derive(Debug, Clone, PartialEq)]
pub struct InputLabels {
    /// The variable.
    pub variable: Variable,
    /// Distinct terms in label order: `terms[i]` is label `L{i+1}`.
    pub terms: Vec<Trapezoid>,
    /// Rules that ignore this variable.
    pub ignored_by: usize,
}

/// One output variable's distinct values.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputValues {
    /// The variable.
    pub variable: Variable,
    /// Distinct values in increasing order: `values[i]` is `V{i+1}`.
    pub values: Vec<f64>,
}

/// One rule in labels.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledRule {
    /// Per input, the index of its term in [`InputLabels::terms`], or
    /// `None` when the rule ignores the input.
    pub antecedent: Vec<Option<usize>>,
    /// Per output, the index of its value in [`OutputValues::values`].
    pub consequent: Vec<usize>,
}

/// A rule base as labelled terms and values.
#[derive(Debug, Clone, PartialEq)]
pub struct Database {
    /// Labels of each input, in input order.
    pub inputs: Vec<InputLabels>,
    /// Values of each output, in output order.
    pub outputs: Vec<OutputValues>,
    /// The rules, in rule-base order.
    pub rules: Vec<LabelledRule>,
    /// The conjunction of the rule base.
    pub conjunction: Conjunction,
}

fn term_key(t: &Trapezoid) -> [f64; 4] {
    [t.b, t.c, t.a, t.d]
}

fn cmp_terms(x: &Trapezoid, y: &Trapezoid) -> std::cmp::Ordering {
    let (kx, ky) = (term_key(x), term_key(y));
    kx.iter()
        .zip(&ky)
        .map(|(a, b)| a.total_cmp(b))
        .find(|o| o.is_ne())
        .unwrap_or(std::cmp::Ordering::Equal)
}

impl Database {
    /// Labels the terms and values of `rb`.
    pub fn new(rb: &RuleBase) -> Self {
        let inputs: Vec<InputLabels> = rb
            .inputs
            .iter()
            .enumerate()
            .map(|(j, v)| {
                let mut terms: Vec<Trapezoid> = rb
                    .rules
                    .iter()
                    .map(|r| r.antecedent[j])
                    .filter(|t| !t.spans(v))
                    .collect();
                terms.sort_by(cmp_terms);
                terms.dedup();
                let ignored_by = rb.rules.iter().filter(|r| r.antecedent[j].spans(v)).count();
                InputLabels {
                    variable: v.clone(),
                    terms,
                    ignored_by,
                }
            })
            .collect();
        let outputs: Vec<OutputValues> = rb
            .outputs
            .iter()
            .enumerate()
            .map(|(k, v)| {
                let mut values: Vec<f64> = rb.rules.iter().map(|r| r.consequent[k]).collect();
                values.sort_by(f64::total_cmp);
                values.dedup();
                OutputValues {
                    variable: v.clone(),
                    values,
                }
            })
            .collect();
        let rules = rb
            .rules
            .iter()
            .map(|r| LabelledRule {
                antecedent: r
                    .antecedent
                    .iter()
                    .zip(&inputs)
                    .map(|(t, l)| {
                        if t.spans(&l.variable) {
                            None
                        } else {
                            l.terms.binary_search_by(|x| cmp_terms(x, t)).ok()
                        }
                    })
                    .collect(),
                consequent: r
                    .consequent
                    .iter()
                    .zip(&outputs)
                    .map(|(y, o)| {
                        o.values
                            .binary_search_by(|x| x.total_cmp(y))
                            .unwrap_or_default()
                    })
                    .collect(),
            })
            .collect();
        Self {
            inputs,
            outputs,
            rules,
            conjunction: rb.conjunction,
        }
    }

    /// `(variable, label)` of each input rule `r` uses, in input order.
    pub fn uses<'a>(&'a self, r: &LabelledRule) -> Vec<(&'a str, String)> {
        r.antecedent
            .iter()
            .zip(&self.inputs)
            .filter_map(|(t, l)| t.map(|i| (l.variable.name.as_str(), Self::input_label(i))))
            .collect()
    }

    /// `(variable, label, value)` of each output of rule `r`.
    pub fn sets<'a>(&'a self, r: &LabelledRule) -> Vec<(&'a str, String, f64)> {
        r.consequent
            .iter()
            .zip(&self.outputs)
            .map(|(&i, o)| (o.variable.name.as_str(), Self::output_label(i), o.values[i]))
            .collect()
    }

    /// Rule `r` as identifier clauses `<variable> <is> <label>`: its inputs
    /// (the first input `is any` when it ignores them all, see
    /// [`Self::has_rule_without_inputs`]) and its outputs.
    pub fn clauses(&self, r: &LabelledRule, is: &str) -> (Vec<String>, Vec<String>) {
        let mut inputs: Vec<String> = self
            .uses(r)
            .iter()
            .map(|(v, l)| format!("{} {is} {l}", identifier(v)))
            .collect();
        if inputs.is_empty() {
            inputs.push(format!(
                "{} {is} {ANY}",
                identifier(&self.inputs[0].variable.name)
            ));
        }
        let outputs = self
            .sets(r)
            .iter()
            .map(|(v, l, _)| format!("{} {is} {l}", identifier(v)))
            .collect();
        (inputs, outputs)
    }

    /// Whether some rule ignores every input (FLL and FCL then need an
    /// `any` term: a rule must name at least one input).
    pub fn has_rule_without_inputs(&self) -> bool {
        self.rules
            .iter()
            .any(|r| r.antecedent.iter().all(Option::is_none))
    }

    /// The label of input term `i` (`L1` for the first).
    pub fn input_label(i: usize) -> String {
        format!("L{}", i + 1)
    }

    /// The label of output value `i` (`V1` for the first).
    pub fn output_label(i: usize) -> String {
        format!("V{}", i + 1)
    }
}

/// The term, on the first input's whole universe, of a rule that ignores
/// every input (FLL and FCL need an antecedent).
pub const ANY: &str = "any";

/// The export formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// fuzzylite's FuzzyLite Language.
    Fll,
    /// IEC 61131-7 Fuzzy Control Language.
    Fcl,
    /// The readable database and rule base.
    Text,
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "fll" => Ok(Self::Fll),
            "fcl" => Ok(Self::Fcl),
            "text" => Ok(Self::Text),
            other => Err(format!("expected fll, fcl or text, got `{other}`")),
        }
    }
}

/// What is exported besides the rules: a name and a one-line description.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// Engine / function-block name (an identifier).
    pub name: String,
    /// What the rule base is (problem, δ, seed, rules).
    pub description: String,
    /// How the inputs are computed from the sensors, one line each
    /// ([`crate::sim::perception::summary`]); written as comments at the
    /// top of the FLL and FCL files (none: no comment).
    pub perception: Vec<String>,
}

/// Writes `rb` in `format`.
pub fn export(rb: &RuleBase, header: &Header, format: Format) -> String {
    let db = Database::new(rb);
    match format {
        Format::Fll => fll::write(&db, header),
        Format::Fcl => fcl::write(&db, header),
        Format::Text => text::write(&db, header),
    }
}

/// A name usable as an identifier in FLL and FCL: ASCII letters, digits and
/// `_`, not starting with a digit.
pub fn identifier(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    s
}

/// A number as the shortest text that reads back to the same `f64`.
pub(crate) fn num(x: f64) -> String {
    if x == 0.0 {
        // No "-0".
        "0".into()
    } else {
        format!("{x}")
    }
}

#[cfg(test)]
pub(crate) mod tests;
