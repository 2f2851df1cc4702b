//! Is an environment solvable by a right-hand wall follower? A geometric
//! check, independent of any controller: the robot's body grown by a
//! margin must be able to go everywhere in the free space it starts in,
//! without a passage pinching shut, and the path it follows must take it
//! far enough from the start for a run to count as completed.

use geo::algorithm::buffer::{BufferStyle, LineCap};
use geo::{
    Area, BooleanOps, Buffer, Contains, Coord, Distance, Euclidean, Length, LineString,
    MultiPolygon, Orient, Point, Polygon, orient::Direction,
};

use crate::sim::{Environment, SimulatorConfig};

/// What the check found in a solvable environment.
#[derive(Debug, Clone, PartialEq)]
pub struct Solvability {
    /// Length of the clearance path around the wall the robot starts
    /// beside (the eroded free space's boundary nearest the start), m.
    pub path_length_m: f64,
    /// Farthest the clearance path goes from the start, m.
    pub path_reach_m: f64,
    /// The clearance path, closed (first point repeated at the end).
    pub path: Vec<[f64; 2]>,
    /// Sharpest corner of the free space the robot starts in, degrees
    /// measured inside the free space (90: a room's corner).
    pub min_corner_deg: f64,
    /// Widest corner, degrees (270: going round a convex corner).
    pub max_corner_deg: f64,
    /// Shortest wall segment, m.
    pub shortest_segment_m: f64,
    /// Boundary rings of the free space (1 + the obstacles inside it).
    pub rings: usize,
}

/// Why an environment is not solvable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct Unsolvable(pub String);

/// The room the check leaves on each side of the body by default, m.
pub const SOLVABLE_MARGIN_M: f64 = 0.1;

/// Open walls are thickened to this, m, to become obstacles.
const OPEN_WALL_THICKNESS_M: f64 = 0.02;

fn ring_of(points: &[[f64; 2]]) -> LineString {
    let mut ring: Vec<Coord> = points.iter().map(|p| Coord { x: p[0], y: p[1] }).collect();
    if let Some(&first) = ring.first() {
        ring.push(first);
    }
    LineString::new(ring)
}

/// The connected free region the start lies in, oriented (exterior
/// counter-clockwise, holes clockwise: free space on the left).
fn free_space(env: &Environment) -> Result<Polygon, Unsolvable> {
    let start = Point::new(env.start.x_m, env.start.y_m);
    let mut closed: Vec<Polygon> = Vec::new();
    let mut open: Vec<MultiPolygon> = Vec::new();
    for w in &env.wall {
        if w.closed {
            closed.push(Polygon::new(ring_of(&w.points_m), vec![]));
        } else {
            let line = LineString::new(
                w.points_m
                    .iter()
                    .map(|p| Coord { x: p[0], y: p[1] })
                    .collect(),
            );
            open.push(line.buffer_with_style(
                BufferStyle::new(OPEN_WALL_THICKNESS_M / 2.0).line_cap(LineCap::Square),
            ));
        }
    }
    // The container: the smallest closed wall around the start, if any.
    let container = closed
        .iter()
        .enumerate()
        .filter(|(_, p)| p.contains(&start))
        .min_by(|a, b| a.1.unsigned_area().total_cmp(&b.1.unsigned_area()))
        .map(|(i, _)| i);
    let outer = match container {
        Some(i) => MultiPolygon::new(vec![closed[i].clone()]),
        None => {
            // An open world: a box 10 m beyond every wall.
            let pts = env.wall.iter().flat_map(|w| w.points_m.iter());
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for p in pts {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let (lo, hi) = ([lo[0] - 10.0, lo[1] - 10.0], [hi[0] + 10.0, hi[1] + 10.0]);
            MultiPolygon::new(vec![Polygon::new(
                ring_of(&[lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]]),
                vec![],
            )])
        }
    };
    let mut free = outer;
    for (i, p) in closed.iter().enumerate() {
        if Some(i) != container && !p.contains(&start) {
            free = free.difference(p);
        }
    }
    for o in &open {
        free = free.difference(o);
    }
    let region = free
        .0
        .into_iter()
        .find(|p| p.contains(&start))
        .ok_or_else(|| Unsolvable("the start is not in free space".into()))?;
    Ok(region.orient(Direction::Default))
}

/// The rings of a polygon, exterior first, as open point lists.
pub(crate) fn rings(p: &Polygon) -> Vec<Vec<[f64; 2]>> {
    std::iter::once(p.exterior())
        .chain(p.interiors())
        .map(|r| {
            let mut pts: Vec<[f64; 2]> = r.coords().map(|c| [c.x, c.y]).collect();
            if pts.len() > 1 && pts.first() == pts.last() {
                pts.pop();
            }
            pts
        })
        .collect()
}

/// The corner angles of a ring with free space on its left, degrees
/// inside the free space: 180 − the left turn at each vertex.
pub(crate) fn corner_angles_deg(ring: &[[f64; 2]]) -> Vec<f64> {
    let n = ring.len();
    (0..n)
        .map(|i| {
            let (p, q, r) = (ring[(i + n - 1) % n], ring[i], ring[(i + 1) % n]);
            let u = [q[0] - p[0], q[1] - p[1]];
            let v = [r[0] - q[0], r[1] - q[1]];
            let turn = (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1]);
            180.0 - turn.to_degrees()
        })
        .collect()
}

/// Checks that a right-hand wall follower can go round the wall the
/// robot starts beside: the free space it starts in, eroded by the body
/// radius plus `margin_m`, is one connected region with as many holes as
/// the free space (no passage narrower than the grown body, no obstacle
/// sealed off or merged with another), holds the start, and its boundary
/// nearest the start (the path) reaches farther than the simulator's
/// `leave_distance_m` from it by at least 1 m.
pub fn check_solvable(
    env: &Environment,
    sim: &SimulatorConfig,
    margin_m: f64,
) -> Result<Solvability, Unsolvable> {
    let region = free_space(env)?;
    let clearance_m = sim.body_radius_m() + margin_m;
    let eroded = region.buffer(-clearance_m);
    if eroded.0.len() != 1 {
        return Err(Unsolvable(format!(
            "a passage narrower than {:.2} m (the body with {margin_m} m on each side) splits the free space into {} parts",
            2.0 * clearance_m,
            eroded.0.len()
        )));
    }
    let reach = &eroded.0[0];
    if reach.interiors().len() != region.interiors().len() {
        return Err(Unsolvable(format!(
            "an obstacle stands closer than {:.2} m to another wall: {} obstacles in the free space, {} once the body is grown",
            2.0 * clearance_m,
            region.interiors().len(),
            reach.interiors().len()
        )));
    }
    let start = Point::new(env.start.x_m, env.start.y_m);
    if !reach.contains(&start) {
        return Err(Unsolvable(format!(
            "the start is closer than {clearance_m:.2} m to a wall"
        )));
    }
    let path_ring = std::iter::once(reach.exterior())
        .chain(reach.interiors())
        .min_by(|a, b| {
            Euclidean
                .distance(&start, *a)
                .total_cmp(&Euclidean.distance(&start, *b))
        })
        .ok_or_else(|| Unsolvable("the eroded free space has no boundary".into()))?;
    let path: Vec<[f64; 2]> = path_ring.coords().map(|c| [c.x, c.y]).collect();
    let path_reach_m = path
        .iter()
        .map(|p| ((p[0] - env.start.x_m).powi(2) + (p[1] - env.start.y_m).powi(2)).sqrt())
        .fold(0.0, f64::max);
    if path_reach_m < sim.leave_distance_m + 1.0 {
        return Err(Unsolvable(format!(
            "the path round the start's wall goes only {path_reach_m:.2} m from the start; a run completes after leaving it by {} m",
            sim.leave_distance_m
        )));
    }
    let free_rings = rings(&region);
    let angles: Vec<f64> = free_rings
        .iter()
        .flat_map(|r| corner_angles_deg(r))
        .collect();
    let shortest_segment_m = env
        .segments()
        .iter()
        .map(|s| s.length())
        .fold(f64::INFINITY, f64::min);
    Ok(Solvability {
        path_length_m: Euclidean.length(path_ring),
        path_reach_m,
        path,
        min_corner_deg: angles.iter().copied().fold(f64::INFINITY, f64::min),
        max_corner_deg: angles.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        shortest_segment_m,
        rings: free_rings.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sim() -> SimulatorConfig {
        SimulatorConfig::default()
    }

    #[test]
    fn the_shipped_environments_are_solvable() {
        for env in Environment::shipped(sim().body_radius_m()).unwrap() {
            let s =
                check_solvable(&env, &sim(), 0.1).unwrap_or_else(|e| panic!("{}: {e}", env.name));
            assert!(s.path_length_m > 20.0, "{}: {s:?}", env.name);
            assert!(
                (89.0..=91.0).contains(&s.min_corner_deg),
                "{}: {}",
                env.name,
                s.min_corner_deg
            );
            assert!(
                (269.0..=271.0).contains(&s.max_corner_deg),
                "{}: {}",
                env.name,
                s.max_corner_deg
            );
        }
    }

    fn corridor(width_m: f64) -> Environment {
        let text = format!(
            r#"
name = "t"
max_time_s = 100.0
[start]
x_m = 1.0
y_m = {y}
heading_deg = 0.0
[[wall]]
points_m = [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0]]
closed = true
[[wall]]
points_m = [[{w}, {w}], [{x}, {w}], [{x}, {yy}], [{w}, {yy}]]
closed = true
"#,
            y = width_m / 2.0,
            w = width_m,
            x = 10.0 - width_m,
            yy = 8.0 - width_m
        );
        Environment::from_toml_str(&text, "t.toml", 0.265).unwrap()
    }

    #[test]
    fn a_loop_corridor_is_solvable_down_to_the_grown_body() {
        let ok = check_solvable(&corridor(0.8), &sim(), 0.1).unwrap();
        assert_eq!(ok.rings, 2);
        // The path runs round the corridor's centre line, near 2 x (9.2 + 7.2).
        assert!(
            (ok.path_length_m - 32.8).abs() < 1.0,
            "{}",
            ok.path_length_m
        );
        let err = check_solvable(&corridor(0.7), &sim(), 0.1).unwrap_err();
        assert!(err.0.contains("narrower than 0.73"), "{err}");
    }

    #[test]
    fn a_start_outside_the_walls_or_too_close_is_refused() {
        let mut env = corridor(1.2);
        env.start.y_m = 4.0; // inside the block
        assert!(check_solvable(&env, &sim(), 0.1).is_err());
        let mut env = corridor(1.2);
        env.start.y_m = 0.3;
        let err = check_solvable(&env, &sim(), 0.1).unwrap_err();
        assert!(err.0.contains("start is closer"), "{err}");
    }

    #[test]
    fn corner_angles_are_measured_inside_the_free_space() {
        // Counter-clockwise square: free space inside, 90 degree corners.
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        for a in corner_angles_deg(&sq) {
            assert!((a - 90.0).abs() < 1e-9);
        }
        let mut cw = sq;
        cw.reverse();
        for a in corner_angles_deg(&cw) {
            assert!((a - 270.0).abs() < 1e-9);
        }
    }
}
