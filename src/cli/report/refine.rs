//! The page of a `refine` folder: the objectives per generation, the
//! input against the result, the passes, and the rules kept.

use std::fmt::Write;
use std::path::Path;

use fuzzy_irl::refine::GenerationRecord;
use fuzzy_irl::refine::objectives::Objectives;
use fuzzy_irl::rules_file::RulesFile;

use super::plot::{Series, plot};
use super::{Cell, Page, esc, table};
use crate::cli::refine::RefineReport;

/// An objective's value.
type Figure = fn(&Objectives) -> f64;

/// The objectives shown: field (the cells' keys), value, heading,
/// decimals.
const OBJECTIVES: [(&str, Figure, &str, usize); 7] = [
    ("completed", |o| f64::from(o.completed), "laps", 0),
    ("runs", |o| f64::from(o.runs), "runs", 0),
    ("collisions", |o| f64::from(o.collisions), "collisions", 0),
    ("rd_error_cm", |o| o.rd_error_cm, "|RD − ref| cm", 1),
    ("velocity_cm_s", |o| o.velocity_cm_s, "velocity cm/s", 1),
    (
        "velocity_change_cm_s",
        |o| o.velocity_change_cm_s,
        "velocity change cm/s",
        2,
    ),
    ("rules", |o| f64::from(o.rules), "rules", 0),
];

/// The cells of one objectives record `o`, keyed `refine/WHAT/FIELD`.
fn objective_cells(o: &Objectives, what: &str) -> Vec<Cell> {
    let mut cells = vec![Cell::text(what)];
    // Distance and speed are means over the completed runs: "-" when
    // none completed.
    let none_completed = o.completed == 0;
    for (f, value, _, d) in OBJECTIVES {
        let over_completed = f.starts_with("rd_") || f.starts_with("velocity");
        cells.push(Cell::num(
            Some(value(o)).filter(|_| !(over_completed && none_completed)),
            d,
            format!("refine/{what}/{f}"),
        ));
    }
    cells.push(Cell::num(Some(o.cost), 2, format!("refine/{what}/cost")));
    cells
}

/// Builds the page of the `refine` folder `dir`.
pub(super) fn page(dir: &Path, page: &mut Page) {
    if page.title.is_empty() {
        page.title = "fuzzy-irl refine: rule selection and tuning in closed loop".into();
    }
    let Some(r) = page.read::<RefineReport>(&dir.join("refine.json"), "objectives") else {
        return;
    };
    let _ = write!(
        page.body,
        "<p>Judged on the {} suite ({} maps), seed {}; {} rule bases driven in {:.0} s{}.</p>",
        esc(&r.suite),
        r.maps.len(),
        r.seed,
        r.evaluations,
        r.wall_s,
        if r.kept_input {
            "; the result is the input, unchanged (no refined rule base completed as many runs, or the best was the input itself)"
        } else {
            ""
        }
    );
    generations_section(page, &r);
    results_section(page, &r);
    kept_rules_section(dir, page, &r);
}

/// A plot of the objectives per generation: title, axis, the best's
/// objective and the population's mean, their colours.
type GenerationPlot = (
    &'static str,
    &'static str,
    fn(&GenerationRecord) -> f64,
    fn(&GenerationRecord) -> f64,
    (&'static str, &'static str),
);

/// The objectives per generation of the last pass: best and mean.
fn generations_section(page: &mut Page, r: &RefineReport) {
    let gens: &[GenerationRecord] = &r.generations;
    let series = |name: &str, color: &'static str, f: &dyn Fn(&GenerationRecord) -> f64| Series {
        name: name.into(),
        points: gens
            .iter()
            .map(|g| (f64::from(g.generation), f(g)))
            .collect(),
        color,
        dots: false,
    };
    let plots_of: [GenerationPlot; 3] = [
        (
            "laps of the suite's runs",
            "laps",
            |g| f64::from(g.best.completed),
            |g| g.mean_completed,
            ("#08519c", "#9ecae1"),
        ),
        (
            "cost (among bases with the best laps and collisions)",
            "cost",
            |g| g.best.cost,
            |g| g.mean_cost,
            ("#a50f15", "#fcae91"),
        ),
        (
            "rules",
            "rules",
            |g| f64::from(g.best.rules),
            |g| g.mean_rules,
            ("#006d2c", "#a1d99b"),
        ),
    ];
    let mut plots = String::from("<div class=\"plots\">");
    for (title, axis, best, mean, colors) in plots_of {
        plots.push_str(&plot(
            title,
            "generation (last pass)",
            axis,
            &[
                series("best", colors.0, &best),
                series("population mean", colors.1, &mean),
            ],
        ));
    }
    plots.push_str("</div>");
    page.section("Objectives per generation", &plots);
}

/// The input, the result and each pass, on the suite.
fn results_section(page: &mut Page, r: &RefineReport) {
    let mut head = vec!["rule base"];
    head.extend(OBJECTIVES.iter().map(|(_, _, h, _)| *h));
    head.push("cost");
    let mut rows = vec![
        (false, objective_cells(&r.input, "input")),
        (false, objective_cells(&r.chosen, "chosen")),
    ];
    for (k, p) in r.passes.iter().enumerate() {
        rows.push((
            false,
            objective_cells(&p.chosen, &format!("pass {}", k + 1)),
        ));
    }
    page.section(
        "The input and the result, on the suite",
        &table(&head, &rows),
    );
}

/// The rules kept, with their trapezoids and outputs, from rules.json.
fn kept_rules_section(dir: &Path, page: &mut Page, r: &RefineReport) {
    let Some(rules) = page.read::<RulesFile>(&dir.join("rules.json"), "kept rules") else {
        return;
    };
    let inputs: Vec<(&str, f64, f64)> = rules
        .variables
        .iter()
        .filter(|v| v.role == fuzzy_irl::problem::Role::Input)
        .map(|v| (v.name.as_str(), v.lower, v.upper))
        .collect();
    let mut head: Vec<String> = vec!["#".into(), "input rule".into(), "FF".into()];
    head.extend(inputs.iter().map(|(n, _, _)| format!("{n} (a b c d)")));
    head.push("outputs".into());
    let rows: Vec<(bool, Vec<Cell>)> = rules
        .rules
        .iter()
        .enumerate()
        .map(|(i, rule)| {
            let mut cells = vec![
                Cell::text(format!("{}", i + 1)),
                Cell::text(r.kept.get(i).map_or("-".into(), |k| k.to_string())),
                Cell::num(Some(f64::from(rule.ff)), 0, format!("refine/rule/{i}/ff")),
            ];
            for (name, lo, hi) in &inputs {
                let t = rule.inputs.iter().find(|t| t.variable == *name);
                let text = match t.map(|t| [t.a, t.b, t.c, t.d]) {
                    Some([a, b, c, d]) if a <= *lo && b <= *lo && c >= *hi && d >= *hi => {
                        "any".into()
                    }
                    Some([a, b, c, d]) => format!("{a:.2} {b:.2} {c:.2} {d:.2}"),
                    None => "any".into(),
                };
                cells.push(Cell::text(text));
            }
            let outs = rule
                .outputs
                .iter()
                .map(|v| format!("{} = {}", v.variable, v.value))
                .collect::<Vec<_>>()
                .join(", ");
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
