//! One run of a controller in an environment, and its metrics.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::sim::geometry::{Segment, Vec2, WallArrays};
use crate::sim::perception::Perceiver;
use crate::sim::robot::RobotState;
use crate::sim::route::{Route, RouteProgress};
use crate::sim::sonar::SonarRing;
use crate::sim::{Controller, Environment, SimulatorConfig};

/// The metrics of one run (Table 2's quantities and more).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Environment name.
    pub env: String,
    /// Run index.
    pub run: usize,
    /// Came back near the start after leaving it, in time, without
    /// collision, and, with a route, after passing its share of the
    /// route's checkpoints ([`crate::sim::route`]). A robot back near its
    /// start before that drives on.
    pub completed: bool,
    /// 1 if the run ended in a collision, else 0.
    pub collisions: u32,
    /// Simulated time, s.
    pub time_s: f64,
    /// Mean true distance from the body's edge to the nearest wall on the
    /// right, cm (capped at `rd_cap_m` when no wall is near).
    pub avg_rd_cm: f64,
    /// Mean velocity, cm/s.
    pub avg_velocity_cm_s: f64,
    /// Mean |v_k − v_(k−1)| over consecutive control iterations, cm/s.
    pub avg_velocity_change_cm_s: f64,
    /// Control iterations.
    pub steps: usize,
    /// Iterations in which no rule fired (the fallback drove).
    pub no_rule_steps: usize,
    /// The run was ended early because the robot stayed within
    /// [`STALL_RADIUS_M`] of one point for the setup's `stall_s`.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stalled: bool,
    /// With a route, the share of its checkpoints the run passed
    /// ([`crate::sim::route`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub route_share: Option<f64>,
}

/// A robot that stays this close to one point for `stall_s` has stalled, m.
pub const STALL_RADIUS_M: f64 = 0.25;

/// A run: its metrics and the path, one point per control step.
#[derive(Debug, Clone)]
pub struct Episode {
    /// The metrics.
    pub metrics: RunMetrics,
    /// Robot centre at each control step, starting with the start.
    pub path: Vec<Vec2>,
}

/// Everything fixed for the runs of one environment.
#[derive(Debug, Clone, Copy)]
pub struct RunSetup<'a> {
    /// The environment.
    pub env: &'a Environment,
    /// Robot and sensors.
    pub sim: &'a SimulatorConfig,
    /// Control period, s.
    pub control_period_s: f64,
    /// Velocity limit, m/s.
    pub max_velocity_m_s: f64,
    /// Right distances above this count as this in `avg_rd_cm`, m.
    pub rd_cap_m: f64,
    /// End a run (not completed) once the robot has stayed within
    /// [`STALL_RADIUS_M`] of a point for this long, s; `None`: never.
    pub stall_s: Option<f64>,
    /// The way round the followed wall; `None`: a run completes on coming
    /// back near its start, whichever way it went.
    pub route: Option<&'a Route>,
}

/// True distance from the body's edge to the nearest wall point on the
/// robot's right half-plane, capped.
fn right_distance(walls: &[Segment], robot: &RobotState, radius: f64, cap: f64) -> f64 {
    let right = Vec2::new(robot.heading_rad.sin(), -robot.heading_rad.cos());
    walls
        .iter()
        .map(|w| w.closest_point(&robot.position) - robot.position)
        .filter(|d| d.dot(&right) > 0.0)
        .map(|d| d.norm() - radius)
        .fold(cap, f64::min)
        .max(0.0)
}

/// Drives `controller` in the environment from its start at rest, with the
/// sonar noise stream seeded by `seed`, until the run completes, collides
/// or runs out of time.
pub fn run_episode(
    setup: RunSetup<'_>,
    controller: &mut dyn Controller,
    run: usize,
    seed: u64,
) -> Episode {
    let sim = setup.sim;
    let radius = sim.body_radius_m();
    let walls = setup.env.segments();
    let arrays = WallArrays::new(&walls);
    let ring = SonarRing::new(&sim.sonar, radius);
    let perceiver = Perceiver::new(&sim.perception, &sim.sonar, radius);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let start = setup.env.start_position();
    let mut robot = RobotState {
        position: start,
        heading_rad: setup.env.start.heading_deg.to_radians(),
        velocity_m_s: 0.0,
    };
    let dt = setup.control_period_s;
    let max_steps = (setup.env.max_time_s / dt).ceil() as usize;
    let mut readings = Vec::with_capacity(sim.sonar.count);
    let mut path = vec![start];
    let (mut sum_rd, mut sum_v, mut sum_dv) = (0.0, 0.0, 0.0);
    let (mut steps, mut no_rule, mut left_start) = (0usize, 0usize, false);
    let (mut completed, mut collided, mut stalled) = (false, false, false);
    let stall_steps = setup.stall_s.map(|s| (s / dt).ceil() as usize);
    let (mut anchor, mut anchor_step) = (start, 0usize);
    let mut route = setup.route.map(Route::progress);
    while steps < max_steps {
        ring.read_arrays(&arrays, &robot, &mut rng, &mut readings);
        let p = perceiver.perceive(&readings, robot.velocity_m_s);
        let cmd = controller.command(&p);
        no_rule += usize::from(cmd.fallback);
        let v_before = robot.velocity_m_s;
        robot.step(cmd.accel_m_s2, cmd.omega_rad_s, dt, setup.max_velocity_m_s);
        steps += 1;
        path.push(robot.position);
        sum_v += robot.velocity_m_s;
        sum_dv += (robot.velocity_m_s - v_before).abs();
        sum_rd += right_distance(&walls, &robot, radius, setup.rd_cap_m);
        if robot.collides(&walls, radius) {
            collided = true;
            break;
        }
        if let Some(r) = &mut route {
            r.visit(robot.position, robot.heading_rad);
        }
        let from_start = (robot.position - start).norm();
        left_start |= from_start > sim.leave_distance_m;
        if left_start
            && from_start < sim.return_distance_m
            && route.as_ref().is_none_or(RouteProgress::lapped)
        {
            completed = true;
            break;
        }
        if let Some(limit) = stall_steps {
            if (robot.position - anchor).norm() > STALL_RADIUS_M {
                (anchor, anchor_step) = (robot.position, steps);
            } else if steps - anchor_step >= limit {
                stalled = true;
                break;
            }
        }
    }
    let n = steps.max(1) as f64;
    Episode {
        metrics: RunMetrics {
            env: setup.env.name.clone(),
            run,
            completed,
            collisions: u32::from(collided),
            time_s: steps as f64 * dt,
            avg_rd_cm: 100.0 * sum_rd / n,
            avg_velocity_cm_s: 100.0 * sum_v / n,
            avg_velocity_change_cm_s: 100.0 * sum_dv / n,
            steps,
            no_rule_steps: no_rule,
            stalled,
            route_share: route.as_ref().map(RouteProgress::share),
        },
        path,
    }
}
