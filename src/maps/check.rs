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

use crate::sim::route::Route;
use crate::sim::{Environment, SimulatorConfig};

/// What the check found in a solvable environment.
#[derive(Debug, Clone, PartialEq)]
pub struct Solvability {
    /// Length of the clearance path around the wall the robot starts
    /// beside (the eroded free space's boundary nearest the start), m.
    pub path_length_m: f64,
    /// Farthest the clearance path goes from the start, m.
    pub path_reach_m: f64,
    /// The clearance path, closed (first point repeated at the end), in
    /// the direction a robot with the wall on its right goes round it: the
    /// eroded boundary nearest the start. (In a corridor that is not
    /// always the boundary of the wall on the start's right, which
    /// [`Self::followed_path`] is; the path is kept as it was, since the
    /// generated maps' time limits come from its length.)
    pub path: Vec<[f64; 2]>,
    /// The eroded boundary of the wall on the start's right, closed, the
    /// way a robot with that wall on its right goes round it
    /// ([`Self::route`]).
    pub followed_path: Vec<[f64; 2]>,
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

impl Solvability {
    /// [`Self::followed_path`] as checkpoints: the route a completed run
    /// goes round.
    pub fn route(&self) -> Route {
        Route::along(&self.followed_path)
    }
}

/// The route of `env` ([`crate::sim::route`]): the clearance path of
/// [`check_solvable`] with [`ROUTE_MARGIN_M`]; why not, for an
/// environment the check cannot follow round.
pub fn route_of(env: &Environment, sim: &SimulatorConfig) -> Result<Route, Unsolvable> {
    check_solvable(env, sim, ROUTE_MARGIN_M).map(|s| s.route())
}

/// The margin of the routes, m: smaller than the solvability check's, so
/// that a hand-made map with a passage just wide enough for the body still
/// has a route.
pub const ROUTE_MARGIN_M: f64 = 0.02;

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
    // Free space on the left of every ring (exterior counterclockwise,
    // holes clockwise): the way a robot with the wall on its right goes.
    let reach = &eroded.0[0].orient(Direction::Default);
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
    let nearest_ring = |p: &Point| {
        std::iter::once(reach.exterior())
            .chain(reach.interiors())
            .min_by(|a, b| {
                Euclidean
                    .distance(p, *a)
                    .total_cmp(&Euclidean.distance(p, *b))
            })
            .ok_or_else(|| Unsolvable("the eroded free space has no boundary".into()))
    };
    let path_ring = nearest_ring(&start)?;
    let path: Vec<[f64; 2]> = path_ring.coords().map(|c| [c.x, c.y]).collect();
    // The followed ring: the one nearest the nearest wall point on the
    // start's right (the robot starts with that wall on its right).
    let heading = env.start.heading_deg.to_radians();
    let right = crate::sim::geometry::Vec2::new(heading.sin(), -heading.cos());
    let at = crate::sim::geometry::Vec2::new(env.start.x_m, env.start.y_m);
    let right_wall = env
        .segments()
        .iter()
        .map(|w| w.closest_point(&at))
        .filter(|q| (q - at).dot(&right) > 0.0)
        .min_by(|p, q| (p - at).norm().total_cmp(&(q - at).norm()))
        .map_or(start, |q| Point::new(q.x, q.y));
    let followed = nearest_ring(&right_wall)?;
    let route_path: Vec<[f64; 2]> = followed.coords().map(|c| [c.x, c.y]).collect();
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
        followed_path: route_path,
        min_corner_deg: angles.iter().copied().fold(f64::INFINITY, f64::min),
        max_corner_deg: angles.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        shortest_segment_m,
        rings: free_rings.len(),
    })
}

/// The narrowest passage of the free space the robot starts in, m, to
/// within [`PASSAGE_TOLERANCE_M`]: twice the largest clearance at which the
/// eroded free space is still one region with all its obstacles apart,
/// i.e. the narrowest doorway, corridor or gap beside an obstacle that a
/// robot going everywhere must pass (a dead-end alcove that closes does
/// not count). A wall follower keeping `reference` from the wall on its
/// right needs `reference + body diameter` there. `None` if the free
/// space is not one passable region even for a point robot.
pub fn narrowest_passage_m(env: &Environment) -> Option<f64> {
    let region = free_space(env).ok()?;
    let holes = region.interiors().len();
    let passable = |clearance_m: f64| {
        let eroded = region.buffer(-clearance_m);
        eroded.0.len() == 1 && eroded.0[0].interiors().len() == holes
    };
    let (mut lo, mut hi) = (0.0_f64, 0.05_f64);
    if !passable(PASSAGE_TOLERANCE_M / 4.0) {
        return None;
    }
    // Widen the bracket until it pinches, then halve it.
    while passable(hi) {
        lo = hi;
        hi *= 2.0;
        if hi > 1e3 {
            return Some(f64::INFINITY);
        }
    }
    while hi - lo > PASSAGE_TOLERANCE_M / 2.0 {
        let mid = 0.5 * (lo + hi);
        if passable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo + hi)
}

/// How closely [`narrowest_passage_m`] brackets a width, m.
pub const PASSAGE_TOLERANCE_M: f64 = 0.01;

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
    fn the_narrowest_passage_is_a_loop_corridors_width_or_a_doorways() {
        for width_m in [0.8, 1.04, 1.3] {
            let w = narrowest_passage_m(&corridor(width_m)).unwrap();
            assert!((w - width_m).abs() <= PASSAGE_TOLERANCE_M, "{width_m}: {w}");
        }
        // A room split by a wall with a 0.9 m doorway, and a dead-end
        // alcove 0.5 m wide that does not count (nothing lies beyond it).
        let text = r#"
name = "d"
max_time_s = 100.0
[start]
x_m = 1.0
y_m = 1.0
heading_deg = 0.0
[[wall]]
points_m = [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [4.5, 3.0], [4.5, 0.0], [10.0, 0.0], [10.0, 6.0], [0.0, 6.0]]
closed = true
[[wall]]
points_m = [[6.0, 0.0], [6.0, 5.1]]
closed = false
"#;
        let env = Environment::from_toml_str(text, "d.toml", 0.265).unwrap();
        let w = narrowest_passage_m(&env).unwrap();
        // The doorway: 6 - 5.1 = 0.9 m less half the open wall's 2 cm.
        assert!((w - 0.89).abs() <= PASSAGE_TOLERANCE_M, "{w}");
    }

    #[test]
    fn a_start_outside_the_walls_or_too_close_is_refused() {
        let mut env = corridor(1.2);
        env.start.y_m = 4.0; // inside the block
        let err = check_solvable(&env, &sim(), 0.1).unwrap_err();
        assert!(err.0.contains("start is closer"), "{err}");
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

    /// Drives east along the corridor at 0.4 m/s for 14 s, stops, turns
    /// in place by π, and drives back the same way: back at its start,
    /// facing the other way, without having gone round.
    struct UTurn {
        step: usize,
    }

    impl crate::sim::Controller for UTurn {
        fn command(&mut self, p: &crate::sim::Perception) -> crate::sim::Command {
            // Control period 0.25 s: 56 steps out, 8 to stop, 8 turning
            // π/2 rad/s (π in all), then out again.
            let hold = |lv: f64| 4.0 * (0.4 - lv);
            let (accel_m_s2, omega_rad_s) = match self.step {
                0..56 => (hold(p.lv_m_s), 0.0),
                56..64 => (-4.0 * p.lv_m_s, 0.0),
                64..72 => (-4.0 * p.lv_m_s, std::f64::consts::FRAC_PI_2),
                _ => (hold(p.lv_m_s), 0.0),
            };
            self.step += 1;
            crate::sim::Command {
                accel_m_s2,
                omega_rad_s,
                fallback: false,
            }
        }
    }

    #[test]
    fn the_route_goes_the_way_of_the_wall_on_the_right_and_a_u_turn_is_no_lap() {
        let env = corridor(1.6);
        let sim = sim();
        let route = route_of(&env, &sim).unwrap();
        // The checkpoint nearest the start points east, the start's way.
        let nearest = route
            .checkpoints
            .iter()
            .min_by(|a, b| {
                let d = |c: &crate::sim::route::Checkpoint| {
                    (c.at_m[0] - 1.0).powi(2) + (c.at_m[1] - 0.8).powi(2)
                };
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        assert!(nearest.direction[0] > 0.99, "{nearest:?}");
        let setup = crate::sim::episode::RunSetup {
            env: &env,
            sim: &sim,
            control_period_s: 0.25,
            max_velocity_m_s: 0.6,
            rd_cap_m: 2.0,
            reference_m: 0.51,
            stall_s: None,
            route: None,
            perception: crate::sim::perception::PerceptionVariant::Standard,
        };
        // Without a route, coming back counts as completed.
        let ep = crate::sim::run_episode(setup, &mut UTurn { step: 0 }, 0, 1);
        assert!(ep.metrics.completed, "{:?}", ep.metrics);
        assert_eq!(ep.metrics.collisions, 0);
        let back_s = ep.metrics.time_s;
        // With one, it does not: the robot drives on until its time is up.
        let judged = crate::sim::episode::RunSetup {
            route: Some(&route),
            ..setup
        };
        let ep = crate::sim::run_episode(judged, &mut UTurn { step: 0 }, 0, 1);
        assert!(!ep.metrics.completed, "{:?}", ep.metrics);
        let share = ep.metrics.route_share.unwrap();
        assert!(share < 0.3, "share {share}");
        assert!(ep.metrics.time_s > back_s);
    }
}
