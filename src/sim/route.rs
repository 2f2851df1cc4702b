//! The way round the wall a run follows, as checkpoints: what tells a
//! completed run from one that turned back.
//!
//! A run used to count as completed when the robot came back near its
//! start after leaving it. A robot that turns back in a bay or a dead end
//! and drives back the way it came also comes back near its start, and
//! was counted as completed (seen on the training suite: the IRL
//! controller on train-01 drove 14 m of a 27 m lap this way). With a
//! route, a run completes only if the robot, before it is back, has also
//! passed [`LAP_SHARE`] of the route's checkpoints, each going the
//! route's way: near it ([`PASS_RADIUS_M`]) and heading within
//! [`PASS_HEADING_DEG`] of the route's direction there. The route is the path of the solvability
//! check (`maps::check_solvable`: the free space eroded by the body and a
//! margin, its boundary nearest the start), oriented with the free space
//! on its left, which is the way a robot with the wall on its right goes.

use serde::{Deserialize, Serialize};

use crate::sim::geometry::Vec2;

/// Checkpoints are this far apart along the route, m.
pub const CHECKPOINT_SPACING_M: f64 = 0.5;

/// A checkpoint is passed by a robot centre this close to it, m. Wider
/// than the gap between the route (body radius + 0.1 m from the wall)
/// and a robot that keeps 0.6 m from the wall, and than the corner a
/// robot cuts at a convex corner.
pub const PASS_RADIUS_M: f64 = 1.0;

/// A checkpoint is passed by a robot heading within this of the route's
/// direction there, degrees (not 90: a robot at right angles to the route
/// is crossing it, not going along it).
pub const PASS_HEADING_DEG: f64 = 80.0;

/// The share of the checkpoints a completed run has passed: a lap that
/// skips a notch or a bay deeper than [`PASS_RADIUS_M`] still completes,
/// one that turned back half way does not.
pub const LAP_SHARE: f64 = 0.8;

/// One checkpoint: where, and which way the route goes there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Position, m.
    pub at_m: [f64; 2],
    /// Unit direction of the route.
    pub direction: [f64; 2],
}

/// The checkpoints of one environment's route.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Route {
    /// In route order.
    pub checkpoints: Vec<Checkpoint>,
}

impl Route {
    /// Checkpoints every [`CHECKPOINT_SPACING_M`] along the closed polyline
    /// `path` (in the direction a run goes; the last point may repeat the
    /// first), each with the direction of its segment.
    pub fn along(path: &[[f64; 2]]) -> Self {
        let mut checkpoints = Vec::new();
        let mut carry = 0.0f64;
        let n = path.len();
        for i in 0..n {
            let (a, b) = (path[i], path[(i + 1) % n]);
            let d = Vec2::new(b[0] - a[0], b[1] - a[1]);
            let len = d.norm();
            if len.is_nan() || len <= 0.0 {
                continue;
            }
            let u = d / len;
            let mut s = carry;
            while s < len {
                checkpoints.push(Checkpoint {
                    at_m: [a[0] + u.x * s, a[1] + u.y * s],
                    direction: [u.x, u.y],
                });
                s += CHECKPOINT_SPACING_M;
            }
            carry = s - len;
        }
        Self { checkpoints }
    }

    /// Nothing passed yet, for one run (which holds its own copy of the
    /// route, so that a run stepped from outside owns everything it reads).
    pub fn progress(&self) -> RouteProgress {
        RouteProgress {
            route: self.clone(),
            passed: vec![false; self.checkpoints.len()],
            count: 0,
            min_cos: PASS_HEADING_DEG.to_radians().cos(),
        }
    }
}

/// Which checkpoints one run has passed.
#[derive(Debug, Clone)]
pub struct RouteProgress {
    route: Route,
    passed: Vec<bool>,
    count: usize,
    /// cos [`PASS_HEADING_DEG`].
    min_cos: f64,
}

impl RouteProgress {
    /// Marks the checkpoints a robot at `at` heading `heading_rad` passes.
    pub fn visit(&mut self, at: Vec2, heading_rad: f64) {
        let (s, c) = heading_rad.sin_cos();
        for (cp, passed) in self.route.checkpoints.iter().zip(&mut self.passed) {
            if *passed {
                continue;
            }
            let (dx, dy) = (at.x - cp.at_m[0], at.y - cp.at_m[1]);
            if dx * dx + dy * dy <= PASS_RADIUS_M * PASS_RADIUS_M
                && c * cp.direction[0] + s * cp.direction[1] > self.min_cos
            {
                *passed = true;
                self.count += 1;
            }
        }
    }

    /// The share of the checkpoints passed (1 for a route without any).
    pub fn share(&self) -> f64 {
        if self.passed.is_empty() {
            1.0
        } else {
            self.count as f64 / self.passed.len() as f64
        }
    }

    /// True once [`LAP_SHARE`] of the checkpoints are passed.
    pub fn lapped(&self) -> bool {
        self.share() >= LAP_SHARE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 m × 2 m rectangle, counterclockwise.
    fn rectangle() -> Route {
        Route::along(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0], [0.0, 0.0]])
    }

    #[test]
    fn checkpoints_are_evenly_spaced_along_the_closed_path() {
        let r = rectangle();
        assert_eq!(r.checkpoints.len(), 24, "12 m at 0.5 m");
        assert_eq!(r.checkpoints[0].at_m, [0.0, 0.0]);
        assert_eq!(r.checkpoints[8].at_m, [4.0, 0.0]);
        assert_eq!(r.checkpoints[8].direction, [0.0, 1.0]);
        for w in r.checkpoints.windows(2) {
            let d = Vec2::new(w[1].at_m[0] - w[0].at_m[0], w[1].at_m[1] - w[0].at_m[1]);
            assert!(d.norm() <= CHECKPOINT_SPACING_M + 1e-12);
        }
    }

    #[test]
    fn a_lap_passes_every_checkpoint_and_the_way_back_none_of_its_own() {
        let r = rectangle();
        // Round the rectangle the route's way.
        let mut lap = r.progress();
        for cp in &r.checkpoints {
            let d = cp.direction;
            lap.visit(Vec2::new(cp.at_m[0], cp.at_m[1]), d[1].atan2(d[0]));
        }
        assert_eq!(lap.share(), 1.0);
        assert!(lap.lapped());
        // Along the bottom and back: the way back passes nothing new.
        let mut back = r.progress();
        for x in 0..=8 {
            back.visit(Vec2::new(f64::from(x) * 0.5, 0.2), 0.0);
        }
        let out = back.share();
        for x in (0..=8).rev() {
            back.visit(Vec2::new(f64::from(x) * 0.5, 0.2), std::f64::consts::PI);
        }
        assert_eq!(
            back.share(),
            out,
            "driving back the other way passes nothing"
        );
        assert!(!back.lapped(), "share {}", back.share());
    }

    #[test]
    fn a_route_without_checkpoints_is_always_lapped() {
        let empty = Route::default();
        assert!(empty.progress().lapped());
    }
}
