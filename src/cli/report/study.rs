//! The page of a `study` folder: the paper's Fig. 3 as four panels (rules,
//! velocity change, right distance and velocity against δ), each with the
//! trend the paper reports, and every point in a table.

use std::collections::BTreeMap;
use std::path::Path;

use fuzzy_irl::study::{StudyFile, StudyPoint};

use super::plot::{Series, plot};
use super::{Cell, Page, esc, table};

/// A point's figure a panel shows.
type Figure = fn(&StudyPoint) -> f64;

/// The four panels: figure, axis label, and what the paper reports.
const PANELS: [(Figure, &str, &str); 4] = [
    (
        |p| p.rules as f64,
        "rules",
        "(a) rules: the paper's rise with δ (100 rules at δ = 0.06)",
    ),
    (
        |p| p.avg_velocity_change_cm_s,
        "velocity change, cm/s",
        "(b) velocity change: the paper's falls by more than 65 % from the lowest δ to the highest",
    ),
    (
        |p| p.avg_rd_cm,
        "right distance, cm",
        "(c) right distance: the paper's varies by about 7 %",
    ),
    (
        |p| p.avg_velocity_cm_s,
        "velocity, cm/s",
        "(d) velocity: the paper's varies by about 3 %",
    ),
];

/// Builds the page of the `study` folder `dir`.
pub(super) fn page(dir: &Path, page: &mut Page) {
    page.title = "fuzzy-irl study: Fig. 3, measures against δ".into();
    let Some(study) = page.read::<StudyFile>(&dir.join("study.json"), "points") else {
        return;
    };
    page.body.push_str(&format!(
        "<p>{} point(s), each a rule base learned at (δ, seed) and driven {} times in each of {}; a point's figures are means over all its runs.</p>",
        study.points.len(),
        study.runs_per_env,
        esc(&study.environments.join(", "))
    ));
    // The points asked for and not finished (a stopped study).
    let pending: Vec<String> = study
        .pending
        .iter()
        .map(|k| format!("δ = {}, seed {}", k.delta, k.seed))
        .collect();
    if !pending.is_empty() {
        page.notes.push(format!(
            "Not finished: {} ({}); the same study command again learns {} and keeps the finished ones.",
            crate::cli::count(pending.len() as u64, "point"),
            pending.join("; "),
            if pending.len() == 1 { "it" } else { "them" }
        ));
    }
    let points: Vec<&StudyPoint> = study.points.iter().collect();
    panels_section(page, &points);
    points_section(page, &points);
}

/// Fig. 3's four panels: each seed a dot, the mean over seeds per δ a line.
fn panels_section(page: &mut Page, points: &[&StudyPoint]) {
    // Means per δ, in order.
    let mut by_delta: BTreeMap<u64, Vec<&StudyPoint>> = BTreeMap::new();
    for p in points {
        by_delta.entry(p.delta.to_bits()).or_default().push(p);
    }
    let mut deltas: Vec<f64> = by_delta.keys().map(|b| f64::from_bits(*b)).collect();
    deltas.sort_by(f64::total_cmp);
    let mut panels = String::from("<div class=\"plots\">");
    for (figure, axis, paper) in PANELS {
        let each: Vec<(f64, f64)> = points.iter().map(|p| (p.delta, figure(p))).collect();
        let means: Vec<(f64, f64)> = deltas
            .iter()
            .filter_map(|d| {
                let vs: Vec<f64> = by_delta[&d.to_bits()].iter().map(|p| figure(p)).collect();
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
fn points_section(page: &mut Page, points: &[&StudyPoint]) {
    let rows: Vec<(bool, Vec<Cell>)> = points
        .iter()
        .map(|p| {
            let (d, s) = (p.delta, p.seed);
            let key = |f: &str| format!("study/{d}/{s}/{f}");
            let n = |f: &str, v: f64, dec: usize| Cell::num(Some(v), dec, key(f));
            vec![
                Cell::text(format!("{d}")),
                Cell::text(format!("{s}")),
                n("rules", p.rules as f64, 0),
                n("avg_velocity_change_cm_s", p.avg_velocity_change_cm_s, 2),
                n("avg_rd_cm", p.avg_rd_cm, 1),
                n("avg_velocity_cm_s", p.avg_velocity_cm_s, 1),
                n("completed_runs", p.completed_runs as f64, 0),
                n("total_runs", p.total_runs as f64, 0),
                n("collisions", f64::from(p.collisions), 0),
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
