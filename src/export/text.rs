//! The learned database and rule base in words.
//!
//! First, for each input, the distinct labels the rules use (the paper
//! learns how many there are) with their trapezoids, and how many rules
//! ignore the variable; for each output, its distinct values. Then each
//! rule as `IF RD is L3 AND LV is L1 THEN linear_acceleration = 0.25,
//! angular_velocity = -0.1`, leaving out the inputs it ignores (a rule
//! that ignores all of them reads `IF anything`).

use std::fmt::Write;

use crate::export::{Database, Header, num};

/// The text of `db`.
pub fn write(db: &Database, header: &Header) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{}", header.description);
    let _ = writeln!(s);
    let _ = writeln!(s, "Database");
    for l in &db.inputs {
        let v = &l.variable;
        let _ = writeln!(
            s,
            "  {} ({}, [{}, {}]): {} label(s); ignored by {} of {} rule(s)",
            v.name,
            v.unit,
            num(v.lower),
            num(v.upper),
            l.terms.len(),
            l.ignored_by,
            db.rules.len()
        );
        for (i, t) in l.terms.iter().enumerate() {
            let _ = writeln!(
                s,
                "    {} = trapezoid({}, {}, {}, {})",
                Database::input_label(i),
                num(t.a),
                num(t.b),
                num(t.c),
                num(t.d)
            );
        }
    }
    for o in &db.outputs {
        let v = &o.variable;
        let values: Vec<String> = o.values.iter().map(|y| num(*y)).collect();
        let _ = writeln!(
            s,
            "  {} ({}, [{}, {}]): {} value(s): {}",
            v.name,
            v.unit,
            num(v.lower),
            num(v.upper),
            o.values.len(),
            values.join(", ")
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "Rules ({})", db.rules.len());
    for (n, r) in db.rules.iter().enumerate() {
        let ante: Vec<String> = db
            .uses(r)
            .iter()
            .map(|(v, l)| format!("{v} is {l}"))
            .collect();
        let ante = if ante.is_empty() {
            "anything".to_string()
        } else {
            ante.join(" AND ")
        };
        let cons: Vec<String> = db
            .sets(r)
            .iter()
            .map(|(v, _, y)| format!("{v} = {}", num(*y)))
            .collect();
        let _ = writeln!(s, "  {:>4}. IF {} THEN {}", n + 1, ante, cons.join(", "));
    }
    s
}
