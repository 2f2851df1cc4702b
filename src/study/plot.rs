//! `fig3.svg`: the four panels of Fig. 3 against δ, drawn with plotters:
//! (a) number of rules, (b) average velocity change, (c) average right
//! distance, (d) average linear velocity. Each panel shows every seed's
//! value as a dot, the mean over seeds as a line, and the min–max spread
//! over seeds as a bar; (c) and (d) also show the targets of the learner's
//! config (the reference distance and the maximum velocity) as dashed lines.

use plotters::prelude::*;

use super::{StudyFile, StudyPoint};

type Metric = fn(&StudyPoint) -> f64;

/// A panel's target line, from the learner's config: (label, value).
type Target = fn(&crate::config::Config) -> Option<(&'static str, f64)>;

fn no_target(_: &crate::config::Config) -> Option<(&'static str, f64)> {
    None
}

const PANELS: [(&str, &str, Metric, Target); 4] = [
    (
        "(a) number of rules",
        "rules",
        |p| p.rules as f64,
        no_target,
    ),
    (
        "(b) average velocity change",
        "cm/s",
        |p| p.avg_velocity_change_cm_s,
        no_target,
    ),
    (
        "(c) average right distance",
        "cm",
        |p| p.avg_rd_cm,
        |c| {
            Some((
                "reference distance",
                c.wall_following.reference_distance_m * 100.0,
            ))
        },
    ),
    (
        "(d) average linear velocity",
        "cm/s",
        |p| p.avg_velocity_cm_s,
        |c| {
            Some((
                "maximum velocity",
                c.wall_following.max_velocity_m_s * 100.0,
            ))
        },
    ),
];

/// A tick label: at most 6 decimals, no trailing zeros (`1.6`, `500`).
fn tick(y: f64) -> String {
    let s = format!("{y:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// Per distinct δ: (δ, mean, min, max, every value) of `metric`.
fn by_delta(points: &[StudyPoint], metric: Metric) -> Vec<(f64, f64, f64, f64, Vec<f64>)> {
    let mut out: Vec<(f64, f64, f64, f64, Vec<f64>)> = Vec::new();
    for p in points {
        let v = metric(p);
        match out.iter_mut().find(|e| (e.0 - p.delta).abs() < 1e-12) {
            Some(e) => e.4.push(v),
            None => out.push((p.delta, 0.0, 0.0, 0.0, vec![v])),
        }
    }
    for e in &mut out {
        e.1 = e.4.iter().sum::<f64>() / e.4.len() as f64;
        e.2 = e.4.iter().copied().fold(f64::INFINITY, f64::min);
        e.3 = e.4.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// The SVG text of Fig. 3 for `study` (an empty frame before any point).
pub fn fig3_svg(study: &StudyFile) -> String {
    let mut svg = String::new();
    // Drawing into a String cannot fail for lack of space; errors would
    // only come from plotters itself, and leave a partial picture.
    let _ = draw(study, &mut svg);
    svg
}

fn draw<'a>(study: &StudyFile, svg: &'a mut String) -> Result<(), Box<dyn std::error::Error + 'a>> {
    let root = SVGBackend::with_string(svg, (1100, 820)).into_drawing_area();
    root.fill(&WHITE)?;
    let seeds = {
        let mut s: Vec<u64> = study.points.iter().map(|p| p.seed).collect();
        s.sort_unstable();
        s.dedup();
        s.len()
    };
    let (title, body) = root.split_vertically(50);
    title.draw(&Text::new(
        format!(
            "δ study (Fig. 3): {} point(s), {} seed(s), {} run(s) in each of {} · dots: seeds · line: mean · bars: min–max",
            study.points.len(),
            seeds,
            study.runs_per_env,
            study.environments.join(", ")
        ),
        (20, 18),
        ("sans-serif", 17).into_font(),
    ))?;
    let (x_lo, x_hi) = study
        .points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.delta), hi.max(p.delta))
        });
    let (x_lo, x_hi) = if x_lo.is_finite() {
        let pad = ((x_hi - x_lo) * 0.05).max(0.02);
        ((x_lo - pad).max(0.0), (x_hi + pad).min(1.0))
    } else {
        (0.0, 1.0)
    };
    for (area, (name, unit, metric, target)) in body.split_evenly((2, 2)).iter().zip(PANELS) {
        let series = by_delta(&study.points, metric);
        let target = target(&study.config);
        let y_hi = series
            .iter()
            .map(|e| e.3)
            .chain(target.map(|t| t.1))
            .fold(0.0f64, f64::max);
        let y_hi = if y_hi > 0.0 { y_hi * 1.1 } else { 1.0 };
        let mut chart = ChartBuilder::on(area)
            .caption(name, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(38)
            .y_label_area_size(56)
            .build_cartesian_2d(x_lo..x_hi, 0.0..y_hi)?;
        chart
            .configure_mesh()
            .x_desc("δ")
            .y_desc(unit)
            .y_label_formatter(&|y| tick(*y))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let blue = RGBColor(31, 119, 180);
        let red = RGBColor(214, 39, 40);
        let gray = RGBColor(90, 90, 90);
        if let Some((label, y)) = target {
            chart
                .draw_series(DashedLineSeries::new(
                    [(x_lo, y), (x_hi, y)],
                    6,
                    4,
                    gray.stroke_width(1),
                ))?
                .label(format!("{label} ({y:.0} {unit})"))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], gray));
        }
        chart
            .draw_series(LineSeries::new(
                series.iter().map(|e| (e.0, e.1)),
                blue.stroke_width(2),
            ))?
            .label("mean over seeds (bar: min–max)")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], blue.stroke_width(2)));
        chart.draw_series(
            series
                .iter()
                .map(|e| ErrorBar::new_vertical(e.0, e.2, e.1, e.3, blue.stroke_width(1), 8)),
        )?;
        chart
            .draw_series(series.iter().flat_map(|e| {
                e.4.iter()
                    .map(|&v| Circle::new((e.0, v), 3, red.filled()))
                    .collect::<Vec<_>>()
            }))?
            .label("one seed")
            .legend(move |(x, y)| Circle::new((x + 9, y), 3, red.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .label_font(("sans-serif", 12))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn the_figure_has_four_panels_and_a_dot_per_point() {
        let mut f = StudyFile::new(Config::embedded_default().unwrap(), 2, vec!["a".into()]);
        assert!(fig3_svg(&f).contains("<svg"), "an empty study still draws");
        for (d, s, r) in [(0.1, 1, 30), (0.1, 2, 40), (0.5, 1, 10), (0.5, 2, 12)] {
            f.insert(StudyPoint {
                delta: d,
                seed: s,
                rules: r,
                avg_velocity_change_cm_s: 1.0,
                avg_rd_cm: 40.0,
                avg_velocity_cm_s: 50.0,
                completed_runs: 2,
                total_runs: 2,
                collisions: 0,
                learn_wall_s: 0.1,
            });
        }
        let svg = fig3_svg(&f);
        for (name, ..) in PANELS {
            assert!(svg.contains(name), "{name}");
        }
        // A red dot per point and panel, and one in each panel's legend
        // (the error bars add a blue mean mark per δ).
        let circles = svg.matches("<circle").count();
        assert_eq!(
            svg.matches("fill=\"#D62728\"").count(),
            4 * 4 + 4,
            "{circles} circles in all"
        );
        assert!(
            svg.contains("reference distance (51 cm)")
                && svg.contains("maximum velocity (61 cm/s)")
        );
        let (mean, lo, hi) = {
            let s = by_delta(&f.points, PANELS[0].2);
            (s[0].1, s[0].2, s[0].3)
        };
        assert_eq!((mean, lo, hi), (35.0, 30.0, 40.0));
        assert_eq!(
            [
                tick(1.5999999999999999),
                tick(500.0),
                tick(0.0),
                tick(-0.25)
            ],
            ["1.6", "500", "0", "-0.25"]
        );
    }
}
