//! The wall-following problem (paper, section 4): SF of eqs. (9)–(12) with
//! the corridor rule, over a forward model that predicts the state a rule's
//! action leads to.
//!
//! # The forward model
//! The paper scores "the state reached by the system after applying the
//! rule" but gives no model. Here the robot faces a straight wall on its
//! right (and, when `DQ` is below its upper end, a parallel wall on its left
//! at `LD = DQ · RD`). With orientation `θ` (positive: approaching the right
//! wall), velocity `v₀ = min(LV, v_max)`, and the action
//! (linear acceleration `a`, angular velocity `ω`, positive counter-clockwise),
//! over the look-ahead `t ∈ [0, T + H]` (`T = control_period_s`,
//! `H = horizon_s`):
//!
//! 1. heading `θ(t) = θ − ω·min(t, turn_s)`; with `turn_until_parallel`, a
//!    turn towards parallel (`θ·ω > 0`) goes on until `θ(t) = 0` instead;
//! 2. velocity `v(t) = clamp(v₀ + a·t, 0, v_max)` (`hold_acceleration`;
//!    otherwise `a` acts for `T` only);
//! 3. lateral displacement towards the right wall `y(t) = ∫ v sin θ dt`
//!    (midpoint rule, steps ≤ 50 ms);
//! 4. `RD' = RD − y(T+H)`; the path collides if `RD − max y < 0`, or, with
//!    a left wall, `LD + min y < 0`; a colliding path stops at the wall
//!    (`v' = 0`), and with `collision_scores_zero` it scores 0;
//! 5. SF of eqs. (9)–(12) on `(RD', v(T+H), θ(T+H))`.
//!
//! Corridor rule: with a left wall and free width `w = RD + LD` below twice
//! the reference distance, the reference becomes `w/2` and the target
//! velocity `v_max · max(w / (2·reference), corridor_velocity_floor)`.
//!
//! The motion does not depend on RD or DQ, so it is computed once per grid
//! (orientation, LV, acceleration, angular velocity) and cached: on every
//! core by [`Problem::prepare_scoring`] before a score table is built, or
//! on first use (a worker that maps its coordinator's tables builds it only
//! when it first needs ASF; a refine worker, which drives the simulator,
//! never does).

use std::sync::OnceLock;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::problem::{ExampleSet, Problem, Role, Variable};

mod rows;
use rows::{MotionRows, sf_row};

/// Tenths of a degree per radian.
const TENTHS_DEG_PER_RAD: f64 = 1800.0 / std::f64::consts::PI;

/// Names of the six wall-following variables, in the roles the problem needs.
pub const WALL_FOLLOWING_VARIABLES: [(&str, Role); 6] = [
    ("RD", Role::Input),
    ("DQ", Role::Input),
    ("orientation", Role::Input),
    ("LV", Role::Input),
    ("linear_acceleration", Role::Output),
    ("angular_velocity", Role::Output),
];

/// Parameters of SF, eqs. (9)–(12).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallFollowingConfig {
    /// Desired distance to the followed (right) wall, metres from the body edge.
    pub reference_distance_m: f64,
    /// Maximum velocity of the robot, m/s.
    pub max_velocity_m_s: f64,
    /// Weight of the distance deviation, eq. (10) (paper: 100).
    pub distance_weight: f64,
    /// Weight of the velocity deviation, eq. (11) (paper: 10).
    pub velocity_weight: f64,
    /// Weight of the orientation deviation, eq. (12) (paper: 1).
    pub orientation_weight: f64,
    /// In a corridor the target velocity is
    /// `max_velocity_m_s · max(width / (2 · reference), corridor_velocity_floor)`.
    #[serde(default)]
    pub corridor_velocity_floor: f64,
}

/// Parameters of the forward model (docs/method.md, "The forward model").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForwardModelConfig {
    /// Control period: how long the rule's angular velocity is applied, s.
    pub control_period_s: f64,
    /// Look-ahead after the control period, s: the robot keeps its new
    /// heading and (if `hold_acceleration`) its acceleration.
    pub horizon_s: f64,
    /// Keep accelerating during the look-ahead (velocity saturates in
    /// `[0, max_velocity_m_s]`); otherwise the velocity stays constant.
    pub hold_acceleration: bool,
    /// How long the rule's angular velocity acts when it turns away from
    /// parallel to the wall, s (at least one control period; the heading
    /// is kept afterwards).
    pub turn_s: f64,
    /// A turn towards parallel to the wall goes on until the robot is
    /// parallel (as a controller would keep turning), however long it takes.
    #[serde(default)]
    pub turn_until_parallel: bool,
    /// A predicted path that reaches a wall scores SF = 0 (instead of SF of
    /// the robot stopped at the wall), so condition (3) rejects every
    /// colliding action wherever some action avoids the wall.
    #[serde(default)]
    pub collision_scores_zero: bool,
}

/// The wall-following problem of the paper.
#[derive(Debug, Clone)]
pub struct WallFollowing {
    inputs: Vec<Variable>,
    outputs: Vec<Variable>,
    examples: ExampleSet,
    sf: WallFollowingConfig,
    model: ForwardModelConfig,
    /// Positions of RD, DQ, orientation, LV among the inputs.
    input_pos: [usize; 4],
    /// Positions of linear acceleration, angular velocity among the outputs.
    output_pos: [usize; 2],
    /// The motions of the grid, built on first use: a process that only
    /// reads score tables computed elsewhere (a worker mapping its
    /// coordinator's tables) never builds them.
    motion_cache: OnceLock<MotionCache>,
    /// Grid steps of (orientation, LV, acceleration, angular velocity).
    motion_steps: [usize; 4],
    /// [`Situation`] of every grid (RD, DQ), row-major.
    situations: Vec<Situation>,
    /// Grid steps of (RD, DQ).
    situation_steps: [usize; 2],
}

/// Every grid motion with its orientation term.
#[derive(Debug, Clone)]
struct MotionCache {
    /// [`Motion`] of every grid (orientation, LV, acceleration, angular
    /// velocity), row-major in that order.
    motions: Vec<Motion>,
    /// [`WallFollowing::orientation_term`] of every motion, in the same order.
    orientation_terms: Vec<f64>,
}

/// How the robot moves over the look-ahead, relative to a straight wall on
/// its right: lateral displacement towards that wall (positive: closer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Lateral displacement at the end, m.
    pub lateral_end_m: f64,
    /// Largest lateral displacement along the path (closest to the right wall), m.
    pub lateral_max_m: f64,
    /// Smallest lateral displacement along the path (closest to the left wall), m.
    pub lateral_min_m: f64,
    /// Velocity at the end, m/s.
    pub velocity_end_m_s: f64,
    /// Heading relative to the wall at the end, rad (positive: approaching).
    pub theta_end_rad: f64,
}

/// The part of a prediction that depends on the situation's distances
/// alone (RD, DQ), shared by every action.
#[derive(Debug, Clone, Copy)]
struct Situation {
    rd_m: f64,
    ld_m: f64,
    width_m: f64,
    left_wall: bool,
    reference_m: f64,
    target_velocity_m_s: f64,
}

/// The state the forward model predicts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Distance to the right wall, m.
    pub rd_m: f64,
    /// Velocity, m/s.
    pub velocity_m_s: f64,
    /// Orientation, tenths of a degree (positive: approaching the right wall).
    pub orientation_tenths_deg: f64,
    /// Whether the path reached a wall.
    pub collided: bool,
    /// Reference distance in force (after the corridor rule), m.
    pub reference_m: f64,
    /// Target velocity in force (after the corridor rule), m/s.
    pub target_velocity_m_s: f64,
}

impl WallFollowing {
    /// Builds the problem from validated variables (the six of
    /// [`WALL_FOLLOWING_VARIABLES`]), SF parameters and forward model.
    pub fn new(
        variables: &[Variable],
        sf: &WallFollowingConfig,
        model: &ForwardModelConfig,
    ) -> Self {
        let inputs = Variable::of_role(variables, Role::Input);
        let outputs = Variable::of_role(variables, Role::Output);
        let pos =
            |vars: &[Variable], name: &str| vars.iter().position(|v| v.name == name).unwrap_or(0);
        let input_pos = [
            pos(&inputs, "RD"),
            pos(&inputs, "DQ"),
            pos(&inputs, "orientation"),
            pos(&inputs, "LV"),
        ];
        let output_pos = [
            pos(&outputs, "linear_acceleration"),
            pos(&outputs, "angular_velocity"),
        ];
        let examples = ExampleSet::full_grid(&inputs);
        let mut p = Self {
            inputs,
            outputs,
            examples,
            sf: sf.clone(),
            model: model.clone(),
            input_pos,
            output_pos,
            motion_cache: OnceLock::new(),
            motion_steps: [0; 4],
            situations: Vec::new(),
            situation_steps: [0; 2],
        };
        p.motion_steps = p.motion_vars().map(Variable::steps);
        let (rd, dq) = (&p.inputs[p.input_pos[0]], &p.inputs[p.input_pos[1]]);
        p.situation_steps = [rd.steps(), dq.steps()];
        p.situations = (0..rd.steps() as u16)
            .flat_map(|i| (0..dq.steps() as u16).map(move |j| (i, j)))
            .map(|(i, j)| p.situation(rd.value(i), dq.value(j)))
            .collect();
        p
    }

    /// The motion cache: built by [`Problem::prepare_scoring`] on every
    /// core, or here, on this thread, on first use.
    fn motions(&self) -> &MotionCache {
        self.motion_cache
            .get_or_init(|| self.build_motion_cache(false))
    }

    /// Every grid motion, row-major over (orientation, LV, acceleration,
    /// angular velocity), on every core if `parallel` (each motion is a
    /// pure function of its four values; the same bits either way).
    fn build_motion_cache(&self, parallel: bool) -> MotionCache {
        let vars = self.motion_vars();
        let steps = self.motion_steps;
        let values: Vec<Vec<f64>> = vars
            .iter()
            .zip(steps)
            .map(|(v, n)| (0..n as u16).map(|i| v.value(i)).collect())
            .collect();
        let total: usize = steps.iter().product();
        let sine = |k: usize| {
            let (i, l) = (k / steps[3], k % steps[3]);
            self.heading_sines(values[0][i] / TENTHS_DEG_PER_RAD, values[3][l])
        };
        let n_sines = steps[0] * steps[3];
        let sines: Vec<Vec<f64>> = if parallel {
            (0..n_sines).into_par_iter().map(sine).collect()
        } else {
            (0..n_sines).map(sine).collect()
        };
        // Velocity profiles per (LV, acceleration), few and cheap.
        let profiles: Vec<(Vec<f64>, f64)> = (0..steps[1] * steps[2])
            .map(|k| self.velocity_profile(values[1][k / steps[2]], values[2][k % steps[2]]))
            .collect();
        let motion = |mut k: usize| {
            let mut idx = [0usize; 4];
            for d in (0..4).rev() {
                idx[d] = k % steps[d];
                k /= steps[d];
            }
            let (velocities, v_end) = &profiles[idx[1] * steps[2] + idx[2]];
            self.integrate_profile(
                values[0][idx[0]] / TENTHS_DEG_PER_RAD,
                values[3][idx[3]],
                velocities,
                *v_end,
                &sines[idx[0] * steps[3] + idx[3]],
            )
        };
        let motions: Vec<Motion> = if parallel {
            (0..total).into_par_iter().map(motion).collect()
        } else {
            (0..total).map(motion).collect()
        };
        let orientation_terms = motions
            .iter()
            .map(|m| self.orientation_term(m.theta_end_rad * TENTHS_DEG_PER_RAD))
            .collect();
        MotionCache {
            motions,
            orientation_terms,
        }
    }

    /// The variables a [`Motion`] depends on: orientation, LV, linear
    /// acceleration, angular velocity.
    fn motion_vars(&self) -> [&Variable; 4] {
        [
            &self.inputs[self.input_pos[2]],
            &self.inputs[self.input_pos[3]],
            &self.outputs[self.output_pos[0]],
            &self.outputs[self.output_pos[1]],
        ]
    }

    /// The cached motion when all four values lie exactly on their grids.
    fn cached_motion(&self, values: [f64; 4]) -> Option<&Motion> {
        let mut index = 0usize;
        for (var, x) in self.motion_vars().into_iter().zip(values) {
            let i = var.nearest_index(x);
            if var.value(i) != x {
                return None;
            }
            index = index * var.steps() + usize::from(i);
        }
        self.motions().motions.get(index)
    }

    /// The motion part of the prediction, which does not depend on RD or DQ:
    /// heading `θ(t) = θ₀ − ω·min(t, turn_s)`, velocity
    /// `v(t) = clamp(v₀ + a·t, 0, v_max)` (with `hold_acceleration`; else `a`
    /// acts for one control period only), integrated with the midpoint rule
    /// in steps of at most 50 ms over `control_period_s + horizon_s`.
    pub fn motion(
        &self,
        theta0_rad: f64,
        v0_m_s: f64,
        accel_m_s2: f64,
        omega_rad_s: f64,
    ) -> Motion {
        let sines = self.heading_sines(theta0_rad, omega_rad_s);
        self.integrate(theta0_rad, v0_m_s, accel_m_s2, omega_rad_s, &sines)
    }

    /// The look-ahead `control_period_s + horizon_s`, its number of
    /// midpoint steps (at most 50 ms each) and their length.
    fn integration_steps(&self) -> (f64, usize, f64) {
        let total = self.model.control_period_s + self.model.horizon_s;
        let n = (total / 0.05).ceil().max(1.0) as usize;
        (total, n, total / n as f64)
    }

    /// The heading at time `t` of a turn at `omega_rad_s` from `theta0_rad`.
    fn heading_at(&self, theta0_rad: f64, omega_rad_s: f64, t: f64) -> f64 {
        let (total, _, _) = self.integration_steps();
        let turn = self.model.turn_s.min(total);
        let aligning = self.model.turn_until_parallel && theta0_rad * omega_rad_s > 0.0;
        if aligning {
            // Turning towards parallel: stop there.
            let th = theta0_rad - omega_rad_s * t;
            if theta0_rad > 0.0 {
                th.max(0.0)
            } else {
                th.min(0.0)
            }
        } else {
            theta0_rad - omega_rad_s * t.min(turn)
        }
    }

    /// The sine of the heading at every midpoint of the integration: it
    /// depends on (θ₀, ω) alone, so the motion cache shares it across every
    /// (LV, acceleration).
    fn heading_sines(&self, theta0_rad: f64, omega_rad_s: f64) -> Vec<f64> {
        let (_, n, dt) = self.integration_steps();
        (0..n)
            .map(|i| {
                let tm = (i as f64 + 0.5) * dt;
                self.heading_at(theta0_rad, omega_rad_s, tm).sin()
            })
            .collect()
    }

    /// The motion, integrated over the midpoints with the heading's sines.
    fn integrate(
        &self,
        theta0_rad: f64,
        v0_m_s: f64,
        accel_m_s2: f64,
        omega_rad_s: f64,
        sines: &[f64],
    ) -> Motion {
        let (velocities, v_end) = self.velocity_profile(v0_m_s, accel_m_s2);
        self.integrate_profile(theta0_rad, omega_rad_s, &velocities, v_end, sines)
    }

    /// The velocity at every midpoint of the integration and at its end,
    /// from `v0_m_s` under `accel_m_s2`: it depends on (LV, acceleration)
    /// alone, so the motion cache shares it across every (θ₀, ω).
    fn velocity_profile(&self, v0_m_s: f64, accel_m_s2: f64) -> (Vec<f64>, f64) {
        let vmax = self.sf.max_velocity_m_s;
        let t_ctrl = self.model.control_period_s;
        let (total, n, dt) = self.integration_steps();
        let accel_until = if self.model.hold_acceleration {
            total
        } else {
            t_ctrl
        };
        let v0 = v0_m_s.clamp(0.0, vmax);
        let velocity = |t: f64| (v0 + accel_m_s2 * t.min(accel_until)).clamp(0.0, vmax);
        let midpoints = (0..n).map(|i| velocity((i as f64 + 0.5) * dt)).collect();
        (midpoints, velocity(total))
    }

    /// The motion from the velocity profile (`velocities` at the
    /// midpoints, `v_end` at the end) and the heading's `sines`.
    fn integrate_profile(
        &self,
        theta0_rad: f64,
        omega_rad_s: f64,
        velocities: &[f64],
        v_end: f64,
        sines: &[f64],
    ) -> Motion {
        let (total, _, dt) = self.integration_steps();
        let (mut lateral, mut max, mut min) = (0.0f64, 0.0f64, 0.0f64);
        for (&v, &sin) in velocities.iter().zip(sines) {
            lateral += v * sin * dt;
            max = max.max(lateral);
            min = min.min(lateral);
        }
        Motion {
            lateral_end_m: lateral,
            lateral_max_m: max,
            lateral_min_m: min,
            velocity_end_m_s: v_end,
            theta_end_rad: self.heading_at(theta0_rad, omega_rad_s, total),
        }
    }

    /// The forward model's prediction for the situation
    /// (`rd_m`, `dq`, `orientation_tenths_deg`, `lv_m_s`) and the action
    /// (`accel_m_s2`, `omega_rad_s`).
    pub fn predict(
        &self,
        rd_m: f64,
        dq: f64,
        orientation_tenths_deg: f64,
        lv_m_s: f64,
        accel_m_s2: f64,
        omega_rad_s: f64,
    ) -> Prediction {
        let m = self.motion(
            orientation_tenths_deg / TENTHS_DEG_PER_RAD,
            lv_m_s,
            accel_m_s2,
            omega_rad_s,
        );
        self.predict_with(rd_m, dq, &m)
    }

    /// The prediction from a situation's distances and a computed motion.
    pub fn predict_with(&self, rd_m: f64, dq: f64, m: &Motion) -> Prediction {
        self.predict_in(&self.situation(rd_m, dq), m)
    }

    /// What the prediction needs of a situation's distances, whatever the
    /// action: the left wall, the corridor rule's reference and target.
    fn situation(&self, rd_m: f64, dq: f64) -> Situation {
        let dq_var = &self.inputs[self.input_pos[1]];
        let left_wall = dq < dq_var.upper;
        let ld_m = dq * rd_m;
        let width_m = rd_m + ld_m;
        let (reference_m, target_velocity_m_s) = self.targets(width_m, left_wall);
        Situation {
            rd_m,
            ld_m,
            width_m,
            left_wall,
            reference_m,
            target_velocity_m_s,
        }
    }

    /// The corridor rule: the reference distance and target velocity in
    /// force in a passage `width_m` wide between the body's edges (with a
    /// wall on the left; without one, the configured reference and the
    /// maximum velocity).
    pub fn targets(&self, width_m: f64, left_wall: bool) -> (f64, f64) {
        let vmax = self.sf.max_velocity_m_s;
        let reference = self.sf.reference_distance_m;
        if left_wall && width_m < 2.0 * reference {
            let fraction = (width_m / (2.0 * reference)).max(self.sf.corridor_velocity_floor);
            (width_m / 2.0, vmax * fraction)
        } else {
            (reference, vmax)
        }
    }

    /// The forward model's parameters.
    pub fn model(&self) -> &ForwardModelConfig {
        &self.model
    }

    /// SF's parameters.
    pub fn sf_config(&self) -> &WallFollowingConfig {
        &self.sf
    }

    /// The prediction in a situation after a computed motion.
    fn predict_in(&self, s: &Situation, m: &Motion) -> Prediction {
        let mut rd = s.rd_m - m.lateral_end_m;
        let mut v = m.velocity_end_m_s;
        let mut collided = false;
        if s.rd_m - m.lateral_max_m < 0.0 {
            rd = 0.0;
            v = 0.0;
            collided = true;
        } else if s.left_wall && s.ld_m + m.lateral_min_m < 0.0 {
            rd = s.width_m;
            v = 0.0;
            collided = true;
        }
        Prediction {
            rd_m: rd,
            velocity_m_s: v,
            orientation_tenths_deg: m.theta_end_rad * TENTHS_DEG_PER_RAD,
            collided,
            reference_m: s.reference_m,
            target_velocity_m_s: s.target_velocity_m_s,
        }
    }

    /// SF, eqs. (9)–(12), of a predicted state.
    pub fn score_prediction(&self, p: &Prediction) -> f64 {
        self.score_with(p, self.orientation_term(p.orientation_tenths_deg))
    }

    /// The orientation term `a3` of eq. (12), which depends on the motion
    /// alone (cached per motion in `orientation_terms`).
    fn orientation_term(&self, orientation_tenths_deg: f64) -> f64 {
        let p_or = self.inputs[self.input_pos[2]].precision;
        self.sf.orientation_weight * orientation_tenths_deg.abs() / p_or
    }

    /// SF of a predicted state whose orientation term is `a3`.
    fn score_with(&self, p: &Prediction, a3: f64) -> f64 {
        if p.collided && self.model.collision_scores_zero {
            return 0.0;
        }
        let p_rd = self.inputs[self.input_pos[0]].precision;
        let p_lv = self.inputs[self.input_pos[3]].precision;
        let a1 = self.sf.distance_weight * (p.rd_m - p.reference_m).abs() / p_rd;
        let a2 = self.sf.velocity_weight * (p.target_velocity_m_s - p.velocity_m_s).abs() / p_lv;
        1.0 / (a1 + a2 + a3 + 1.0)
    }
}

impl Problem for WallFollowing {
    fn prepare_scoring(&self) {
        if self.motion_cache.get().is_none() {
            // Another thread may set it first: the same bits either way.
            let _ = self.motion_cache.set(self.build_motion_cache(true));
        }
    }

    fn score_grid(&self, example: &[u16], action: &[u16]) -> f64 {
        self.score_indices(example, action)
    }

    /// One action on the whole grid: per (orientation, LV) the cached
    /// motion once, then every (RD, DQ) situation against it.
    fn score_examples(&self, action: &[u16], out: &mut [f64]) {
        let [n_or, n_lv, n_acc, n_om] = self.motion_steps;
        let [n_rd, n_dq] = self.situation_steps;
        let [ia, iw] = self.output_pos.map(|p| usize::from(action[p]));
        let dims = self.examples.dims();
        let full = self.examples.is_full_grid()
            && out.len() == self.examples.len()
            && dims.len() == 4
            && self.input_pos.map(|p| dims[p]) == [n_rd, n_dq, n_or, n_lv];
        if !(full && ia < n_acc && iw < n_om) {
            let ex = &self.examples;
            for (l, o) in out.iter_mut().enumerate() {
                *o = self.score_grid(ex.example(l), action);
            }
            return;
        }
        // Row-major strides of the example grid, per input position.
        let mut strides = [1usize; 4];
        for j in (0..3).rev() {
            strides[j] = strides[j + 1] * dims[j + 1];
        }
        let [s_rd, s_dq, s_or, s_lv] = self.input_pos.map(|p| strides[p]);
        let rows = MotionRows::of_action(self.motions(), self.motion_steps, ia, iw);
        let consts = self.row_constants();
        let n_m = n_or * n_lv;
        // With the grid in its natural order a situation's row is one run
        // of the output; otherwise it goes through a scratch row.
        let contiguous = s_lv == 1 && s_or == n_lv;
        let mut row = vec![0.0; if contiguous { 0 } else { n_m }];
        for ir in 0..n_rd {
            for iq in 0..n_dq {
                let situation = &self.situations[ir * n_dq + iq];
                let base = ir * s_rd + iq * s_dq;
                if contiguous {
                    sf_row(situation, &rows, &consts, &mut out[base..base + n_m]);
                } else {
                    sf_row(situation, &rows, &consts, &mut row);
                    for io in 0..n_or {
                        for il in 0..n_lv {
                            out[base + io * s_or + il * s_lv] = row[io * n_lv + il];
                        }
                    }
                }
            }
        }
    }

    fn name(&self) -> &str {
        "wall_following"
    }

    fn inputs(&self) -> &[Variable] {
        &self.inputs
    }

    fn outputs(&self) -> &[Variable] {
        &self.outputs
    }

    fn examples(&self) -> &ExampleSet {
        &self.examples
    }

    fn score(&self, inputs: &[f64], outputs: &[f64]) -> f64 {
        let [rd, dq, or, lv] = self.input_pos.map(|i| inputs[i]);
        let [acc, omega] = self.output_pos.map(|i| outputs[i]);
        let p = match self.cached_motion([or, lv, acc, omega]) {
            Some(m) => self.predict_with(rd, dq, m),
            None => self.predict(rd, dq, or, lv, acc, omega),
        };
        self.score_prediction(&p)
    }
}

#[cfg(test)]
mod tests;
