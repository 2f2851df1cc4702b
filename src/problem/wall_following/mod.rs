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

use serde::{Deserialize, Serialize};

use crate::problem::{ExampleSet, Problem, Role, Variable};

mod motion;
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
///
/// Written to a text format (TOML, JSON) without `front_horizon_s` when
/// it is unset, so a four-input configuration's `rules.json` has the bytes
/// it had before FD; a binary format (bincode) always carries every field.
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
    /// With FD among the inputs: how long the path is checked against the
    /// wall ahead, s (from the start of the look-ahead; `None`: the whole
    /// look-ahead). The wall ahead is a concave corner: perpendicular to
    /// the right wall, FD from the body's edge, reached when the body's
    /// displacement along the wall within this time exceeds FD.
    #[serde(default)]
    pub front_horizon_s: Option<f64>,
}

impl Serialize for ForwardModelConfig {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let text_without_front = serializer.is_human_readable() && self.front_horizon_s.is_none();
        let fields = if text_without_front { 6 } else { 7 };
        let mut s = serializer.serialize_struct("ForwardModelConfig", fields)?;
        s.serialize_field("control_period_s", &self.control_period_s)?;
        s.serialize_field("horizon_s", &self.horizon_s)?;
        s.serialize_field("hold_acceleration", &self.hold_acceleration)?;
        s.serialize_field("turn_s", &self.turn_s)?;
        s.serialize_field("turn_until_parallel", &self.turn_until_parallel)?;
        s.serialize_field("collision_scores_zero", &self.collision_scores_zero)?;
        if text_without_front {
            s.skip_field("front_horizon_s")?;
        } else {
            s.serialize_field("front_horizon_s", &self.front_horizon_s)?;
        }
        s.end()
    }
}

/// The wall-following problem of the paper.
#[derive(Debug, Clone)]
pub struct WallFollowing {
    inputs: Vec<Variable>,
    outputs: Vec<Variable>,
    examples: ExampleSet,
    sf: WallFollowingConfig,
    model: ForwardModelConfig,
    /// Where each quantity the model reads sits among the inputs.
    axes: Axes,
    /// Positions of linear acceleration, angular velocity among the outputs.
    output_pos: [usize; 2],
    /// The motions of the grid, built on first use: a process that only
    /// reads score tables computed elsewhere (a worker mapping its
    /// coordinator's tables) never builds them.
    motion_cache: OnceLock<MotionCache>,
    /// Grid steps of (orientation, LV, acceleration, angular velocity); 1
    /// for an orientation or LV that is not an input.
    motion_steps: [usize; 4],
    /// [`Situation`] of every grid (RD, DQ or LD, FD), row-major.
    situations: Vec<Situation>,
    /// Grid steps of (RD, DQ or LD, FD); 1 for one that is not an input.
    situation_steps: [usize; 3],
}

pub use motion::Motion;
use motion::MotionCache;

/// Positions among the inputs of the quantities the forward model reads
/// (`None`: not an input; the model then holds it at its nominal value,
/// [`WallFollowing::nominal`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Axes {
    rd: usize,
    dq: Option<usize>,
    orientation: Option<usize>,
    lv: Option<usize>,
    fd: Option<usize>,
    ld: Option<usize>,
}

/// The precisions of Table 1 that normalise SF's orientation and velocity
/// terms (eqs. 11–12) when orientation or LV is not an input.
const TABLE1_PRECISION_ORIENTATION: f64 = 50.0;
const TABLE1_PRECISION_LV: f64 = 0.125;

/// The part of a prediction that depends on the situation's distances
/// alone (RD, DQ or LD, FD), shared by every action.
#[derive(Debug, Clone, Copy)]
struct Situation {
    rd_m: f64,
    ld_m: f64,
    width_m: f64,
    left_wall: bool,
    reference_m: f64,
    target_velocity_m_s: f64,
    /// The wall ahead's distance from the body's edge, m.
    fd_m: f64,
    /// Whether there is a wall ahead (FD below its upper end).
    front_wall: bool,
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
    /// Builds the problem from validated variables (inputs named after
    /// perceived quantities, RD among them, not both DQ and LD; the two
    /// outputs of [`WALL_FOLLOWING_VARIABLES`]), SF parameters and
    /// forward model.
    pub fn new(
        variables: &[Variable],
        sf: &WallFollowingConfig,
        model: &ForwardModelConfig,
    ) -> Self {
        let inputs = Variable::of_role(variables, Role::Input);
        let outputs = Variable::of_role(variables, Role::Output);
        let find = |vars: &[Variable], name: &str| vars.iter().position(|v| v.name == name);
        let pos = |vars: &[Variable], name: &str| find(vars, name).unwrap_or(0);
        let axes = Axes {
            rd: pos(&inputs, "RD"),
            dq: find(&inputs, "DQ"),
            orientation: find(&inputs, "orientation"),
            lv: find(&inputs, "LV"),
            fd: find(&inputs, "FD"),
            ld: find(&inputs, "LD"),
        };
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
            axes,
            output_pos,
            motion_cache: OnceLock::new(),
            motion_steps: [0; 4],
            situations: Vec::new(),
            situation_steps: [0; 3],
        };
        p.motion_steps = p
            .motion_steps_vars()
            .map(|(v, _)| v.map_or(1, Variable::steps));
        let values = |pos: Option<usize>| -> Vec<f64> {
            match pos {
                Some(j) => {
                    let v = &p.inputs[j];
                    (0..v.steps() as u16).map(|i| v.value(i)).collect()
                }
                None => vec![f64::INFINITY],
            }
        };
        let rd = values(Some(p.axes.rd));
        let left = values(p.axes.dq.or(p.axes.ld));
        let fd = values(p.axes.fd);
        p.situation_steps = [rd.len(), left.len(), fd.len()];
        let mut situations = Vec::with_capacity(rd.len() * left.len() * fd.len());
        for &r in &rd {
            for &l in &left {
                for &f in &fd {
                    situations.push(p.situation_of(r, l, f));
                }
            }
        }
        p.situations = situations;
        p
    }

    /// The variables of a [`Motion`] (orientation, LV, linear
    /// acceleration, angular velocity), each with its nominal value (the
    /// one the model holds when it is not an input).
    fn motion_steps_vars(&self) -> [(Option<&Variable>, f64); 4] {
        let input = |p: Option<usize>| p.map(|j| &self.inputs[j]);
        let (or0, lv0) = self.nominal();
        [
            (input(self.axes.orientation), or0),
            (input(self.axes.lv), lv0),
            (Some(&self.outputs[self.output_pos[0]]), 0.0),
            (Some(&self.outputs[self.output_pos[1]]), 0.0),
        ]
    }

    /// The nominal situation's orientation (parallel to the wall) and
    /// velocity (the maximum): what the model holds when orientation or LV
    /// is not an input. Without DQ or LD there is no wall on the left;
    /// without FD none ahead.
    pub fn nominal(&self) -> (f64, f64) {
        (0.0, self.sf.max_velocity_m_s)
    }

    /// The forward model's prediction for the situation
    /// (`rd_m`, `dq`, `orientation_tenths_deg`, `lv_m_s`) and the action
    /// (`accel_m_s2`, `omega_rad_s`), with no wall ahead. `dq` is LD, m,
    /// when the configuration reads LD instead of DQ.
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
        self.predict_with(rd_m, dq, f64::INFINITY, &m)
    }

    /// The prediction from a situation's distances (RD, DQ or LD as the
    /// configuration reads it, FD: `INFINITY` for no wall ahead) and a
    /// computed motion.
    pub fn predict_with(&self, rd_m: f64, dq: f64, fd_m: f64, m: &Motion) -> Prediction {
        self.predict_in(&self.situation_of(rd_m, dq, fd_m), m)
    }

    /// What the prediction needs of a situation's distances, whatever the
    /// action: the left wall (from DQ, from LD, or none), the corridor
    /// rule's reference and target, the wall ahead.
    fn situation_of(&self, rd_m: f64, left: f64, fd_m: f64) -> Situation {
        let (ld_m, left_wall) = match (self.axes.dq, self.axes.ld) {
            (Some(j), _) => (left * rd_m, left < self.inputs[j].upper),
            (None, Some(j)) => (left, left < self.inputs[j].upper),
            (None, None) => (f64::INFINITY, false),
        };
        let width_m = rd_m + ld_m;
        let (reference_m, target_velocity_m_s) = self.targets(width_m, left_wall);
        let front_wall = self.axes.fd.is_some_and(|j| fd_m < self.inputs[j].upper);
        Situation {
            rd_m,
            ld_m,
            width_m,
            left_wall,
            reference_m,
            target_velocity_m_s,
            fd_m,
            front_wall,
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
        } else if s.front_wall && s.fd_m - m.forward_m < 0.0 {
            // Stopped at the wall ahead; RD as the path would have it.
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
        let p_or = self
            .axes
            .orientation
            .map_or(TABLE1_PRECISION_ORIENTATION, |j| self.inputs[j].precision);
        self.sf.orientation_weight * orientation_tenths_deg.abs() / p_or
    }

    /// The precisions that normalise SF's distance and velocity terms.
    fn precisions_rd_lv(&self) -> (f64, f64) {
        let p_lv = self
            .axes
            .lv
            .map_or(TABLE1_PRECISION_LV, |j| self.inputs[j].precision);
        (self.inputs[self.axes.rd].precision, p_lv)
    }

    /// SF of a predicted state whose orientation term is `a3`.
    fn score_with(&self, p: &Prediction, a3: f64) -> f64 {
        if p.collided && self.model.collision_scores_zero {
            return 0.0;
        }
        let (p_rd, p_lv) = self.precisions_rd_lv();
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
    /// motion once, then every (RD, DQ or LD, FD) situation against it.
    fn score_examples(&self, action: &[u16], out: &mut [f64]) {
        let [n_or, n_lv, n_acc, n_om] = self.motion_steps;
        let [n_rd, n_left, n_fd] = self.situation_steps;
        let [ia, iw] = self.output_pos.map(|p| usize::from(action[p]));
        let full = self.examples.is_full_grid() && out.len() == self.examples.len();
        if !(full && ia < n_acc && iw < n_om) {
            let ex = &self.examples;
            for (l, o) in out.iter_mut().enumerate() {
                *o = self.score_grid(ex.example(l), action);
            }
            return;
        }
        // Row-major strides of the example grid, per quantity (0 for one
        // that is not an input: it has one value).
        let dims = self.examples.dims();
        let mut strides = vec![1usize; dims.len()];
        for j in (0..dims.len().saturating_sub(1)).rev() {
            strides[j] = strides[j + 1] * dims[j + 1];
        }
        let stride = |p: Option<usize>| p.map_or(0, |j| strides[j]);
        let axes = self.axes;
        let (s_rd, s_left, s_fd) = (
            stride(Some(axes.rd)),
            stride(axes.dq.or(axes.ld)),
            stride(axes.fd),
        );
        let (s_or, s_lv) = (stride(axes.orientation), stride(axes.lv));
        let rows =
            MotionRows::of_action(self.motions(), self.motion_steps, ia, iw, axes.fd.is_some());
        let consts = self.row_constants();
        let n_m = n_or * n_lv;
        // A motion's place in a situation's run of the output: with
        // orientation and LV the last two inputs, in that order, a
        // situation's row is one run of the output; otherwise it goes
        // through a scratch row.
        let offsets: Vec<usize> = (0..n_m)
            .map(|m| (m / n_lv) * s_or + (m % n_lv) * s_lv)
            .collect();
        let contiguous = offsets.iter().enumerate().all(|(m, &o)| o == m);
        let mut row = vec![0.0; if contiguous { 0 } else { n_m }];
        let mut k = 0;
        for ir in 0..n_rd {
            for iq in 0..n_left {
                for jf in 0..n_fd {
                    let situation = &self.situations[k];
                    k += 1;
                    let base = ir * s_rd + iq * s_left + jf * s_fd;
                    if contiguous {
                        sf_row(situation, &rows, &consts, &mut out[base..base + n_m]);
                    } else {
                        sf_row(situation, &rows, &consts, &mut row);
                        for (&o, &x) in offsets.iter().zip(&row) {
                            out[base + o] = x;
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
        let axes = self.axes;
        let at = |p: Option<usize>, nominal: f64| p.map_or(nominal, |j| inputs[j]);
        let (or0, lv0) = self.nominal();
        let rd = inputs[axes.rd];
        let left = at(axes.dq.or(axes.ld), f64::INFINITY);
        let fd = at(axes.fd, f64::INFINITY);
        let (or, lv) = (at(axes.orientation, or0), at(axes.lv, lv0));
        let [acc, omega] = self.output_pos.map(|i| outputs[i]);
        let p = match self.cached_motion([or, lv, acc, omega]) {
            Some(m) => self.predict_with(rd, left, fd, m),
            None => self.predict_with(
                rd,
                left,
                fd,
                &self.motion(or / TENTHS_DEG_PER_RAD, lv, acc, omega),
            ),
        };
        self.score_prediction(&p)
    }
}

#[cfg(test)]
mod tests;
