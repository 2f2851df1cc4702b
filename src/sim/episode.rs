//! One run of a controller in an environment, and its metrics; a run
//! stepped from outside, one control step at a time ([`Stepper`]).

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::sim::Command;
use crate::sim::geometry::{Segment, Vec2, WallArrays};
use crate::sim::perception::{Perceiver, Perception, PerceptionVariant};
use crate::sim::robot::RobotState;
use crate::sim::route::{Route, RouteProgress};
use crate::sim::sonar::{SonarRing, SonarScratch};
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
    #[serde(deserialize_with = "f64_or_nan")]
    pub time_s: f64,
    /// Mean true distance from the body's edge to the nearest wall on the
    /// right, cm (capped at `rd_cap_m` when no wall is near).
    #[serde(deserialize_with = "f64_or_nan")]
    pub avg_rd_cm: f64,
    /// Mean over control steps of |RD_t − ref_t|, cm: the paper's
    /// reference, `ref_t = min(reference, (RD_t + LD_t) / 2)`, half the
    /// passage where it is narrower than twice the reference (Section 3),
    /// from the true distances ([`side_distances`]).
    #[serde(default, deserialize_with = "f64_or_nan")]
    pub rd_error_cm: f64,
    /// Mean velocity, cm/s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub avg_velocity_cm_s: f64,
    /// Mean |v_k − v_(k−1)| over consecutive control iterations, cm/s.
    #[serde(deserialize_with = "f64_or_nan")]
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

/// A number, or NaN for `null`: JSON has no NaN, and serde_json writes
/// one as `null`, so a statistic of runs that had none (a mean RD over no
/// readings) reads back as the NaN it was, not as an unreadable file.
pub fn f64_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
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
    /// The reference distance to the right wall, m (the paper's 51 cm);
    /// half the passage where that is narrower.
    pub reference_m: f64,
    /// End a run (not completed) once the robot has stayed within
    /// [`STALL_RADIUS_M`] of a point for this long, s; `None`: never.
    pub stall_s: Option<f64>,
    /// The way round the followed wall; `None`: a run completes on coming
    /// back near its start, whichever way it went.
    pub route: Option<&'a Route>,
    /// How the sonar is read ([`PerceptionVariant::Standard`]: the
    /// project's perception).
    pub perception: PerceptionVariant,
}

/// True distances from the body's edge to the nearest wall point on the
/// robot's right and on its left, m: the line through the robot's centre
/// along its heading splits the plane in two, and each side's distance is
/// that of the nearest point of any wall segment strictly in that half
/// (its centre distance less the body radius), capped at `cap` (also
/// when no wall is on that side) and at least 0. Noise-free: the walls,
/// not the sonar.
pub fn side_distances(walls: &[Segment], robot: &RobotState, radius: f64, cap: f64) -> (f64, f64) {
    let s = side_geometry(walls, robot, radius, cap);
    (s.rd_m, s.ld_m)
}

/// The true situation of the robot among the walls: [`side_distances`]
/// and the orientation to the right wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideGeometry {
    /// Distance from the body's edge to the nearest wall on the right, m.
    pub rd_m: f64,
    /// The same on the left, m.
    pub ld_m: f64,
    /// Orientation to the right wall, rad, positive when approaching it:
    /// `asin(h · n)` for the heading's unit vector `h` and the unit vector
    /// `n` from the centre to the nearest wall point on the right (on a
    /// straight wall, the angle between the heading and the wall); 0 when
    /// no wall is on the right within the cap.
    pub orientation_rad: f64,
}

/// [`side_distances`] with the orientation to the right wall (see
/// [`SideGeometry`]); the same distances, bit for bit.
pub fn side_geometry(walls: &[Segment], robot: &RobotState, radius: f64, cap: f64) -> SideGeometry {
    side_geometry_nearest(walls, robot, radius, cap).0
}

/// [`side_geometry`] and the distance from the robot's centre to the
/// nearest wall on any side, in one pass over the walls: the robot
/// [collides](RobotState::collides) when it is below the body radius
/// (the same distances, bit for bit).
pub fn side_geometry_nearest(
    walls: &[Segment],
    robot: &RobotState,
    radius: f64,
    cap: f64,
) -> (SideGeometry, f64) {
    let (sin, cos) = robot.heading_rad.sin_cos();
    let right = Vec2::new(sin, -cos);
    let (mut rd, mut ld) = (cap, cap);
    let (mut nearest_right, mut nearest_right_m) = (None, f64::INFINITY);
    let mut nearest_m = f64::INFINITY;
    for w in walls {
        let d = w.closest_point(&robot.position) - robot.position;
        let n = d.norm();
        nearest_m = nearest_m.min(n);
        let side = d.dot(&right);
        if side > 0.0 {
            rd = rd.min(n - radius);
            if n < nearest_right_m {
                (nearest_right, nearest_right_m) = (Some(d), n);
            }
        } else if side < 0.0 {
            ld = ld.min(n - radius);
        }
    }
    let orientation_rad = nearest_right
        .filter(|_| nearest_right_m - radius < cap)
        .map_or(0.0, |d: Vec2| {
            (Vec2::new(cos, sin).dot(&d) / nearest_right_m)
                .clamp(-1.0, 1.0)
                .asin()
        });
    let sides = SideGeometry {
        rd_m: rd.max(0.0),
        ld_m: ld.max(0.0),
        orientation_rad,
    };
    (sides, nearest_m)
}

/// True distance from the body's edge to the nearest wall point within
/// `half_cone_rad` of the heading (seen from the robot's centre), m;
/// `INFINITY` when no wall enters the cone. Noise-free: the walls, not the
/// sonar. A segment's nearest point within a cone is its nearest point
/// overall when that lies inside the cone, else where it crosses one of
/// the cone's two edges.
pub fn front_distance_m(
    walls: &[Segment],
    robot: &RobotState,
    radius_m: f64,
    half_cone_rad: f64,
) -> f64 {
    let heading = crate::sim::geometry::unit(robot.heading_rad);
    let edges = [
        crate::sim::geometry::unit(robot.heading_rad - half_cone_rad),
        crate::sim::geometry::unit(robot.heading_rad + half_cone_rad),
    ];
    let cos_half = half_cone_rad.cos();
    let mut nearest = f64::INFINITY;
    for w in walls {
        let d = w.closest_point(&robot.position) - robot.position;
        let n = d.norm();
        if n > 0.0 && heading.dot(&d) >= cos_half * n {
            nearest = nearest.min(n);
            continue;
        }
        for e in &edges {
            if let Some(t) = w.ray_hit(&robot.position, e) {
                nearest = nearest.min(t);
            }
        }
    }
    (nearest - radius_m).max(0.0)
}

/// The paper's reference at a step (Section 3): `reference_m`, or half
/// the passage, `(rd + ld) / 2`, where the passage is narrower than twice
/// the reference.
pub fn step_reference_m(rd_m: f64, ld_m: f64, reference_m: f64) -> f64 {
    reference_m.min(0.5 * (rd_m + ld_m))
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
    run_episode_observed(setup, controller, run, seed, |_, _| {})
}

/// [`run_episode`], showing `observe` the true state and the perception
/// of every control step before the controller answers it (the visits of
/// [`crate::survey`]). The run is the same, bit for bit.
pub fn run_episode_observed(
    setup: RunSetup<'_>,
    controller: &mut dyn Controller,
    run: usize,
    seed: u64,
    mut observe: impl FnMut(&RobotState, &Perception),
) -> Episode {
    let mut stepper = Stepper::new(setup, seed);
    while !stepper.over() {
        let p = stepper.sense();
        observe(stepper.robot(), &p);
        let cmd = controller.command(&p);
        stepper.apply(&cmd);
    }
    stepper.finish(run)
}

// One run a control step at a time: the loop [`run_episode`] drives, for
// a caller that chooses each command itself (the Python package's
// Gymnasium environment). A run stepped with a controller's commands is
// that controller's run, bit for bit: it is the same code.

/// What one control step came to, measured on the walls (not the sonar).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The true distances and orientation after the step.
    pub sides: SideGeometry,
    /// The reference in force after the step: the configured distance, or
    /// half a narrower passage, m.
    pub reference_m: f64,
}

/// A run in progress: the robot, its sonar and their noise stream, and
/// the sums its metrics are made of. It owns everything it reads.
#[derive(Debug, Clone)]
pub struct Stepper {
    env_name: String,
    walls: Vec<Segment>,
    arrays: WallArrays,
    ring: SonarRing,
    perceiver: Perceiver,
    rng: Xoshiro256PlusPlus,
    robot: RobotState,
    start: Vec2,
    dt: f64,
    max_steps: usize,
    max_velocity_m_s: f64,
    rd_cap_m: f64,
    reference_m: f64,
    radius_m: f64,
    leave_distance_m: f64,
    return_distance_m: f64,
    readings: Vec<Option<f64>>,
    scratch: SonarScratch,
    path: Vec<Vec2>,
    sum_rd: f64,
    sum_rd_error: f64,
    sum_v: f64,
    sum_dv: f64,
    steps: usize,
    no_rule: usize,
    left_start: bool,
    completed: bool,
    collided: bool,
    stalled: bool,
    stall_steps: Option<usize>,
    anchor: Vec2,
    anchor_step: usize,
    route: Option<RouteProgress>,
    variant: PerceptionVariant,
    min_range_m: f64,
}

impl Stepper {
    /// The run of `setup` from its start at rest, the sonar noise stream
    /// seeded by `seed`.
    pub fn new(setup: RunSetup<'_>, seed: u64) -> Self {
        let sim = setup.sim;
        let radius_m = sim.body_radius_m();
        let walls = setup.env.segments();
        let start = setup.env.start_position();
        let dt = setup.control_period_s;
        Self {
            env_name: setup.env.name.clone(),
            arrays: WallArrays::new(&walls),
            walls,
            // Cast from the centre, the ranges then less the radius
            // (`sense`).
            ring: SonarRing::new(
                &sim.sonar,
                if setup.perception == PerceptionVariant::ConeFromCentre {
                    0.0
                } else {
                    radius_m
                },
            ),
            perceiver: Perceiver::new(&sim.perception, &sim.sonar, radius_m)
                .with_variant(setup.perception),
            variant: setup.perception,
            min_range_m: sim.sonar.min_range_m,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            robot: RobotState {
                position: start,
                heading_rad: setup.env.start.heading_deg.to_radians(),
                velocity_m_s: 0.0,
            },
            start,
            dt,
            max_steps: (setup.env.max_time_s / dt).ceil() as usize,
            max_velocity_m_s: setup.max_velocity_m_s,
            rd_cap_m: setup.rd_cap_m,
            reference_m: setup.reference_m,
            radius_m,
            leave_distance_m: sim.leave_distance_m,
            return_distance_m: sim.return_distance_m,
            readings: Vec::with_capacity(sim.sonar.count),
            scratch: SonarScratch::default(),
            path: vec![start],
            sum_rd: 0.0,
            sum_rd_error: 0.0,
            sum_v: 0.0,
            sum_dv: 0.0,
            steps: 0,
            no_rule: 0,
            left_start: false,
            completed: false,
            collided: false,
            stalled: false,
            stall_steps: setup.stall_s.map(|s| (s / dt).ceil() as usize),
            anchor: start,
            anchor_step: 0,
            route: setup.route.map(|r| r.progress()),
        }
    }

    /// Whether the run is over: completed, collided, stalled or out of time.
    pub fn over(&self) -> bool {
        self.completed || self.collided || self.stalled || self.steps >= self.max_steps
    }

    /// Whether it ended by a collision.
    pub fn collided(&self) -> bool {
        self.collided
    }

    /// Whether it ended by a completed lap.
    pub fn completed(&self) -> bool {
        self.completed
    }

    /// Whether it ran out of time (neither completed nor collided).
    pub fn timed_out(&self) -> bool {
        !self.completed && !self.collided && !self.stalled && self.steps >= self.max_steps
    }

    /// Control steps done.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The robot's true state.
    pub fn robot(&self) -> &RobotState {
        &self.robot
    }

    /// The last readings [`Stepper::sense`] took.
    pub fn readings(&self) -> &[Option<f64>] {
        &self.readings
    }

    /// Reads the sonar (drawing this step's noise) and perceives: once
    /// per step, before [`Stepper::apply`].
    pub fn sense(&mut self) -> Perception {
        self.ring.read_arrays(
            &self.arrays,
            &self.robot,
            &mut self.rng,
            &mut self.readings,
            &mut self.scratch,
        );
        if self.variant == PerceptionVariant::ConeFromCentre {
            let (radius, min) = (self.radius_m, self.min_range_m);
            for r in self.readings.iter_mut().flatten() {
                *r = (*r - radius).max(min);
            }
        }
        self.perceiver
            .perceive(&self.readings, self.robot.velocity_m_s)
    }

    /// Moves the robot by `cmd` for one control period and judges where
    /// it is: a collision, a lap, a stall.
    pub fn apply(&mut self, cmd: &Command) -> StepOutcome {
        self.no_rule += usize::from(cmd.fallback);
        let v_before = self.robot.velocity_m_s;
        self.robot.step(
            cmd.accel_m_s2,
            cmd.omega_rad_s,
            self.dt,
            self.max_velocity_m_s,
        );
        self.steps += 1;
        self.path.push(self.robot.position);
        self.sum_v += self.robot.velocity_m_s;
        self.sum_dv += (self.robot.velocity_m_s - v_before).abs();
        let (sides, nearest_m) =
            side_geometry_nearest(&self.walls, &self.robot, self.radius_m, self.rd_cap_m);
        let (rd, ld) = (sides.rd_m, sides.ld_m);
        let reference_m = step_reference_m(rd, ld, self.reference_m);
        self.sum_rd += rd;
        self.sum_rd_error += (rd - reference_m).abs();
        let outcome = StepOutcome { sides, reference_m };
        // `robot.collides(&walls, radius)`, from the same pass.
        if nearest_m < self.radius_m {
            self.collided = true;
            return outcome;
        }
        if let Some(r) = &mut self.route {
            r.visit(self.robot.position, self.robot.heading_rad);
        }
        let from_start = (self.robot.position - self.start).norm();
        self.left_start |= from_start > self.leave_distance_m;
        if self.left_start
            && from_start < self.return_distance_m
            && self.route.as_ref().is_none_or(RouteProgress::lapped)
        {
            self.completed = true;
            return outcome;
        }
        if let Some(limit) = self.stall_steps {
            if (self.robot.position - self.anchor).norm() > STALL_RADIUS_M {
                (self.anchor, self.anchor_step) = (self.robot.position, self.steps);
            } else if self.steps - self.anchor_step >= limit {
                self.stalled = true;
            }
        }
        outcome
    }

    /// The run's metrics so far, as run `run`.
    pub fn metrics(&self, run: usize) -> RunMetrics {
        let n = self.steps.max(1) as f64;
        RunMetrics {
            env: self.env_name.clone(),
            run,
            completed: self.completed,
            collisions: u32::from(self.collided),
            time_s: self.steps as f64 * self.dt,
            avg_rd_cm: 100.0 * self.sum_rd / n,
            rd_error_cm: 100.0 * self.sum_rd_error / n,
            avg_velocity_cm_s: 100.0 * self.sum_v / n,
            avg_velocity_change_cm_s: 100.0 * self.sum_dv / n,
            steps: self.steps,
            no_rule_steps: self.no_rule,
            stalled: self.stalled,
            route_share: self.route.as_ref().map(RouteProgress::share),
        }
    }

    /// The path so far, one point per control step (the start first).
    pub fn path(&self) -> &[Vec2] {
        &self.path
    }

    /// The run as run `run`: its metrics and path.
    pub fn finish(self, run: usize) -> Episode {
        Episode {
            metrics: self.metrics(run),
            path: self.path,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{Command, Perception};

    /// Stands still: every step sees the same distances.
    struct Still;

    impl Controller for Still {
        fn command(&mut self, _: &Perception) -> Command {
            Command {
                accel_m_s2: 0.0,
                omega_rad_s: 0.0,
                fallback: false,
            }
        }
    }

    /// The true FD: a wall straight ahead at a known distance, none, one
    /// at 30° off the heading (inside the ±35° cone: its nearest point),
    /// one beside the robot that enters the cone only at its edge.
    #[test]
    fn the_true_front_distance_is_the_nearest_wall_point_in_the_cone() {
        use crate::sim::geometry::Vec2;
        let seg = |ax: f64, ay: f64, bx: f64, by: f64| Segment {
            a: Vec2::new(ax, ay),
            b: Vec2::new(bx, by),
        };
        let at = |heading_deg: f64| RobotState {
            position: Vec2::zeros(),
            heading_rad: heading_deg.to_radians(),
            velocity_m_s: 0.0,
        };
        let (r, cone) = (0.265, 35f64.to_radians());
        let ahead = [seg(1.5, -5.0, 1.5, 5.0)];
        assert!((front_distance_m(&ahead, &at(0.0), r, cone) - (1.5 - r)).abs() < 1e-12);
        assert_eq!(front_distance_m(&ahead, &at(180.0), r, cone), f64::INFINITY);
        assert_eq!(front_distance_m(&[], &at(0.0), r, cone), f64::INFINITY);
        // Heading 30° off the wall's normal: the nearest point is 30° off
        // the heading, inside the cone.
        assert!((front_distance_m(&ahead, &at(30.0), r, cone) - (1.5 - r)).abs() < 1e-12);
        // At 60°, only the cone's edge (25° off the normal) reaches it.
        let edge = 1.5 / 25f64.to_radians().cos() - r;
        assert!((front_distance_m(&ahead, &at(60.0), r, cone) - edge).abs() < 1e-12);
        // A wall along the robot's right, 0.5 m off: seen at the cone's edge.
        let beside = [seg(-5.0, -0.5, 5.0, -0.5)];
        let edge = 0.5 / 35f64.to_radians().sin() - r;
        assert!((front_distance_m(&beside, &at(0.0), r, cone) - edge).abs() < 1e-12);
    }

    /// A straight corridor `width_m` wide (walls y = 0 and y = width),
    /// the robot at y = `y_m` heading +x (the y = 0 wall on its right).
    fn corridor(width_m: f64, y_m: f64) -> Environment {
        let text = format!(
            "name = \"corridor\"\nmax_time_s = 2.0\n[start]\nx_m = 2.0\ny_m = {y_m}\nheading_deg = 0.0\n\
             [[wall]]\npoints_m = [[0.0, 0.0], [20.0, 0.0]]\nclosed = false\n\
             [[wall]]\npoints_m = [[0.0, {width_m}], [20.0, {width_m}]]\nclosed = false\n"
        );
        Environment::from_toml_str(&text, "corridor.toml", 0.265).unwrap()
    }

    fn rd_error_cm(env: &Environment) -> f64 {
        let sim = SimulatorConfig::default();
        assert_eq!(sim.body_radius_m(), 0.265);
        let setup = RunSetup {
            env,
            sim: &sim,
            control_period_s: 0.25,
            max_velocity_m_s: 0.61,
            rd_cap_m: 3.0,
            reference_m: 0.51,
            stall_s: None,
            route: None,
            perception: PerceptionVariant::Standard,
        };
        let ep = run_episode(setup, &mut Still, 0, 1);
        assert_eq!(ep.metrics.steps, 8);
        ep.metrics.rd_error_cm
    }

    #[test]
    fn the_reference_is_half_a_narrow_passage_and_51_cm_in_a_wide_one() {
        // 0.90 m wide, centre at 0.40 m: RD = 0.40 − 0.265 = 0.135 m,
        // LD = 0.90 − 0.40 − 0.265 = 0.235 m; the passage (0.37 m between
        // the body's edges) is narrower than 2 × 51 cm, so ref = 0.185 m
        // and |RD − ref| = 5.0 cm.
        let e = rd_error_cm(&corridor(0.9, 0.4));
        assert!((e - 5.0).abs() < 1e-9, "{e}");
        // 3 m wide, centre at 0.90 m: RD = 0.635 m, LD = 1.835 m, ref =
        // 0.51 m: 12.5 cm.
        let e = rd_error_cm(&corridor(3.0, 0.9));
        assert!((e - 12.5).abs() < 1e-9, "{e}");
        // Centred in the narrow one: no error at all.
        let e = rd_error_cm(&corridor(0.9, 0.45));
        assert!(e.abs() < 1e-9, "{e}");
    }

    #[test]
    fn side_distances_are_the_nearest_wall_on_each_side_capped() {
        let env = corridor(3.0, 0.9);
        let walls = env.segments();
        let robot = RobotState {
            position: Vec2::new(2.0, 0.9),
            heading_rad: 0.0,
            velocity_m_s: 0.0,
        };
        let (rd, ld) = side_distances(&walls, &robot, 0.265, 1.0);
        assert!((rd - 0.635).abs() < 1e-12, "{rd}");
        assert_eq!(ld, 1.0, "capped");
        // Turned round, the sides swap.
        let back = RobotState {
            heading_rad: std::f64::consts::PI,
            ..robot
        };
        let (rd, ld) = side_distances(&walls, &back, 0.265, 3.0);
        assert!(
            (ld - 0.635).abs() < 1e-9 && (rd - 1.835).abs() < 1e-9,
            "{rd} {ld}"
        );
    }
}
