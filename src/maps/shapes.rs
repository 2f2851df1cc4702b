//! The free space of a procedural map, built from rooms, corridors and
//! features by polygon union and difference (the `geo` crate), in metres.
//! Every size is drawn from the ranges named here; the generator then
//! checks the result (corner angles, segment lengths, solvability) and
//! draws again when it fails.

use std::f64::consts::TAU;

use geo::algorithm::buffer::{BufferStyle, LineCap, LineJoin};
use geo::{BooleanOps, Buffer, Coord, LineString, MultiPolygon, Polygon};
use rand::{Rng, RngExt};

/// Which boundary ring the robot should start beside.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Follow {
    /// The outer wall.
    Exterior,
    /// An obstacle inside (a block, a free-standing wall, a corridor's inner wall).
    Interior,
    /// Either.
    Any,
}

/// A free space and which of its walls to follow.
#[derive(Debug, Clone)]
pub struct Layout {
    /// The free space (the region the robot moves in).
    pub free: MultiPolygon,
    /// The wall to start beside.
    pub follow: Follow,
    /// What the map holds, for its description.
    pub features: Vec<String>,
}

/// Wall thickness between neighbouring rooms, m.
const WALL_M: f64 = 0.15;
/// How far a feature's polygon reaches past the wall it is cut from or
/// added to, so that union and difference leave no slivers, m.
const OVERLAP_M: f64 = 0.2;
/// Corridor widths, m.
pub const CORRIDOR_WIDTH_M: (f64, f64) = (0.8, 1.6);

fn poly(points: &[[f64; 2]]) -> Polygon {
    Polygon::new(
        LineString::new(points.iter().map(|p| Coord { x: p[0], y: p[1] }).collect()),
        vec![],
    )
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Polygon {
    poly(&[[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
}

fn mp(p: Polygon) -> MultiPolygon {
    MultiPolygon::new(vec![p])
}

fn uniform<R: Rng + ?Sized>(rng: &mut R, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// A frame on one edge of an axis-aligned room: `u` along the wall
/// (counter-clockwise round the room), `v` into the room.
#[derive(Debug, Clone, Copy)]
struct EdgeFrame {
    origin: [f64; 2],
    along: [f64; 2],
    inward: [f64; 2],
    length_m: f64,
}

impl EdgeFrame {
    fn at(&self, u: f64, v: f64) -> [f64; 2] {
        [
            self.origin[0] + u * self.along[0] + v * self.inward[0],
            self.origin[1] + u * self.along[1] + v * self.inward[1],
        ]
    }

    fn poly(&self, uv: &[[f64; 2]]) -> Polygon {
        poly(&uv.iter().map(|p| self.at(p[0], p[1])).collect::<Vec<_>>())
    }
}

/// An axis-aligned room `[x0, x1] × [y0, y1]`.
#[derive(Debug, Clone, Copy)]
struct Room {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Room {
    fn polygon(&self) -> Polygon {
        rect(self.x0, self.y0, self.x1, self.y1)
    }

    /// Edge 0 bottom, 1 right, 2 top, 3 left, each counter-clockwise.
    fn edge(&self, k: usize) -> EdgeFrame {
        let (w, h) = (self.x1 - self.x0, self.y1 - self.y0);
        match k % 4 {
            0 => EdgeFrame {
                origin: [self.x0, self.y0],
                along: [1.0, 0.0],
                inward: [0.0, 1.0],
                length_m: w,
            },
            1 => EdgeFrame {
                origin: [self.x1, self.y0],
                along: [0.0, 1.0],
                inward: [-1.0, 0.0],
                length_m: h,
            },
            2 => EdgeFrame {
                origin: [self.x1, self.y1],
                along: [-1.0, 0.0],
                inward: [0.0, -1.0],
                length_m: w,
            },
            _ => EdgeFrame {
                origin: [self.x0, self.y1],
                along: [0.0, -1.0],
                inward: [1.0, 0.0],
                length_m: h,
            },
        }
    }
}

/// Adds 1 to `max_features` features on the edges of `room` (never on
/// the edges in `skip`): notches and wedges cut into the room, alcoves
/// (straight, slanted or V-shaped dead ends) added to it, stubs
/// (free-standing walls from the wall into the room).
fn room_features<R: Rng + ?Sized>(
    rng: &mut R,
    room: &Room,
    skip: &[usize],
    max_features: usize,
    free: &mut MultiPolygon,
    names: &mut Vec<String>,
) {
    let edges: Vec<usize> = (0..4).filter(|k| !skip.contains(k)).collect();
    if edges.is_empty() {
        return;
    }
    let n = rng.random_range(1..=max_features);
    let short = (room.x1 - room.x0).min(room.y1 - room.y0);
    for _ in 0..n {
        let e = room.edge(edges[rng.random_range(0..edges.len())]);
        let (feature, name) = match rng.random_range(0..5) {
            0 => notch(rng, &e),
            1 => wedge(rng, &e),
            2 => alcove(rng, &e),
            3 => v_alcove(rng, &e),
            _ => stub(rng, &e, short),
        };
        *free = match feature {
            Feature::Cut(p) => free.difference(&p),
            Feature::Added(p) => free.union(&mp(p)),
        };
        names.push(name.into());
    }
}

/// A feature of a room's wall: a shape cut from the free space (into the
/// room) or added to it (out of the room).
enum Feature {
    Cut(Polygon),
    Added(Polygon),
}

/// A rectangular notch cut into the room.
fn notch<R: Rng + ?Sized>(rng: &mut R, e: &EdgeFrame) -> (Feature, &'static str) {
    let w = uniform(rng, 0.5, 1.5);
    let d = uniform(rng, 0.3, 1.0);
    let u = uniform(rng, 0.8, (e.length_m - w - 0.8).max(0.8));
    let p = e.poly(&[[u, -OVERLAP_M], [u + w, -OVERLAP_M], [u + w, d], [u, d]]);
    (Feature::Cut(p), "notch")
}

/// A wedge: a triangle cut into the room, apex 60-120 degrees.
fn wedge<R: Rng + ?Sized>(rng: &mut R, e: &EdgeFrame) -> (Feature, &'static str) {
    let apex = uniform(rng, 60.0, 120.0).to_radians();
    let w = uniform(rng, 0.6, 1.6);
    let d = (w / 2.0) / (apex / 2.0).tan();
    let u = uniform(rng, 0.8, (e.length_m - w - 0.8).max(0.8));
    let p = e.poly(&[
        [u, -OVERLAP_M],
        [u + w, -OVERLAP_M],
        [u + w, 0.0],
        [u + w / 2.0, d],
        [u, 0.0],
    ]);
    (Feature::Cut(p), "wedge")
}

/// An alcove (a dead end when narrow), straight or slanted by up to 30
/// degrees.
fn alcove<R: Rng + ?Sized>(rng: &mut R, e: &EdgeFrame) -> (Feature, &'static str) {
    let w = uniform(rng, 1.0, 2.5);
    let depth = uniform(rng, 1.0, 2.5);
    let slant = if rng.random_bool(0.5) {
        depth * uniform(rng, -30.0, 30.0).to_radians().tan()
    } else {
        0.0
    };
    let u = uniform(rng, 0.8, (e.length_m - w - 0.8 - slant.abs()).max(0.8));
    let u = if slant < 0.0 { u - slant } else { u };
    let p = e.poly(&[
        [u, OVERLAP_M],
        [u + w, OVERLAP_M],
        [u + w + slant, -depth],
        [u + slant, -depth],
    ]);
    let name = if slant == 0.0 {
        "alcove"
    } else {
        "slanted alcove"
    };
    (Feature::Added(p), name)
}

/// A V-shaped alcove, apex 60-100 degrees.
fn v_alcove<R: Rng + ?Sized>(rng: &mut R, e: &EdgeFrame) -> (Feature, &'static str) {
    let apex = uniform(rng, 60.0, 100.0).to_radians();
    let w = uniform(rng, 1.6, 3.0);
    let depth = (w / 2.0) / (apex / 2.0).tan();
    let u = uniform(rng, 0.8, (e.length_m - w - 0.8).max(0.8));
    let p = e.poly(&[[u, OVERLAP_M], [u + w, OVERLAP_M], [u + w / 2.0, -depth]]);
    (Feature::Added(p), "V alcove")
}

/// A stub: a thin free-standing wall from the wall into the room, at
/// 60-120 degrees to it, at most 0.45 of the room's `short` side long.
fn stub<R: Rng + ?Sized>(rng: &mut R, e: &EdgeFrame, short: f64) -> (Feature, &'static str) {
    let angle = uniform(rng, 60.0, 120.0).to_radians();
    let len = uniform(rng, 1.2, (0.45 * short).clamp(1.2, 3.0));
    let u = uniform(rng, 1.2, (e.length_m - 1.2).max(1.2));
    let (cos, sin) = (angle.cos(), angle.sin());
    let thickness = 0.1;
    // A point of the stub at height v above the wall, `off` along the
    // wall from its first side.
    let at = |off: f64, v: f64| [u + off + v * cos / sin, v];
    let (side, tip) = (thickness / sin, len * sin);
    let p = e.poly(&[
        at(0.0, -OVERLAP_M),
        at(side, -OVERLAP_M),
        at(side, tip),
        at(0.0, tip),
    ]);
    (Feature::Cut(p), "stub")
}

/// Rooms: one room (6-11 m × 5-8 m) or two joined by a doorway
/// (0.9-1.5 m) through a 0.15 m wall, with notches, wedges, alcoves and
/// stubs, and sometimes a block or a free-standing wall inside.
pub fn rooms<R: Rng + ?Sized>(rng: &mut R) -> Layout {
    let w = uniform(rng, 6.0, 11.0);
    let h = uniform(rng, 5.0, 8.0);
    let room = Room {
        x0: 0.0,
        y0: 0.0,
        x1: w,
        y1: h,
    };
    let mut free = mp(room.polygon());
    let mut features = vec!["room".to_string()];
    let mut skip = Vec::new();
    if rng.random_bool(0.5) {
        let w2 = uniform(rng, 4.0, 7.0);
        let h2 = uniform(rng, 4.0, h + 2.0);
        let y2 = uniform(rng, -1.0, h - h2 + 1.0);
        let room2 = Room {
            x0: w + WALL_M,
            y0: y2,
            x1: w + WALL_M + w2,
            y1: y2 + h2,
        };
        let (lo, hi) = (y2.max(0.0), (y2 + h2).min(h));
        let door = uniform(rng, 0.9, 1.5);
        if hi - lo >= door + 0.8 {
            let dy = uniform(rng, lo + 0.4, hi - 0.4 - door);
            free = free.union(&mp(room2.polygon())).union(&mp(rect(
                w - OVERLAP_M,
                dy,
                w + WALL_M + OVERLAP_M,
                dy + door,
            )));
            features.push(format!("doorway {door:.2} m"));
            room_features(rng, &room2, &[3], 2, &mut free, &mut features);
            skip.push(1);
        }
    }
    room_features(rng, &room, &skip, 4, &mut free, &mut features);
    let mut follow = Follow::Exterior;
    if rng.random_bool(0.4) {
        // An obstacle inside the first room, at least 1.6 m from its walls.
        let (bw, bh) = if rng.random_bool(0.5) {
            (uniform(rng, 1.0, 3.0), uniform(rng, 0.8, 2.0))
        } else {
            (uniform(rng, 2.5, 4.5), 0.1)
        };
        let (bw, bh) = if rng.random_bool(0.5) {
            (bw, bh)
        } else {
            (bh, bw)
        };
        let (mx, my) = (w - bw - 3.2, h - bh - 3.2);
        if mx > 0.0 && my > 0.0 {
            let (x, y) = (1.6 + uniform(rng, 0.0, mx), 1.6 + uniform(rng, 0.0, my));
            free = free.difference(&rect(x, y, x + bw, y + bh));
            features.push(
                if bw.min(bh) < 0.2 {
                    "free-standing wall"
                } else {
                    "block"
                }
                .into(),
            );
            if rng.random_bool(0.5) {
                follow = Follow::Interior;
            }
        }
    }
    Layout {
        free,
        follow,
        features,
    }
}

/// A closed corridor of width `width_m` (mitred corners) along the
/// polygon `centre`.
fn corridor_loop(centre: &Polygon, width_m: f64) -> MultiPolygon {
    let style = |d: f64| BufferStyle::new(d).line_join(LineJoin::Miter(0.3));
    let outer = centre.buffer_with_style(style(width_m / 2.0));
    let inner = centre.buffer_with_style(style(-width_m / 2.0));
    outer.difference(&inner)
}

/// An open corridor of width `width_m` along `points` (square ends).
fn corridor_path(points: &[[f64; 2]], width_m: f64) -> MultiPolygon {
    let line = LineString::new(points.iter().map(|p| Coord { x: p[0], y: p[1] }).collect());
    line.buffer_with_style(
        BufferStyle::new(width_m / 2.0)
            .line_join(LineJoin::Miter(0.3))
            .line_cap(LineCap::Square),
    )
}

/// Corridors: a loop 0.8-1.6 m wide along a star-shaped polygon of 4-7
/// corners (3-6.5 m from its centre), sometimes with a dead-end branch or a
/// bay on its outer side.
pub fn corridors<R: Rng + ?Sized>(rng: &mut R) -> Layout {
    let n = rng.random_range(4..=7);
    let pts: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = TAU * (i as f64 + uniform(rng, -0.3, 0.3)) / n as f64;
            let r = uniform(rng, 3.0, 6.5);
            [r * a.cos(), r * a.sin()]
        })
        .collect();
    let centre = poly(&pts);
    let width = uniform(rng, CORRIDOR_WIDTH_M.0, CORRIDOR_WIDTH_M.1);
    let mut free = corridor_loop(&centre, width);
    let mut features = vec![format!("corridor loop {width:.2} m wide")];
    // Outward branches from the middle of random edges.
    for _ in 0..rng.random_range(0..=2) {
        let i = rng.random_range(0..n);
        let (p, q) = (pts[i], pts[(i + 1) % n]);
        let mid = [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0];
        let len = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
        // Outward normal of a counter-clockwise polygon's edge.
        let out = [(q[1] - p[1]) / len, -(q[0] - p[0]) / len];
        if rng.random_bool(0.6) {
            let l = uniform(rng, 1.0, 2.5);
            let bw = uniform(rng, 0.9, 1.4).max(width);
            free = free.union(&corridor_path(
                &[
                    mid,
                    [
                        mid[0] + out[0] * (width / 2.0 + l),
                        mid[1] + out[1] * (width / 2.0 + l),
                    ],
                ],
                bw,
            ));
            features.push(format!("dead-end branch {bw:.2} m wide"));
        } else {
            let (bw, bd) = (uniform(rng, 1.5, 2.5), uniform(rng, 1.2, 2.0));
            let along = [-out[1], out[0]];
            let c = |u: f64, v: f64| {
                [
                    mid[0] + u * along[0] + v * out[0],
                    mid[1] + u * along[1] + v * out[1],
                ]
            };
            free = free.union(&mp(poly(&[
                c(-bw / 2.0, 0.0),
                c(bw / 2.0, 0.0),
                c(bw / 2.0, width / 2.0 + bd),
                c(-bw / 2.0, width / 2.0 + bd),
            ])));
            features.push("bay".into());
        }
    }
    Layout {
        free,
        follow: Follow::Any,
        features,
    }
}

/// Two rooms joined by a corridor 0.8-1.6 m wide and 2-5 m long (straight
/// or bent once by 30-80 degrees), each room with features of its own.
pub fn room_corridor_room<R: Rng + ?Sized>(rng: &mut R) -> Layout {
    let (w1, h1) = (uniform(rng, 5.0, 8.0), uniform(rng, 4.5, 7.0));
    let room1 = Room {
        x0: 0.0,
        y0: 0.0,
        x1: w1,
        y1: h1,
    };
    let width = uniform(rng, CORRIDOR_WIDTH_M.0, CORRIDOR_WIDTH_M.1);
    let len = uniform(rng, 2.0, 5.0);
    let y_start = uniform(rng, 1.2, h1 - 1.2);
    let mut path = vec![[w1 - OVERLAP_M, y_start], [w1 + len / 2.0, y_start]];
    let bend = if rng.random_bool(0.5) {
        let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        sign * uniform(rng, 30.0, 80.0).to_radians()
    } else {
        0.0
    };
    let last = [
        w1 + len / 2.0 + (len / 2.0) * bend.cos(),
        y_start + (len / 2.0) * bend.sin(),
    ];
    path.push(last);
    // The second room's left wall is where the corridor ends; its door
    // is the corridor's end, so the corridor runs on into it.
    let (w2, h2) = (uniform(rng, 4.5, 7.0), uniform(rng, 4.0, 6.5));
    let y2 = last[1] - uniform(rng, 1.2, h2 - 1.2);
    let x2 = last[0];
    let room2 = Room {
        x0: x2,
        y0: y2,
        x1: x2 + w2,
        y1: y2 + h2,
    };
    path.push([x2 + OVERLAP_M, last[1]]);
    let mut free = mp(room1.polygon())
        .union(&mp(room2.polygon()))
        .union(&corridor_path(&path, width));
    let mut features = vec![
        "room".to_string(),
        format!("corridor {width:.2} m wide"),
        "room".to_string(),
    ];
    room_features(rng, &room1, &[1], 2, &mut free, &mut features);
    room_features(rng, &room2, &[3], 2, &mut free, &mut features);
    Layout {
        free,
        follow: Follow::Exterior,
        features,
    }
}
