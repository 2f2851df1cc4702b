//! Inline SVG for `report.html`: line and scatter plots with axes, and
//! a map with the robot's paths (no script, no external resource).

use std::fmt::Write;

use super::esc;

/// One series of a plot.
#[derive(Debug, Clone)]
pub(super) struct Series {
    /// Its name, in the legend.
    pub(super) name: String,
    /// Its points (x, y); non-finite ones are left out.
    pub(super) points: Vec<(f64, f64)>,
    /// Its colour (CSS).
    pub(super) color: &'static str,
    /// Points only (a scatter), no line.
    pub(super) dots: bool,
}

/// "Nice" tick values covering `lo..=hi`, about `n` of them.
fn ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let span = (hi - lo).max(1e-9);
    let raw = span / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() * step;
    let mut out = Vec::new();
    let mut t = first;
    while t <= hi + step * 1e-9 && out.len() < 50 {
        out.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        t += step;
    }
    out
}

/// A tick label: as few decimals as the value needs (at most 3).
fn label(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A plot of `series` with a title and axis labels, `w` × `h` pixels.
pub(super) fn plot(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> String {
    let (w, h) = (420.0, 260.0);
    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg class="plot" viewBox="0 0 {w} {h}" width="{w}" height="{h}" role="img"><title>{t}</title><text x="{cx}" y="16" class="pt">{t}</text>"#,
        t = esc(title),
        cx = w / 2.0
    );
    let Some(frame) = Frame::of(series, w, h) else {
        let _ = write!(
            svg,
            r#"<text x="{}" y="{}" class="empty">no data</text></svg>"#,
            w / 2.0,
            h / 2.0
        );
        return svg;
    };
    frame.axes(&mut svg, x_label, y_label);
    for (k, s) in series.iter().enumerate() {
        frame.series(&mut svg, k, s);
    }
    svg.push_str("</svg>");
    svg
}

/// A plot's frame: its size and margins, px, and the ranges it shows.
struct Frame {
    w: f64,
    h: f64,
    left: f64,
    right: f64,
    top: f64,
    bottom: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    /// The frame of `series` in a `w` × `h` plot: the points' ranges, the
    /// y range padded by 6 % (down to 0 when it is close), a flat range
    /// widened; `None` with no finite point.
    fn of(series: &[Series], w: f64, h: f64) -> Option<Self> {
        let pts = series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|(x, y)| x.is_finite() && y.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for (x, y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x0 > x1 {
            return None;
        }
        if (y1 - y0).abs() < 1e-9 {
            y0 -= 1.0;
            y1 += 1.0;
        }
        let pad = (y1 - y0) * 0.06;
        let (y0, y1) = (
            if y0 >= 0.0 && y0 - pad < 0.0 {
                0.0
            } else {
                y0 - pad
            },
            y1 + pad,
        );
        if (x1 - x0).abs() < 1e-9 {
            x0 -= 0.5;
            x1 += 0.5;
        }
        Some(Self {
            w,
            h,
            left: 56.0,
            right: 12.0,
            top: 40.0,
            bottom: 44.0,
            x: (x0, x1),
            y: (y0, y1),
        })
    }

    /// Pixel column of `x`.
    fn sx(&self, x: f64) -> f64 {
        self.left + (x - self.x.0) / (self.x.1 - self.x.0) * (self.w - self.left - self.right)
    }

    /// Pixel row of `y`.
    fn sy(&self, y: f64) -> f64 {
        self.h
            - self.bottom
            - (y - self.y.0) / (self.y.1 - self.y.0) * (self.h - self.top - self.bottom)
    }

    /// The frame, its grid lines with their ticks, and the axis labels.
    fn axes(&self, svg: &mut String, x_label: &str, y_label: &str) {
        let (w, h, left, right, top, bottom) =
            (self.w, self.h, self.left, self.right, self.top, self.bottom);
        let _ = write!(
            svg,
            r#"<rect x="{left}" y="{top}" width="{}" height="{}" class="frame"/>"#,
            w - left - right,
            h - top - bottom
        );
        for t in ticks(self.x.0, self.x.1, 6) {
            let x = self.sx(t);
            let _ = write!(
                svg,
                r#"<line x1="{x:.1}" y1="{}" x2="{x:.1}" y2="{}" class="grid"/><text x="{x:.1}" y="{}" class="tx">{}</text>"#,
                top,
                h - bottom,
                h - bottom + 14.0,
                label(t)
            );
        }
        for t in ticks(self.y.0, self.y.1, 5) {
            let y = self.sy(t);
            let _ = write!(
                svg,
                r#"<line x1="{left}" y1="{y:.1}" x2="{}" y2="{y:.1}" class="grid"/><text x="{}" y="{:.1}" class="ty">{}</text>"#,
                w - right,
                left - 4.0,
                y + 3.5,
                label(t)
            );
        }
        let _ = write!(
            svg,
            r#"<text x="{}" y="{}" class="ax">{}</text><text transform="translate(14 {}) rotate(-90)" class="ax">{}</text>"#,
            left + (w - left - right) / 2.0,
            h - 8.0,
            esc(x_label),
            top + (h - top - bottom) / 2.0,
            esc(y_label)
        );
    }

    /// Series `s`, the `k`-th: its line (unless dots), its points, and its
    /// legend entry in one row above the frame.
    fn series(&self, svg: &mut String, k: usize, s: &Series) {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        if !s.dots && pts.len() > 1 {
            let line: String = pts
                .iter()
                .map(|&(x, y)| format!("{:.1},{:.1} ", self.sx(x), self.sy(y)))
                .collect();
            let _ = write!(
                svg,
                r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.8"/>"#,
                line.trim_end(),
                s.color
            );
        }
        for &(x, y) in &pts {
            let _ = write!(
                svg,
                r#"<circle cx="{:.1}" cy="{:.1}" r="{}" fill="{}"><title>{}: {} at {}</title></circle>"#,
                self.sx(x),
                self.sy(y),
                if s.dots { 2.6 } else { 1.8 },
                s.color,
                esc(&s.name),
                label(y),
                label(x)
            );
        }
        let lx = self.left + 130.0 * k as f64;
        let _ = write!(
            svg,
            r#"<rect x="{lx}" y="27" width="10" height="3" fill="{}"/><text x="{}" y="31" class="lg">{}</text>"#,
            s.color,
            lx + 14.0,
            esc(&s.name)
        );
    }
}

/// A map's walls: each a polyline in metres, and whether it is closed.
pub(super) type Walls = Vec<(Vec<(f64, f64)>, bool)>;

/// One run's path on a map, for [`map`].
#[derive(Debug, Clone)]
pub(super) struct RunPath {
    /// Robot centre at every control step, m.
    pub(super) points_m: Vec<(f64, f64)>,
    /// Went round and came back.
    pub(super) completed: bool,
    /// Touched a wall (at the last point).
    pub(super) collided: bool,
}

/// A map's walls with the runs' paths: run 0 drawn dark, the others
/// faint; a red cross where a run collided, an orange square where one
/// ended without completing; the start in green. `w` pixels wide.
pub(super) fn map(title: &str, walls: &Walls, runs: &[RunPath], w: f64) -> String {
    let all = walls
        .iter()
        .flat_map(|(p, _)| p.iter())
        .chain(runs.iter().flat_map(|r| r.points_m.iter()));
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return format!(
            r#"<svg class="map" width="{w}" height="40"><text x="4" y="20">{}: no walls</text></svg>"#,
            esc(title)
        );
    }
    let pad = 0.3;
    let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
    let scale = w / (x1 - x0);
    let h = ((y1 - y0) * scale).clamp(40.0, 2.0 * w);
    let tx = |x: f64| (x - x0) * scale;
    let ty = |y: f64| (y1 - y) * scale;
    let pts = |p: &[(f64, f64)], step: usize| -> String {
        let mut s = String::new();
        let last = p.len().saturating_sub(1);
        for (i, &(x, y)) in p.iter().enumerate() {
            if i % step == 0 || i == last {
                let _ = write!(s, "{:.1},{:.1} ", tx(x), ty(y));
            }
        }
        s.trim_end().to_string()
    };
    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg class="map" viewBox="0 0 {w:.0} {h:.0}" width="{w:.0}" height="{h:.0}" role="img"><title>{}</title>"#,
        esc(title)
    );
    for (p, closed) in walls {
        let tag = if *closed { "polygon" } else { "polyline" };
        let _ = write!(svg, r#"<{tag} points="{}" class="wall"/>"#, pts(p, 1));
    }
    // Faint runs first, run 0 on top.
    for (k, r) in runs.iter().enumerate().rev() {
        let class = if k == 0 { "run0" } else { "run" };
        let _ = write!(
            svg,
            r#"<polyline points="{}" class="{class}"/>"#,
            pts(&r.points_m, 2)
        );
    }
    for (k, r) in runs.iter().enumerate() {
        let Some(&(x, y)) = r.points_m.last() else {
            continue;
        };
        let (x, y) = (tx(x), ty(y));
        if r.collided {
            let _ = write!(
                svg,
                r#"<path d="M{:.1} {:.1}l6 6m0 -6l-6 6" class="hit"><title>run {k}: collision</title></path>"#,
                x - 3.0,
                y - 3.0
            );
        } else if !r.completed {
            let _ = write!(
                svg,
                r#"<rect x="{:.1}" y="{:.1}" width="5" height="5" class="unfinished"><title>run {k}: not completed</title></rect>"#,
                x - 2.5,
                y - 2.5
            );
        }
    }
    if let Some(&(x, y)) = runs.first().and_then(|r| r.points_m.first()) {
        let _ = write!(
            svg,
            r#"<circle cx="{:.1}" cy="{:.1}" r="3" class="start"><title>start</title></circle>"#,
            tx(x),
            ty(y)
        );
    }
    svg.push_str("</svg>");
    svg
}

#[cfg(test)]
mod tests {
    use super::{label, ticks};

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(ticks(0.0, 10.0, 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let t = ticks(0.06, 0.9, 6);
        assert!(t.first().is_some_and(|&v| v >= 0.06) && t.last().is_some_and(|&v| v <= 0.9));
        assert_eq!(label(0.25), "0.25");
        assert_eq!(label(100.0), "100");
    }
}
