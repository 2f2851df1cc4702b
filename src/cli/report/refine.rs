//! The page of a `refine` folder: the objectives per generation, the
//! input against the result, the passes, and the rules kept.

use std::fmt::Write;
use std::path::Path;

use serde_json::Value;

use super::plot::{Series, plot};
use super::{Cell, Page, esc, num, table};

/// The objectives shown, with their decimals.
const OBJECTIVES: [(&str, &str, usize); 7] = [
    ("completed", "laps", 0),
    ("runs", "runs", 0),
    ("collisions", "collisions", 0),
    ("rd_error_cm", "|RD − ref| cm", 1),
    ("velocity_cm_s", "velocity cm/s", 1),
    ("velocity_change_cm_s", "velocity change cm/s", 2),
    ("rules", "rules", 0),
];

/// The cells of one objectives record `o`, keyed `refine/WHAT/FIELD`.
fn objective_cells(o: Option<&Value>, what: &str) -> Vec<Cell> {
    let mut cells = vec![Cell::text(what)];
    // Distance and speed are means over the completed runs: "-" when
    // none completed.
    let none_completed = o.and_then(|o| num(o, "completed")) == Some(0.0);
    for (f, _, d) in OBJECTIVES {
        let over_completed = f.starts_with("rd_") || f.starts_with("velocity");
        cells.push(Cell::num(
            o.and_then(|o| num(o, f))
                .filter(|_| !(over_completed && none_completed)),
            d,
            format!("refine/{what}/{f}"),
        ));
    }
    cells.push(Cell::num(
        o.and_then(|o| num(o, "cost")),
        2,
        format!("refine/{what}/cost"),
    ));
    cells
}

/// Builds the page of the `refine` folder `dir`.
pub(super) fn page(dir: &Path, page: &mut Page) {
    if page.title.is_empty() {
        page.title = "fuzzy-irl refine: rule selection and tuning in closed loop".into();
    }
    let Some(r) = page.json(&dir.join("refine.json"), "objectives") else {
        return;
    };
    let _ = write!(
        page.body,
        "<p>Judged on the {} suite ({} maps), seed {}; {} rule bases driven in {:.0} s{}.</p>",
        esc(r.get("suite").and_then(Value::as_str).unwrap_or("?")),
        r.get("maps").and_then(Value::as_array).map_or(0, Vec::len),
        num(&r, "seed").unwrap_or(f64::NAN),
        num(&r, "evaluations").unwrap_or(f64::NAN),
        num(&r, "wall_s").unwrap_or(f64::NAN),
        if r.get("kept_input").and_then(Value::as_bool) == Some(true) {
            "; the result is the input, unchanged (no refined rule base completed as many runs, or the best was the input itself)"
        } else {
            ""
        }
    );
    generations_section(page, &r);
    results_section(page, &r);
    kept_rules_section(dir, page, &r);
}

/// The objectives per generation of the last pass: best and mean.
fn generations_section(page: &mut Page, r: &Value) {
    let gens: Vec<&Value> = r
        .get("generations")
        .and_then(Value::as_array)
        .map(|a| a.iter().collect())
        .unwrap_or_default();
    let series = |name: &str, color: &'static str, f: &dyn Fn(&Value) -> Option<f64>| Series {
        name: name.into(),
        points: gens
            .iter()
            .filter_map(|g| Some((num(g, "generation")?, f(g)?)))
            .collect(),
        color,
        dots: false,
    };
    let best = |f: &'static str| move |g: &Value| g.get("best").and_then(|b| num(b, f));
    let mut plots = String::from("<div class=\"plots\">");
    for (title, axis, best_field, mean_field, colors) in [
        (
            "laps of the suite's runs",
            "laps",
            "completed",
            "mean_completed",
            ("#08519c", "#9ecae1"),
        ),
        (
            "cost (among bases with the best laps and collisions)",
            "cost",
            "cost",
            "mean_cost",
            ("#a50f15", "#fcae91"),
        ),
        (
            "rules",
            "rules",
            "rules",
            "mean_rules",
            ("#006d2c", "#a1d99b"),
        ),
    ] {
        plots.push_str(&plot(
            title,
            "generation (last pass)",
            axis,
            &[
                series("best", colors.0, &best(best_field)),
                series("population mean", colors.1, &|g| num(g, mean_field)),
            ],
        ));
    }
    plots.push_str("</div>");
    page.section("Objectives per generation", &plots);
}

/// The input, the result and each pass, on the suite.
fn results_section(page: &mut Page, r: &Value) {
    let mut head = vec!["rule base"];
    head.extend(OBJECTIVES.iter().map(|(_, h, _)| *h));
    head.push("cost");
    let mut rows = vec![
        (false, objective_cells(r.get("input"), "input")),
        (false, objective_cells(r.get("chosen"), "chosen")),
    ];
    if let Some(passes) = r.get("passes").and_then(Value::as_array) {
        for (k, p) in passes.iter().enumerate() {
            rows.push((
                false,
                objective_cells(p.get("chosen"), &format!("pass {}", k + 1)),
            ));
        }
    }
    page.section(
        "The input and the result, on the suite",
        &table(&head, &rows),
    );
}

/// The rules kept, with their trapezoids and outputs, from rules.json.
fn kept_rules_section(dir: &Path, page: &mut Page, r: &Value) {
    let Some(rules) = page.json(&dir.join("rules.json"), "kept rules") else {
        return;
    };
    let kept: Vec<u64> = r
        .get("kept")
        .and_then(Value::as_array)
        .map(|a| a.iter().filter_map(Value::as_u64).collect())
        .unwrap_or_default();
    let vars: Vec<&Value> = rules
        .get("variables")
        .and_then(Value::as_array)
        .map(|a| a.iter().collect())
        .unwrap_or_default();
    let inputs: Vec<(&str, f64, f64)> = vars
        .iter()
        .filter(|v| v.get("role").and_then(Value::as_str) == Some("input"))
        .filter_map(|v| Some((v.get("name")?.as_str()?, num(v, "lower")?, num(v, "upper")?)))
        .collect();
    let mut head: Vec<String> = vec!["#".into(), "input rule".into(), "FF".into()];
    head.extend(inputs.iter().map(|(n, _, _)| format!("{n} (a b c d)")));
    head.push("outputs".into());
    let rows: Vec<(bool, Vec<Cell>)> = rules
        .get("rules")
        .and_then(Value::as_array)
        .map(|a| a.iter().collect::<Vec<_>>())
        .unwrap_or_default()
        .iter()
        .enumerate()
        .map(|(i, rule)| {
            let mut cells = vec![
                Cell::text(format!("{}", i + 1)),
                Cell::text(kept.get(i).map_or("-".into(), |k| k.to_string())),
                Cell::num(num(rule, "ff"), 0, format!("refine/rule/{i}/ff")),
            ];
            let terms = rule.get("inputs").and_then(Value::as_array);
            for (name, lo, hi) in &inputs {
                let t = terms.and_then(|ts| {
                    ts.iter()
                        .find(|t| t.get("variable").and_then(Value::as_str) == Some(name))
                });
                let text = match t
                    .and_then(|t| Some([num(t, "a")?, num(t, "b")?, num(t, "c")?, num(t, "d")?]))
                {
                    Some([a, b, c, d]) if a <= *lo && b <= *lo && c >= *hi && d >= *hi => {
                        "any".into()
                    }
                    Some([a, b, c, d]) => format!("{a:.2} {b:.2} {c:.2} {d:.2}"),
                    None => "any".into(),
                };
                cells.push(Cell::text(text));
            }
            let outs = rule
                .get("outputs")
                .and_then(Value::as_array)
                .map(|o| {
                    o.iter()
                        .filter_map(|v| {
                            Some(format!(
                                "{} = {}",
                                v.get("variable")?.as_str()?,
                                num(v, "value")?
                            ))
                        })
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .unwrap_or_default();
            cells.push(Cell::text(outs));
            (false, cells)
        })
        .collect();
    let head: Vec<&str> = head.iter().map(String::as_str).collect();
    page.section(
        &format!("The {} rules kept", rows.len()),
        &table(&head, &rows),
    );
}
