//! fuzzylite's FuzzyLite Language (FLL).
//!
//! One engine: an `InputVariable` per input with its labels as
//! `Trapezoid` terms and `lock-range: true` (fuzzylite clamps inputs to the
//! range, as [`RuleBase::infer`](crate::fuzzy::RuleBase::infer) does); an
//! `OutputVariable` per output with its values as `Constant` terms and the
//! `WeightedAverage TakagiSugeno` defuzzifier, which is eq. (13):
//! `Σ w_i·y_i / Σ w_i` over the rules' activation degrees `w_i` (fuzzylite
//! does not merge activations of rules sharing a term in weighted
//! defuzzifiers). The rule block's conjunction is `AlgebraicProduct` or
//! `Minimum`, as the rule base's. `default: 0` where no rule fires: the
//! command the simulator's controller sends there, as the FCL export's
//! `DEFAULT := 0` and `fuzzy-irl eval` (whose `fired` column tells it).

use std::fmt::Write;

use crate::export::{ANY, Database, Header, identifier, num};
use crate::fuzzy::Conjunction;

/// The FLL text of `db`.
pub fn write(db: &Database, header: &Header) -> String {
    let mut s = String::new();
    for line in &header.perception {
        let _ = writeln!(s, "# {}", one_line(line));
    }
    let _ = writeln!(s, "Engine: {}", identifier(&header.name));
    let _ = writeln!(s, "description: {}", one_line(&header.description));
    for (j, l) in db.inputs.iter().enumerate() {
        let v = &l.variable;
        let _ = writeln!(s, "InputVariable: {}", identifier(&v.name));
        let _ = writeln!(s, "  description: {}", one_line(&v.unit));
        let _ = writeln!(s, "  enabled: true");
        let _ = writeln!(s, "  range: {} {}", num(v.lower), num(v.upper));
        let _ = writeln!(s, "  lock-range: true");
        for (i, t) in l.terms.iter().enumerate() {
            let _ = writeln!(
                s,
                "  term: {} Trapezoid {} {} {} {}",
                Database::input_label(i),
                num(t.a),
                num(t.b),
                num(t.c),
                num(t.d)
            );
        }
        if j == 0 && db.has_rule_without_inputs() {
            let _ = writeln!(
                s,
                "  term: {ANY} Trapezoid {} {} {} {}",
                num(v.lower),
                num(v.lower),
                num(v.upper),
                num(v.upper)
            );
        }
    }
    for o in &db.outputs {
        let v = &o.variable;
        let _ = writeln!(s, "OutputVariable: {}", identifier(&v.name));
        let _ = writeln!(s, "  description: {}", one_line(&v.unit));
        let _ = writeln!(s, "  enabled: true");
        let _ = writeln!(s, "  range: {} {}", num(v.lower), num(v.upper));
        let _ = writeln!(s, "  lock-range: false");
        let _ = writeln!(s, "  aggregation: none");
        let _ = writeln!(s, "  defuzzifier: WeightedAverage TakagiSugeno");
        let _ = writeln!(s, "  default: 0");
        let _ = writeln!(s, "  lock-previous: false");
        for (i, y) in o.values.iter().enumerate() {
            let _ = writeln!(
                s,
                "  term: {} Constant {}",
                Database::output_label(i),
                num(*y)
            );
        }
    }
    let _ = writeln!(s, "RuleBlock: rules");
    let _ = writeln!(s, "  enabled: true");
    let _ = writeln!(
        s,
        "  conjunction: {}",
        match db.conjunction {
            Conjunction::Product => "AlgebraicProduct",
            Conjunction::Min => "Minimum",
        }
    );
    let _ = writeln!(s, "  disjunction: none");
    let _ = writeln!(s, "  implication: none");
    let _ = writeln!(s, "  activation: General");
    for r in &db.rules {
        let (ante, cons) = db.clauses(r, "is");
        let _ = writeln!(
            s,
            "  rule: if {} then {}",
            ante.join(" and "),
            cons.join(" and ")
        );
    }
    s
}

fn one_line(s: &str) -> String {
    s.replace(['\n', '\r'], " ")
}
