//! The look-ahead from a visited pose: every action of the output grid
//! driven in the real map with the simulator's motion model (noise-free),
//! and scored with SF (eqs. 9–12) on the true state it reaches.

use std::sync::Arc;

use crate::config::ScoreAt;
use crate::controller::FuzzyController;
use crate::problem::wall_following::{Prediction, WallFollowing};
use crate::problem::{ActionGrid, Variable};
use crate::sim::episode::{front_distance_m, side_geometry, step_reference_m};
use crate::sim::geometry::{Segment, WallArrays};
use crate::sim::inputs::Quantity;
use crate::sim::robot::RobotState;
use crate::sim::{Controller, Perception};

/// Tenths of a degree per radian.
const TENTHS_DEG_PER_RAD: f64 = 1800.0 / std::f64::consts::PI;

/// (linear acceleration, angular velocity) of every action of the grid of
/// `outputs` (named as in the wall-following problem), in its order.
pub fn action_values(outputs: &[Variable]) -> Vec<(f64, f64)> {
    let grid = ActionGrid::new(outputs);
    let pos = |name: &str| outputs.iter().position(|v| v.name == name).unwrap_or(0);
    let (ia, iw) = (pos("linear_acceleration"), pos("angular_velocity"));
    let mut idx = vec![0u16; outputs.len()];
    (0..grid.len())
        .map(|a| {
            grid.decode(a, &mut idx);
            (outputs[ia].value(idx[ia]), outputs[iw].value(idx[iw]))
        })
        .collect()
}

/// Everything fixed for the look-aheads in one map.
#[derive(Debug)]
pub struct Lookahead {
    problem: Arc<WallFollowing>,
    walls: Vec<Segment>,
    arrays: WallArrays,
    radius_m: f64,
    dt_s: f64,
    steps: usize,
    turn_steps: usize,
    accel_steps: usize,
    max_velocity_m_s: f64,
    rd_cap_m: f64,
    /// Where SF is taken.
    score: ScoreAt,
    /// After the action's turn, brake at `hardest_brake_m_s2`.
    pub brake: bool,
    /// The cone of a followed controller's FD, rad either side of the
    /// heading ([`crate::sim::inputs::front_cone_half_rad`]).
    pub front_half_cone_rad: f64,
    /// The output grid's lowest linear acceleration, m/s².
    hardest_brake_m_s2: f64,
    /// (linear acceleration, angular velocity) of every action, in the
    /// action grid's order.
    actions: Vec<(f64, f64)>,
}

/// Reusable buffers of one thread's look-aheads.
#[derive(Debug, Default)]
pub struct Scratch {
    near: Vec<u32>,
    collide: Vec<Segment>,
    sides: Vec<Segment>,
}

impl Lookahead {
    /// The look-ahead of `problem`'s forward-model schedule in the map of
    /// `walls`, for a body of `radius_m`, with right (and left) distances
    /// capped at `rd_cap_m`.
    ///
    /// The schedule is the forward model's: the look-ahead lasts
    /// `control_period_s + horizon_s`, driven in control periods; the
    /// angular velocity acts for the periods that start within `turn_s`,
    /// the linear acceleration for all of them (`hold_acceleration`) or the
    /// first only.
    pub fn new(
        problem: Arc<WallFollowing>,
        walls: Vec<Segment>,
        radius_m: f64,
        rd_cap_m: f64,
        horizon_s: Option<f64>,
        score: ScoreAt,
    ) -> Self {
        let model = problem.model();
        let dt_s = model.control_period_s;
        let total_s = model.control_period_s + horizon_s.unwrap_or(model.horizon_s);
        let steps = ((total_s / dt_s) - 1e-9).ceil().max(1.0) as usize;
        let turn_steps = ((model.turn_s / dt_s) - 1e-9).ceil().max(1.0) as usize;
        let accel_steps = if model.hold_acceleration { steps } else { 1 };
        let actions = action_values(crate::problem::Problem::outputs(&*problem));
        let actions_min = actions.iter().map(|a| a.0).fold(0.0, f64::min);
        let max_velocity_m_s = problem.sf_config().max_velocity_m_s;
        Self {
            problem,
            arrays: WallArrays::new(&walls),
            walls,
            radius_m,
            dt_s,
            steps,
            turn_steps,
            accel_steps,
            max_velocity_m_s,
            rd_cap_m,
            score,
            brake: false,
            front_half_cone_rad: 35f64.to_radians(),
            hardest_brake_m_s2: actions_min,
            actions,
        }
    }

    /// Number of actions (the length of [`Lookahead::score_all`]'s output).
    pub fn actions(&self) -> usize {
        self.actions.len()
    }

    /// Control periods of one look-ahead.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// SF of every action from `start`, in action order, into `out`: 0 for
    /// an action whose path touches a wall.
    pub fn score_all(
        &self,
        start: &RobotState,
        scratch: &mut Scratch,
        mut then: Option<&mut FuzzyController>,
        out: &mut [f64],
    ) {
        // The farthest a path can go: every wall it can touch, or whose
        // distance can matter at its end, is near the start.
        let travel_m = self.max_velocity_m_s * self.dt_s * self.steps as f64;
        let Scratch {
            near,
            collide,
            sides,
        } = scratch;
        self.arrays
            .within(&start.position, self.radius_m, travel_m, near);
        collide.clear();
        collide.extend(near.iter().map(|&i| self.walls[i as usize]));
        self.arrays.within(
            &start.position,
            self.radius_m,
            travel_m + self.rd_cap_m,
            near,
        );
        sides.clear();
        sides.extend(near.iter().map(|&i| self.walls[i as usize]));
        // Until a path is this long, it cannot touch a wall.
        let clearance_m = collide
            .iter()
            .map(|w| w.distance(&start.position) - self.radius_m)
            .fold(f64::INFINITY, f64::min)
            - 1e-9;
        for (o, &(accel, omega)) in out.iter_mut().zip(&self.actions) {
            *o = self.score_action(
                start,
                accel,
                omega,
                collide,
                sides,
                clearance_m,
                then.as_deref_mut(),
            );
        }
    }

    /// SF of one action from `start`: the action for its schedule, then
    /// (with `then`) the controller for the rest of the look-ahead, fed
    /// the true situation; 0 if the path touches a wall.
    #[allow(clippy::too_many_arguments)]
    pub fn score_action(
        &self,
        start: &RobotState,
        accel_m_s2: f64,
        omega_rad_s: f64,
        collide: &[Segment],
        sides: &[Segment],
        clearance_m: f64,
        mut then: Option<&mut FuzzyController>,
    ) -> f64 {
        let mut robot = *start;
        let (mut travelled_m, mut path_sum) = (0.0, 0.0);
        for k in 0..self.steps {
            let (a, w) = match then.as_deref_mut() {
                Some(c) if k >= self.turn_steps => {
                    let g = side_geometry(sides, &robot, self.radius_m, self.rd_cap_m);
                    let far = |d: f64| if d >= self.rd_cap_m { f64::INFINITY } else { d };
                    let cmd = c.command(&Perception {
                        rd_m: far(g.rd_m),
                        ld_m: far(g.ld_m),
                        // The walls ahead only for a controller that reads them.
                        fd_m: if c.reader().quantities().any(|q| q == Quantity::Fd) {
                            front_distance_m(sides, &robot, self.radius_m, self.front_half_cone_rad)
                        } else {
                            f64::INFINITY
                        },
                        orientation_tenths_deg: g.orientation_rad * TENTHS_DEG_PER_RAD,
                        lv_m_s: robot.velocity_m_s,
                        right_fitted: true,
                    });
                    (cmd.accel_m_s2, cmd.omega_rad_s)
                }
                _ if self.brake && k >= self.turn_steps => (self.hardest_brake_m_s2, 0.0),
                _ => (
                    if k < self.accel_steps {
                        accel_m_s2
                    } else {
                        0.0
                    },
                    if k < self.turn_steps {
                        omega_rad_s
                    } else {
                        0.0
                    },
                ),
            };
            robot.step(a, w, self.dt_s, self.max_velocity_m_s);
            travelled_m += robot.velocity_m_s * self.dt_s;
            if travelled_m >= clearance_m && robot.collides(collide, self.radius_m) {
                return 0.0;
            }
            if self.score == ScoreAt::Path {
                path_sum += self.score_state(&robot, sides);
            }
        }
        match self.score {
            ScoreAt::Path => path_sum / self.steps as f64,
            ScoreAt::Horizon => self.score_state(&robot, sides),
            ScoreAt::ForwardModel => 1.0,
        }
    }

    /// SF of the true state `robot` among `sides`.
    fn score_state(&self, robot: &RobotState, sides: &[Segment]) -> f64 {
        let g = side_geometry(sides, robot, self.radius_m, self.rd_cap_m);
        let reference = self.problem.sf_config().reference_distance_m;
        let width_m = g.rd_m + g.ld_m;
        let (reference_m, target_velocity_m_s) =
            self.problem.targets(width_m, g.ld_m < self.rd_cap_m);
        debug_assert!(
            (reference_m - step_reference_m(g.rd_m, g.ld_m, reference)).abs() < 1e-12
                || g.ld_m >= self.rd_cap_m
        );
        self.problem.score_prediction(&Prediction {
            rd_m: g.rd_m,
            velocity_m_s: robot.velocity_m_s,
            orientation_tenths_deg: g.orientation_rad * TENTHS_DEG_PER_RAD,
            collided: false,
            reference_m,
            target_velocity_m_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::geometry::Vec2;

    fn problem() -> WallFollowing {
        crate::Config::embedded_default().unwrap().problem()
    }

    /// The default look-ahead in the map of `walls`, and a start at the
    /// origin heading along x at full speed.
    fn at_full_speed(walls: &[Segment]) -> (Lookahead, RobotState) {
        let la = Lookahead::new(
            Arc::new(problem()),
            walls.to_vec(),
            0.265,
            3.0,
            None,
            ScoreAt::Horizon,
        );
        let start = RobotState {
            position: Vec2::zeros(),
            heading_rad: 0.0,
            velocity_m_s: 0.61,
        };
        (la, start)
    }

    fn wall(ax: f64, ay: f64, bx: f64, by: f64) -> Segment {
        Segment {
            a: Vec2::new(ax, ay),
            b: Vec2::new(bx, by),
        }
    }

    #[test]
    fn a_look_ahead_into_a_wall_scores_zero() {
        // A wall 1 m ahead across the path, the robot at full speed.
        let walls = [wall(1.3, -5.0, 1.3, 5.0), wall(-5.0, -0.8, 5.0, -0.8)];
        let (la, start) = at_full_speed(&walls);
        let mut out = vec![f64::NAN; la.actions()];
        la.score_all(&start, &mut Scratch::default(), None, &mut out);
        // Straight on at full speed (a = 0, ω = 0): into the wall.
        let straight = la
            .actions
            .iter()
            .position(|&(a, w)| a == 0.0 && w == 0.0)
            .unwrap();
        assert_eq!(out[straight], 0.0);
        assert!(out.iter().all(|s| (0.0..=1.0).contains(s)));
        // Braking hard stops short of it.
        let brake = la
            .actions
            .iter()
            .position(|&(a, w)| a == -1.0 && w == 0.0)
            .unwrap();
        assert!(out[brake] > 0.0);
    }

    #[test]
    fn on_a_straight_wall_the_best_action_holds_the_reference() {
        // A wall on the right at 0.51 m from the body's edge.
        let walls = [wall(-50.0, -0.775, 50.0, -0.775)];
        let (la, start) = at_full_speed(&walls);
        let mut scratch = Scratch::default();
        let mut out = vec![0.0; la.actions()];
        la.score_all(&start, &mut scratch, None, &mut out);
        let best = (0..out.len())
            .max_by(|&a, &b| out[a].total_cmp(&out[b]))
            .unwrap();
        assert_eq!(la.actions[best].1, 0.0, "{:?}", la.actions[best]);
        assert!((out[best] - 1.0).abs() < 1e-9, "{}", out[best]);
        // Each score is the one action's own look-ahead.
        let (a, w) = la.actions[17];
        let direct = la.score_action(&start, a, w, &walls, &walls, 0.0, None);
        assert_eq!(out[17], direct);
    }
}
