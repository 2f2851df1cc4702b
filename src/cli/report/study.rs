//! The page of a `study` folder: the paper's Fig. 3 as four panels (rules,
//! velocity change, right distance and velocity against δ), each with the
//! trend the paper reports, and every point in a table.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::Value;

use super::plot::{Series, plot};
use super::{Cell, Page, esc, num, table};

/// The four panels: field, axis label, and what the paper reports.
const PANELS: [(&str, &str, &str); 4] = [
    (
        "rules",
        "rules",
        "(a) rules: the paper's rise with δ (100 rules at δ = 0.06)",
    ),
    (
        "avg_velocity_change_cm_s",
        "velocity change, cm/s",
        "(b) velocity change: the paper's falls by more than 65 % from the lowest δ to the highest",
    ),
    (
        "avg_rd_cm",
        "right distance, cm",
        "(c) right distance: the paper's varies by about 7 %",
    ),
    (
        "avg_velocity_cm_s",
        "velocity, cm/s",
        "(d) velocity: the paper's varies by about 3 %",
    ),
];

/// Builds the page of the `study` folder `dir`.
pub(super) fn page(dir: &Path, page: &mut Page) {
    page.title = "fuzzy-irl study: Fig. 3, measures against δ".into();
    let Some(study) = page.json(&dir.join("study.json"), "points") else {
        return;
    };
    let points: Vec<&Value> = study
        .get("points")
        .and_then(Value::as_array)
        .map(|a| a.iter().collect())
        .unwrap_or_default();
    let envs = study
        .get("environments")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(Value::as_str)
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_default();
    page.body.push_str(&format!(
        "<p>{} point(s), each a rule base learned at (δ, seed) and driven {} times in each of {}; a point's figures are means over all its runs.</p>",
        points.len(),
        study.get("runs_per_env").and_then(Value::as_u64).unwrap_or(0),
        esc(&envs)
    ));
    // The points asked for and not finished (a stopped study).
    let pending: Vec<String> = study
        .get("pending")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(|k| {
                    Some(format!(
                        "δ = {}, seed {}",
                        num(k, "delta")?,
                        num(k, "seed")?
                    ))
                })
                .collect()
        })
        .unwrap_or_default();
    if !pending.is_empty() {
        page.notes.push(format!(
            "Not finished: {} ({}); the same study command again learns {} and keeps the finished ones.",
            crate::cli::count(pending.len() as u64, "point"),
            pending.join("; "),
            if pending.len() == 1 { "it" } else { "them" }
        ));
    }
    panels_section(page, &points);
    points_section(page, &points);
}

/// Fig. 3's four panels: each seed a dot, the mean over seeds per δ a line.
fn panels_section(page: &mut Page, points: &[&Value]) {
    // Means per δ, in order.
    let mut by_delta: BTreeMap<u64, Vec<&Value>> = BTreeMap::new();
    for p in points {
        if let Some(d) = num(p, "delta") {
            by_delta.entry(d.to_bits()).or_default().push(p);
        }
    }
    let mut deltas: Vec<f64> = by_delta.keys().map(|b| f64::from_bits(*b)).collect();
    deltas.sort_by(f64::total_cmp);
    let mut panels = String::from("<div class=\"plots\">");
    for (field, axis, paper) in PANELS {
        let each: Vec<(f64, f64)> = points
            .iter()
            .filter_map(|p| Some((num(p, "delta")?, num(p, field)?)))
            .collect();
        let means: Vec<(f64, f64)> = deltas
            .iter()
            .filter_map(|d| {
                let vs: Vec<f64> = by_delta[&d.to_bits()]
                    .iter()
                    .filter_map(|p| num(p, field))
                    .collect();
                (!vs.is_empty()).then(|| (*d, vs.iter().sum::<f64>() / vs.len() as f64))
            })
            .collect();
        let change = match (means.first(), means.last()) {
            (Some(a), Some(b)) if means.len() > 1 && a.1 != 0.0 => {
                format!(
                    "; here {:+.0} % from δ = {} to {}",
                    100.0 * (b.1 - a.1) / a.1,
                    a.0,
                    b.0
                )
            }
            _ => String::new(),
        };
        panels.push_str("<figure>");
        panels.push_str(&plot(
            axis,
            "δ",
            axis,
            &[
                Series {
                    name: "each seed".into(),
                    points: each,
                    color: "#9ecae1",
                    dots: true,
                },
                Series {
                    name: "mean over seeds".into(),
                    points: means,
                    color: "#08519c",
                    dots: false,
                },
            ],
        ));
        panels.push_str(&format!(
            "<figcaption>{}{}</figcaption></figure>",
            esc(paper),
            esc(&change)
        ));
    }
    panels.push_str("</div>");
    page.section("Fig. 3 (panels a–d)", &panels);
}

/// Every point in a table, and the files.
fn points_section(page: &mut Page, points: &[&Value]) {
    let rows: Vec<(bool, Vec<Cell>)> = points
        .iter()
        .map(|p| {
            let (d, s) = (
                num(p, "delta").unwrap_or(f64::NAN),
                num(p, "seed").unwrap_or(f64::NAN),
            );
            let key = |f: &str| format!("study/{d}/{s}/{f}");
            let n = |f: &str, dec: usize| Cell::num(num(p, f), dec, key(f));
            vec![
                Cell::text(format!("{d}")),
                Cell::text(format!("{s}")),
                n("rules", 0),
                n("avg_velocity_change_cm_s", 2),
                n("avg_rd_cm", 1),
                n("avg_velocity_cm_s", 1),
                n("completed_runs", 0),
                n("total_runs", 0),
                n("collisions", 0),
            ]
        })
        .map(|c| (false, c))
        .collect();
    page.section(
        "Every point",
        &table(
            &[
                "δ",
                "seed",
                "rules",
                "velocity change cm/s",
                "RD cm",
                "velocity cm/s",
                "laps",
                "runs",
                "collisions",
            ],
            &rows,
        ),
    );
    page.section(
        "Files",
        "<ul><li><a href=\"study.json\">study.json</a></li><li><a href=\"study.csv\">study.csv</a></li><li><a href=\"fig3.svg\">fig3.svg</a></li></ul>",
    );
}
