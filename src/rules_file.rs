//! `rules.json`: a rule base with the configuration and seed that made
//! it, its validation on reading, and the [`RuleBase`] it drives.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::fitness::Evaluator;
use crate::fuzzy::{Conjunction, FuzzyRule, RuleBase, Trapezoid};
use crate::genome::ScoredRule;
use crate::input::{InputError, read_input};
use crate::problem::{Role, Variable};

/// The most rules a `rules.json` may hold (the default grid has 27,360
/// examples, and every learned rule covers at least one).
pub const MAX_RULES: usize = 100_000;

/// Format tag of `rules.json`.
pub const RULES_FORMAT: &str = "fuzzy-irl/rules/1";

/// One input term of a rule: the trapezoid of Fig. 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputTerm {
    /// Variable name.
    pub variable: String,
    /// Left foot (eq. 4).
    pub a: f64,
    /// Left shoulder.
    pub b: f64,
    /// Right shoulder.
    pub c: f64,
    /// Right foot (eq. 5).
    pub d: f64,
}

impl InputTerm {
    /// The term of `variable` with the points of `t`.
    pub fn new(variable: &str, t: Trapezoid) -> Self {
        Self {
            variable: variable.to_string(),
            a: t.a,
            b: t.b,
            c: t.c,
            d: t.d,
        }
    }
}

/// One crisp consequent of a rule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutputValue {
    /// Variable name.
    pub variable: String,
    /// The crisp value.
    pub value: f64,
}

/// One rule as written to `rules.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RuleRecord {
    /// One term per input variable, in variable order; a term spanning the
    /// whole universe means the rule ignores that variable.
    pub inputs: Vec<InputTerm>,
    /// One crisp value per output variable.
    pub outputs: Vec<OutputValue>,
    /// Examples this rule newly covered when committed.
    pub ff: u32,
    /// ASF, eq. (7).
    pub asf: f64,
    /// The grid-index genome (b, c per variable).
    pub genes: Vec<u16>,
}

/// The content of `rules.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RulesFile {
    /// [`RULES_FORMAT`].
    pub format: String,
    /// The problem learned.
    pub problem: String,
    /// The seed of the run.
    pub seed: u64,
    /// δ of the run.
    pub delta: f64,
    /// Number of islands K.
    pub islands: usize,
    /// Whether every example is covered.
    pub complete: bool,
    /// Number of examples.
    pub examples_total: usize,
    /// Number covered by the rules.
    pub examples_covered: usize,
    /// The variables (inputs, then outputs).
    pub variables: Vec<Variable>,
    /// The rules, in the order they were committed.
    pub rules: Vec<RuleRecord>,
    /// The configuration that made them.
    pub config: Config,
}

impl RulesFile {
    /// Decodes committed genomes into the file's records.
    pub fn new(
        problem: &str,
        config: &Config,
        eval: &Evaluator,
        inputs: &[Variable],
        outputs: &[Variable],
        rules: &[ScoredRule],
        examples_covered: usize,
    ) -> Self {
        let layout = eval.layout();
        let records = rules
            .iter()
            .map(|r| RuleRecord {
                inputs: inputs
                    .iter()
                    .enumerate()
                    .map(|(j, v)| {
                        let (b, c) = layout.input_range(&r.genes, j);
                        InputTerm::new(&v.name, Trapezoid::from_grid(v, b, c))
                    })
                    .collect(),
                outputs: outputs
                    .iter()
                    .enumerate()
                    .map(|(k, v)| OutputValue {
                        variable: v.name.clone(),
                        value: v.value(layout.output_index(&r.genes, k)),
                    })
                    .collect(),
                ff: r.ff,
                asf: r.asf,
                genes: r.genes.clone(),
            })
            .collect();
        let examples_total = eval.examples().len();
        Self {
            format: RULES_FORMAT.into(),
            problem: problem.into(),
            seed: config.seed,
            delta: config.delta,
            islands: config.islands.count,
            complete: examples_covered == examples_total,
            examples_total,
            examples_covered,
            variables: inputs.iter().chain(outputs).cloned().collect(),
            rules: records,
            config: config.clone(),
        }
    }
}

/// An error in a `rules.json`: which file, which field, why.
pub type RulesError = InputError;

impl RulesFile {
    /// Reads and checks a `rules.json`.
    pub fn load(path: &Path) -> Result<Self, RulesError> {
        let (file, text) = read_input(path, crate::input::Limit::JSON)?;
        Self::from_json_str(&text, &file)
    }

    /// Parses and checks the text of a `rules.json` read from `file`.
    pub fn from_json_str(text: &str, file: &str) -> Result<Self, RulesError> {
        let rules: RulesFile = serde_json::from_str(text).map_err(|e| RulesError::Parse {
            file: file.into(),
            message: format!("not a fuzzy-irl rules file: {e}"),
        })?;
        rules.validate(file)?;
        Ok(rules)
    }

    /// Checks the format tag, the variables and every rule's terms.
    pub fn validate(&self, file: &str) -> Result<(), RulesError> {
        let bad = |field: String, reason: String| RulesError::Invalid {
            file: file.into(),
            field,
            reason,
        };
        if self.format != RULES_FORMAT {
            return Err(bad(
                "format".into(),
                format!("expected {RULES_FORMAT:?}, got {:?}", self.format),
            ));
        }
        self.config
            .validate(&format!("{file} (field `config`)"))
            .map_err(|e| bad("config".into(), e.to_string()))?;
        for (i, v) in self.variables.iter().enumerate() {
            v.check()
                .map_err(|(f, e)| bad(format!("variables[{i}].{f}"), format!("expected {e}")))?;
        }
        // The file names its inputs: they are its own configuration's, in
        // its order (a rule base of other inputs reads other quantities).
        if self.variables != self.config.variables {
            let names = |vs: &[Variable]| {
                vs.iter()
                    .map(|v| v.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            return Err(bad(
                "variables".into(),
                format!(
                    "expected the variables of the file's own `config` ({}), with their universes and precisions, got {}",
                    names(&self.config.variables),
                    names(&self.variables)
                ),
            ));
        }
        let inputs = Variable::of_role(&self.variables, Role::Input);
        let outputs = Variable::of_role(&self.variables, Role::Output);
        if inputs.is_empty() || outputs.is_empty() {
            return Err(bad(
                "variables".into(),
                "expected at least one input and one output".into(),
            ));
        }
        if self.rules.len() > MAX_RULES {
            return Err(bad(
                "rules".into(),
                format!(
                    "expected at most {MAX_RULES} rules, got {}",
                    self.rules.len()
                ),
            ));
        }
        for (r, rule) in self.rules.iter().enumerate() {
            check_rule(r, rule, (&inputs, &outputs))
                .map_err(|(field, reason)| bad(field, reason))?;
        }
        Ok(())
    }

    /// The rule base for inference.
    pub fn rule_base(&self, conjunction: Conjunction) -> RuleBase {
        RuleBase {
            inputs: Variable::of_role(&self.variables, Role::Input),
            outputs: Variable::of_role(&self.variables, Role::Output),
            rules: self
                .rules
                .iter()
                .map(|r| FuzzyRule {
                    antecedent: r
                        .inputs
                        .iter()
                        .map(|t| Trapezoid {
                            a: t.a,
                            b: t.b,
                            c: t.c,
                            d: t.d,
                        })
                        .collect(),
                    consequent: r.outputs.iter().map(|o| o.value).collect(),
                })
                .collect(),
            conjunction,
        }
    }
}

/// Checks rule `r` against the file's `inputs` and `outputs`: its terms'
/// variables and order, its values in their universes; `Err(field,
/// reason)`.
fn check_rule(
    r: usize,
    rule: &RuleRecord,
    (inputs, outputs): (&[Variable], &[Variable]),
) -> Result<(), (String, String)> {
    if rule.inputs.len() != inputs.len() {
        return Err((
            format!("rules[{r}].inputs"),
            format!("expected {} terms, got {}", inputs.len(), rule.inputs.len()),
        ));
    }
    for (j, (t, v)) in rule.inputs.iter().zip(inputs).enumerate() {
        let field = format!("rules[{r}].inputs[{j}]");
        if t.variable != v.name {
            return Err((
                field,
                format!("expected variable `{}`, got `{}`", v.name, t.variable),
            ));
        }
        // The feet may lie beyond the universe (a refined rule's
        // widened term); the shoulders may not.
        let ordered = [t.a, t.b, t.c, t.d].iter().all(|x| x.is_finite())
            && t.a <= t.b
            && v.lower <= t.b
            && t.b <= t.c
            && t.c <= v.upper
            && t.c <= t.d;
        if !ordered {
            return Err((
                field,
                format!(
                    "expected a <= b <= c <= d with lower <= b and c <= upper in [{}, {}], got a={} b={} c={} d={}",
                    v.lower, v.upper, t.a, t.b, t.c, t.d
                ),
            ));
        }
    }
    if rule.outputs.len() != outputs.len() {
        return Err((
            format!("rules[{r}].outputs"),
            format!(
                "expected {} values, got {}",
                outputs.len(),
                rule.outputs.len()
            ),
        ));
    }
    for (k, (o, v)) in rule.outputs.iter().zip(outputs).enumerate() {
        let field = format!("rules[{r}].outputs[{k}]");
        if o.variable != v.name {
            return Err((
                field,
                format!("expected variable `{}`, got `{}`", v.name, o.variable),
            ));
        }
        if !(o.value.is_finite() && v.lower <= o.value && o.value <= v.upper) {
            return Err((
                field,
                format!(
                    "expected a value in [{}, {}], got {}",
                    v.lower, v.upper, o.value
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fitness::EvaluatorKind;
    use crate::problem::Problem;

    fn file() -> RulesFile {
        let config = crate::fitness::tests::small_config();
        let wf = config.problem();
        let eval = Evaluator::build(wf.clone(), config.delta, EvaluatorKind::Grid).unwrap();
        let rule = ScoredRule {
            genes: eval.seed_genome(123),
            ff: 1,
            asf: 0.5,
        };
        RulesFile::new(
            wf.name(),
            &config,
            &eval,
            wf.inputs(),
            wf.outputs(),
            &[rule],
            1,
        )
    }

    fn field(f: &RulesFile) -> String {
        match f.validate("r.json") {
            Err(RulesError::Invalid { field, .. }) => field,
            other => panic!("expected Invalid, got {other:?}"),
        }
    }

    #[test]
    fn a_written_file_validates_and_round_trips() {
        let f = file();
        f.validate("r.json").unwrap();
        let back: RulesFile = serde_json::from_str(&serde_json::to_string(&f).unwrap()).unwrap();
        assert_eq!(back, f);
        let rb = f.rule_base(Conjunction::Product);
        assert_eq!(rb.rules.len(), 1);
        assert_eq!(rb.inputs.len(), 4);
    }

    #[test]
    fn validation_names_the_bad_field() {
        let mut f = file();
        f.format = "other".into();
        assert_eq!(field(&f), "format");
        let mut f = file();
        f.rules[0].inputs[2].b = f.rules[0].inputs[2].d + 1.0;
        assert_eq!(field(&f), "rules[0].inputs[2]");
        let mut f = file();
        f.rules[0].outputs[1].value = 7.0;
        assert_eq!(field(&f), "rules[0].outputs[1]");
        let mut f = file();
        f.rules[0].inputs.pop();
        assert_eq!(field(&f), "rules[0].inputs");
        let mut f = file();
        f.rules[0].outputs[0].variable = "speed".into();
        assert_eq!(field(&f), "rules[0].outputs[0]");
    }

    #[test]
    fn a_file_whose_inputs_are_not_its_configurations_is_refused() {
        // One input fewer than the configuration has (its rules' terms
        // too), and the configuration's inputs in another universe.
        let mut fewer = file();
        fewer.variables.remove(1);
        for r in &mut fewer.rules {
            r.inputs.remove(1);
        }
        let mut wider = file();
        wider.variables[0].upper += wider.variables[0].precision;
        for f in [fewer, wider] {
            match f.validate("r.json") {
                Err(RulesError::Invalid { field, reason, .. }) => {
                    assert_eq!(field, "variables");
                    assert!(reason.contains("RD, DQ, orientation, LV"), "{reason}");
                }
                other => panic!("expected Invalid, got {other:?}"),
            }
        }
    }
}
