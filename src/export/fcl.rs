//! IEC 61131-7 Fuzzy Control Language (FCL).
//!
//! One `FUNCTION_BLOCK`. Each input label is a `TERM` given as a point list
//! `(x, μ)` of its trapezoid; a vertical side (only at a universe's end,
//! eqs. 4–5) is written as its one top point, since FCL holds the first and
//! last point's degree beyond them. Each output value is a singleton
//! `TERM V1 := value;`, defuzzified with `COGS` (centre of gravity for
//! singletons), which with `ACCU : NSUM` is eq. (13): the normalisation of
//! the normalised sum cancels in the quotient, and rules that share a
//! singleton add their degrees as in `Σ w_i·y_i / Σ w_i`. `AND` is `PROD`
//! or `MIN`, as the rule base's conjunction. `DEFAULT := 0` is the value
//! when no rule fires, the zero command the fuzzy-irl controller sends.

use std::fmt::Write;

use crate::export::{ANY, Database, Header, identifier, num};
use crate::fuzzy::{Conjunction, Trapezoid};
use crate::problem::Variable;

fn points(t: &Trapezoid) -> String {
    let mut p: Vec<(f64, f64)> = Vec::with_capacity(4);
    if t.a < t.b {
        p.push((t.a, 0.0));
    }
    p.push((t.b, 1.0));
    if t.c > t.b {
        p.push((t.c, 1.0));
    }
    if t.d > t.c {
        p.push((t.d, 0.0));
    }
    p.iter()
        .map(|(x, m)| format!("({}, {})", num(*x), num(*m)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The FCL text of `db`.
pub fn write(db: &Database, header: &Header) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "(* {} *)", header.description.replace("*)", "* )"));
    if !header.perception.is_empty() {
        let _ = writeln!(s, "(*");
        for line in &header.perception {
            let _ = writeln!(s, "   {}", line.replace("*)", "* )"));
        }
        let _ = writeln!(s, "*)");
    }
    let _ = writeln!(s, "FUNCTION_BLOCK {}", identifier(&header.name));
    let inputs: Vec<&Variable> = db.inputs.iter().map(|l| &l.variable).collect();
    let outputs: Vec<&Variable> = db.outputs.iter().map(|o| &o.variable).collect();
    for (block, vars) in [("VAR_INPUT", inputs), ("VAR_OUTPUT", outputs)] {
        let _ = writeln!(s);
        let _ = writeln!(s, "{block}");
        for v in vars {
            let _ = writeln!(s, "    {} : REAL; (* {} *)", identifier(&v.name), v.unit);
        }
        let _ = writeln!(s, "END_VAR");
    }
    let any = db.has_rule_without_inputs();
    for (j, l) in db.inputs.iter().enumerate() {
        let v = &l.variable;
        let _ = writeln!(s);
        let _ = writeln!(s, "FUZZIFY {}", identifier(&v.name));
        for (i, t) in l.terms.iter().enumerate() {
            let _ = writeln!(s, "    TERM {} := {};", Database::input_label(i), points(t));
        }
        if any && j == 0 {
            let _ = writeln!(
                s,
                "    TERM {ANY} := ({}, 1) ({}, 1);",
                num(v.lower),
                num(v.upper)
            );
        }
        let _ = writeln!(s, "    RANGE := ({} .. {});", num(v.lower), num(v.upper));
        let _ = writeln!(s, "END_FUZZIFY");
    }
    for o in &db.outputs {
        let v = &o.variable;
        let _ = writeln!(s);
        let _ = writeln!(s, "DEFUZZIFY {}", identifier(&v.name));
        for (i, y) in o.values.iter().enumerate() {
            let _ = writeln!(s, "    TERM {} := {};", Database::output_label(i), num(*y));
        }
        let _ = writeln!(s, "    ACCU : NSUM;");
        let _ = writeln!(s, "    METHOD : COGS;");
        let _ = writeln!(s, "    DEFAULT := 0;");
        let _ = writeln!(s, "    RANGE := ({} .. {});", num(v.lower), num(v.upper));
        let _ = writeln!(s, "END_DEFUZZIFY");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "RULEBLOCK rules");
    let _ = writeln!(
        s,
        "    AND : {};",
        match db.conjunction {
            Conjunction::Product => "PROD",
            Conjunction::Min => "MIN",
        }
    );
    let _ = writeln!(s, "    ACT : PROD;");
    for (n, r) in db.rules.iter().enumerate() {
        let (ante, cons) = db.clauses(r, "IS");
        let _ = writeln!(
            s,
            "    RULE {} : IF {} THEN {};",
            n + 1,
            ante.join(" AND "),
            cons.join(", ")
        );
    }
    let _ = writeln!(s, "END_RULEBLOCK");
    let _ = writeln!(s);
    let _ = writeln!(s, "END_FUNCTION_BLOCK");
    s
}
