//! The path of a run over its environment as SVG: walls as lines, the
//! robot's centre as a circular mark at each control step (denser marks
//! mean slower, as in the paper's Fig. 4).

use std::fmt::Write;

use crate::sim::Environment;
use crate::sim::geometry::Vec2;

/// An SVG picture of `env` with `path` (metres), titled `title`.
pub fn path_svg(env: &Environment, path: &[Vec2], title: &str) -> String {
    let segs = env.segments();
    let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in segs
        .iter()
        .flat_map(|s| [s.a, s.b])
        .chain(path.iter().copied())
    {
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    let margin = 0.5;
    let (w_m, h_m) = (hi.x - lo.x + 2.0 * margin, hi.y - lo.y + 2.0 * margin);
    let scale = 800.0 / w_m.max(h_m).max(1.0);
    let (w, h) = (w_m * scale, h_m * scale + 30.0);
    // World y up, SVG y down.
    let px = |p: &Vec2| {
        (
            (p.x - lo.x + margin) * scale,
            (hi.y - p.y + margin) * scale + 30.0,
        )
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="10" y="20" font-family="sans-serif" font-size="16">{}</text>"#,
        escape(title)
    );
    for seg in &segs {
        let (a, b) = (px(&seg.a), px(&seg.b));
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="black" stroke-width="3" stroke-linecap="round"/>"#,
            a.0, a.1, b.0, b.1
        );
    }
    let r = (0.03 * scale).max(1.5);
    for p in path {
        let c = px(p);
        let _ = writeln!(
            s,
            r#"<circle cx="{:.1}" cy="{:.1}" r="{r:.1}" fill="none" stroke="steelblue" stroke-width="1"/>"#,
            c.0, c.1
        );
    }
    if let Some(p) = path.first() {
        let c = px(p);
        let _ = writeln!(
            s,
            r#"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="seagreen"/>"#,
            c.0,
            c.1,
            r * 2.5
        );
    }
    // A 1 m scale bar.
    let _ = writeln!(
        s,
        r#"<line x1="10" y1="{y:.0}" x2="{x2:.1}" y2="{y:.0}" stroke="gray" stroke-width="3"/><text x="{tx:.1}" y="{ty:.0}" font-family="sans-serif" font-size="12" fill="gray">1 m</text>"#,
        y = h - 10.0,
        x2 = 10.0 + scale,
        tx = 15.0 + scale,
        ty = h - 6.0
    );
    s.push_str("</svg>\n");
    s
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
