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
//! (linear acceleration `a`, angular velocity `ω`, positive counter-clockwise):
//!
//! 1. heading after one control period `T`: `θ₁ = θ − ω·T`;
//! 2. velocity `v(t) = clamp(v₀ + a·t, 0, v_max)` for `t ∈ [0, T + H]` when
//!    `hold_acceleration` (otherwise `v(t) = v(T)` after `T`);
//! 3. travelled distance `D = ∫₀^{T+H} v(t) dt` (closed form), with the
//!    heading `θ₁` over the whole path ("turn, then go");
//! 4. `RD' = RD − D·sin θ₁`, `LD' = LD + D·sin θ₁`;
//! 5. a path that reaches a wall (`RD' < 0`, or `LD' < 0` with a left wall)
//!    ends there: the distance is clamped at the wall and the velocity is 0;
//! 6. SF of eqs. (9)–(12) on `(RD', v(T+H), θ₁)`; with
//!    `collision_scores_zero`, a path that reached a wall scores 0.
//!
//! Corridor rule: with a left wall and free width `w = RD + LD` below twice
//! the reference distance, the reference becomes `w/2` and the target
//! velocity `v_max · w / (2·reference)`.

use crate::config::{Config, EvaluateAt, ForwardModelConfig, WallFollowingConfig};
use crate::problem::{ExampleSet, Problem, Variable};

/// Tenths of a degree per radian.
const TENTHS_DEG_PER_RAD: f64 = 1800.0 / std::f64::consts::PI;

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
    /// Builds the problem from a validated configuration.
    pub fn new(cfg: &Config) -> Self {
        let inputs = cfg.inputs();
        let outputs = cfg.outputs();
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
        Self {
            inputs,
            outputs,
            examples,
            sf: cfg.wall_following.clone(),
            model: cfg.forward_model.clone(),
            input_pos,
            output_pos,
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
        let vmax = self.sf.max_velocity_m_s;
        let t = self.model.control_period_s;
        let h = self.model.horizon_s;
        let dq_var = &self.inputs[self.input_pos[1]];
        let left_wall = dq < dq_var.upper;
        let ld_m = dq * rd_m;

        let reference = self.sf.reference_distance_m;
        let width = rd_m + ld_m;
        let (reference_m, target_velocity_m_s) = if left_wall && width < 2.0 * reference {
            (width / 2.0, vmax * width / (2.0 * reference))
        } else {
            (reference, vmax)
        };

        let theta1_rad = orientation_tenths_deg / TENTHS_DEG_PER_RAD - omega_rad_s * t;
        let sin1 = theta1_rad.sin();
        let v0 = lv_m_s.clamp(0.0, vmax);
        let hold = self.model.hold_acceleration;
        let (first_m, first_v) = travel(v0, accel_m_s2, vmax, t);
        let (mut distance_m, mut v) = if hold {
            travel(v0, accel_m_s2, vmax, t + h)
        } else {
            (first_m + first_v * h, first_v)
        };
        if self.model.evaluate_at == EvaluateAt::ReferenceCrossing && sin1 != 0.0 {
            let to_crossing_m = (rd_m - reference_m) / sin1;
            if (0.0..distance_m).contains(&to_crossing_m) {
                distance_m = to_crossing_m;
                v = if hold || to_crossing_m <= first_m {
                    // v² = v₀² + 2·a·s while accelerating or braking.
                    (v0 * v0 + 2.0 * accel_m_s2 * to_crossing_m)
                        .max(0.0)
                        .sqrt()
                        .min(vmax)
                } else {
                    first_v
                };
            }
        }
        let lateral_m = distance_m * sin1;
        let mut rd = rd_m - lateral_m;
        let mut collided = false;
        if rd < 0.0 {
            rd = 0.0;
            v = 0.0;
            collided = true;
        } else if left_wall && ld_m + lateral_m < 0.0 {
            rd = rd_m + ld_m;
            v = 0.0;
            collided = true;
        }
        Prediction {
            rd_m: rd,
            velocity_m_s: v,
            orientation_tenths_deg: theta1_rad * TENTHS_DEG_PER_RAD,
            collided,
            reference_m,
            target_velocity_m_s,
        }
    }

    /// SF, eqs. (9)–(12), of a predicted state.
    pub fn score_prediction(&self, p: &Prediction) -> f64 {
        if p.collided && self.model.collision_scores_zero {
            return 0.0;
        }
        let p_rd = self.inputs[self.input_pos[0]].precision;
        let p_or = self.inputs[self.input_pos[2]].precision;
        let p_lv = self.inputs[self.input_pos[3]].precision;
        let a1 = self.sf.distance_weight * (p.rd_m - p.reference_m).abs() / p_rd;
        let a2 = self.sf.velocity_weight * (p.target_velocity_m_s - p.velocity_m_s).abs() / p_lv;
        let a3 = self.sf.orientation_weight * p.orientation_tenths_deg.abs() / p_or;
        1.0 / (a1 + a2 + a3 + 1.0)
    }
}

/// Distance travelled in `duration_s` and the final velocity, with
/// `v(t) = clamp(v0 + a·t, 0, vmax)` and `0 ≤ v0 ≤ vmax`.
fn travel(v0: f64, a: f64, vmax: f64, duration_s: f64) -> (f64, f64) {
    let free = |t: f64| v0 * t + 0.5 * a * t * t;
    if a > 0.0 {
        let t_sat = (vmax - v0) / a;
        if duration_s <= t_sat {
            (free(duration_s), v0 + a * duration_s)
        } else {
            (free(t_sat) + vmax * (duration_s - t_sat), vmax)
        }
    } else if a < 0.0 {
        let t_stop = v0 / -a;
        if duration_s <= t_stop {
            (free(duration_s), v0 + a * duration_s)
        } else {
            (free(t_stop), 0.0)
        }
    } else {
        (v0 * duration_s, v0)
    }
}

impl Problem for WallFollowing {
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
        let p = self.predict(rd, dq, or, lv, acc, omega);
        self.score_prediction(&p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem() -> WallFollowing {
        WallFollowing::new(&Config::embedded_default().unwrap())
    }

    #[test]
    fn travel_saturates_and_stops() {
        assert_eq!(travel(0.5, 0.0, 0.61, 2.0), (1.0, 0.5));
        let (d, v) = travel(0.0, 1.0, 0.61, 2.0);
        assert!((v - 0.61).abs() < 1e-12);
        assert!((d - (0.5 * 0.61 * 0.61 + 0.61 * (2.0 - 0.61))).abs() < 1e-12);
        let (d, v) = travel(0.5, -1.0, 0.61, 2.0);
        assert_eq!(v, 0.0);
        assert!((d - 0.125).abs() < 1e-12);
    }

    #[test]
    fn perfect_state_scores_one() {
        let p = problem();
        // At the reference distance, parallel, at full speed, doing nothing.
        let s = p.score(&[0.51, 2.7, 0.0, 0.61], &[0.0, 0.0]);
        assert!((s - 1.0).abs() < 1e-12, "{s}");
    }

    #[test]
    fn turning_away_from_an_approach_is_better_than_turning_into_it() {
        let p = problem();
        let toward = p.score(&[0.6, 2.7, 200.0, 0.5], &[0.0, -0.5]);
        let away = p.score(&[0.6, 2.7, 200.0, 0.5], &[0.0, 0.5]);
        assert!(away > toward, "{away} vs {toward}");
    }

    #[test]
    fn driving_into_the_wall_collides_and_stops() {
        let p = problem();
        let pr = p.predict(0.2, 2.7, 450.0, 0.6, 1.0, -1.0);
        assert!(pr.collided);
        assert_eq!((pr.rd_m, pr.velocity_m_s), (0.0, 0.0));
    }

    #[test]
    fn reference_crossing_scores_the_state_where_the_path_meets_the_reference() {
        let mut c = Config::embedded_default().unwrap();
        c.forward_model.evaluate_at = EvaluateAt::ReferenceCrossing;
        c.forward_model.hold_acceleration = true;
        let p = WallFollowing::new(&c);
        // 1 m out, heading 30 degrees towards the wall at full speed: crosses 0.51.
        let pr = p.predict(1.01, 2.7, 300.0, 0.61, 0.0, 0.0);
        assert!((pr.rd_m - 0.51).abs() < 1e-9, "{pr:?}");
        assert!(!pr.collided);
        assert!((pr.velocity_m_s - 0.61).abs() < 1e-12);
        // Braking: v at the crossing follows v^2 = v0^2 + 2 a s (s = 1 m).
        let pr = p.predict(1.01, 2.7, 300.0, 0.61, -0.125, 0.0);
        let v = (0.61f64 * 0.61 - 2.0 * 0.125 * 1.0).sqrt();
        assert!((pr.velocity_m_s - v).abs() < 1e-9, "{pr:?} vs {v}");
        // Moving away never crosses: scored at the end of the look-ahead.
        let pr = p.predict(1.01, 2.7, -300.0, 0.61, 0.0, 0.0);
        assert!(pr.rd_m > 1.01);
    }

    #[test]
    fn corridor_halves_the_reference_and_slows_down() {
        let p = problem();
        // RD 0.4, LD 0.3*0.4... use DQ 1.2: LD 0.48, width 0.88 < 1.02.
        let pr = p.predict(0.4, 1.2, 0.0, 0.5, 0.0, 0.0);
        assert!((pr.reference_m - 0.44).abs() < 1e-12);
        assert!(pr.target_velocity_m_s < 0.61);
        let open = p.predict(0.4, 2.7, 0.0, 0.5, 0.0, 0.0);
        assert_eq!(open.reference_m, 0.51);
    }

    #[test]
    fn scores_lie_in_unit_interval_on_the_whole_grid() {
        let p = problem();
        let ex = p.examples();
        assert_eq!(ex.len(), 27_360);
        let mut x = [0.0; 4];
        for l in (0..ex.len()).step_by(97) {
            for (j, &i) in ex.example(l).iter().enumerate() {
                x[j] = p.inputs()[j].value(i);
            }
            for a in [-1.0, 0.0, 1.0] {
                for w in [-1.0, 0.0, 1.0] {
                    let s = p.score(&x, &[a, w]);
                    assert!(s > 0.0 && s <= 1.0, "{s}");
                }
            }
        }
    }
}
