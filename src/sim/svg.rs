//! The path of a run over its environment as SVG: walls as lines, the
//! robot's centre as a circular mark at each control step (denser marks
//! mean slower, as in the paper's Fig. 4).

use std::fmt::Write;

use crate::sim::Environment;
use crate::sim::geometry::Vec2;
use crate::sim::route::Route;

/// The frame of a picture: world metres to SVG pixels (world y up, SVG
/// y down), fitted to every point it must show.
struct Canvas {
    lo: Vec2,
    hi: Vec2,
    scale: f64,
    width: f64,
    height: f64,
    body: String,
}

impl Canvas {
    const MARGIN_M: f64 = 0.5;

    fn new(env: &Environment, extra: &[Vec2], title: &str) -> Self {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in env
            .segments()
            .iter()
            .flat_map(|s| [s.a, s.b])
            .chain(extra.iter().copied())
        {
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        let (w_m, h_m) = (
            hi.x - lo.x + 2.0 * Self::MARGIN_M,
            hi.y - lo.y + 2.0 * Self::MARGIN_M,
        );
        let scale = 800.0 / w_m.max(h_m).max(1.0);
        let mut c = Self {
            lo,
            hi,
            scale,
            width: w_m * scale,
            height: h_m * scale + 30.0,
            body: String::new(),
        };
        let _ = writeln!(c.body, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let _ = writeln!(
            c.body,
            r#"<text x="10" y="20" font-family="sans-serif" font-size="16">{}</text>"#,
            escape(title)
        );
        for seg in env.segments() {
            c.line(
                &seg.a,
                &seg.b,
                r#"stroke="black" stroke-width="3" stroke-linecap="round""#,
            );
        }
        c
    }

    /// A line from `a` to `b` (metres) with the SVG attributes `style`.
    fn line(&mut self, a: &Vec2, b: &Vec2, style: &str) {
        let (p, q) = (self.px(a), self.px(b));
        let _ = writeln!(
            self.body,
            r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" {style}/>"#,
            p.0, p.1, q.0, q.1
        );
    }

    fn px(&self, p: &Vec2) -> (f64, f64) {
        (
            (p.x - self.lo.x + Self::MARGIN_M) * self.scale,
            (self.hi.y - p.y + Self::MARGIN_M) * self.scale + 30.0,
        )
    }

    /// A mark of radius `r_px` at `p`.
    fn mark(&mut self, p: &Vec2, r_px: f64, fill: &str, stroke: &str) {
        let c = self.px(p);
        let _ = writeln!(
            self.body,
            r#"<circle cx="{:.1}" cy="{:.1}" r="{r_px:.1}" fill="{fill}" stroke="{stroke}" stroke-width="1"/>"#,
            c.0, c.1
        );
    }

    /// Closes the picture with a 1 m scale bar.
    fn finish(mut self) -> String {
        let (w, h) = (self.width, self.height);
        let _ = writeln!(
            self.body,
            r#"<line x1="10" y1="{y:.0}" x2="{x2:.1}" y2="{y:.0}" stroke="gray" stroke-width="3"/><text x="{tx:.1}" y="{ty:.0}" font-family="sans-serif" font-size="12" fill="gray">1 m</text>"#,
            y = h - 10.0,
            x2 = 10.0 + self.scale,
            tx = 15.0 + self.scale,
            ty = h - 6.0
        );
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\">\n{}</svg>\n",
            self.body
        )
    }
}

/// An SVG picture of `env` with `path` (metres) and, if given, the
/// checkpoints of `route` (orange ticks pointing the route's way), titled
/// `title`.
pub fn path_svg(env: &Environment, path: &[Vec2], route: Option<&Route>, title: &str) -> String {
    let mut c = Canvas::new(env, path, title);
    // The route's checkpoints, each a short tick the way the route goes.
    for cp in route.map_or(&[][..], |r| r.checkpoints.as_slice()) {
        let a = Vec2::new(cp.at_m[0], cp.at_m[1]);
        let b = a + 0.2 * Vec2::new(cp.direction[0], cp.direction[1]);
        c.line(&a, &b, r#"stroke="orange" stroke-width="2""#);
    }
    let r = (0.03 * c.scale).max(1.5);
    for p in path {
        c.mark(p, r, "none", "steelblue");
    }
    if let Some(p) = path.first() {
        c.mark(p, r * 2.5, "seagreen", "seagreen");
    }
    c.finish()
}

/// An SVG picture of a map: its walls, the start pose (a dot and an arrow
/// along the heading) and `guide`, a closed path drawn dashed (e.g. where
/// the grown body can go round the followed wall).
pub fn map_svg(env: &Environment, guide: &[Vec2], body_radius_m: f64, title: &str) -> String {
    let mut c = Canvas::new(env, guide, title);
    if guide.len() > 1 {
        let pts: Vec<String> = guide
            .iter()
            .map(|p| {
                let q = c.px(p);
                format!("{:.1},{:.1}", q.0, q.1)
            })
            .collect();
        let _ = writeln!(
            c.body,
            r#"<polygon points="{}" fill="none" stroke="steelblue" stroke-width="1.5" stroke-dasharray="6 4"/>"#,
            pts.join(" ")
        );
    }
    let start = env.start_position();
    let heading = env.start.heading_deg.to_radians();
    let tip = start + Vec2::new(heading.cos(), heading.sin()) * 0.8;
    let (a, b) = (c.px(&start), c.px(&tip));
    let _ = writeln!(
        c.body,
        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="seagreen" stroke-width="3"/>"#,
        a.0, a.1, b.0, b.1
    );
    let body_px = body_radius_m * c.scale;
    c.mark(&start, body_px, "none", "seagreen");
    c.finish()
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
