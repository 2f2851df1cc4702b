//! Controllers for the simulator: the learned fuzzy rule base, and a
//! hand-written proportional baseline to compare it with.

use crate::fuzzy::RuleBase;
use crate::fuzzy::index::FiringIndex;
use crate::sim::inputs::InputReader;
use crate::sim::{Command, Controller, Perception};

/// The learned controller: inference over a rule base on the perceived
/// quantities its inputs name (RD, DQ, orientation, LV; FD, LD: see
/// [`crate::sim::inputs`]), read as [`InputReader`] reads them (a wall not
/// seen reads as the far end of its distance's universe). When no rule
/// fires it keeps the velocity and heading (zero acceleration and turn)
/// and reports the fallback.
#[derive(Debug, Clone)]
pub struct FuzzyController {
    rule_base: RuleBase,
    /// Which rules can fire where (the same outputs as `infer`, faster);
    /// `None`: every rule is tried ([`FuzzyController::unindexed`]).
    index: Option<FiringIndex>,
    /// How the inputs read a perception.
    reader: InputReader,
    /// Positions of linear acceleration and angular velocity among the outputs.
    output_pos: [usize; 2],
    x: Vec<f64>,
    y: Vec<f64>,
}

impl FuzzyController {
    /// A controller over `rule_base`, whose inputs must each name a
    /// perceived quantity ([`crate::sim::inputs::Quantity`]) and whose
    /// outputs must be `linear_acceleration` and `angular_velocity`; `None`
    /// otherwise.
    pub fn new(rule_base: RuleBase) -> Option<Self> {
        let find =
            |vars: &[crate::problem::Variable], n: &str| vars.iter().position(|v| v.name == n);
        let reader =
            InputReader::new(rule_base.inputs.iter().map(|v| (v.name.as_str(), v.upper))).ok()?;
        let o = &rule_base.outputs;
        let output_pos = [
            find(o, "linear_acceleration")?,
            find(o, "angular_velocity")?,
        ];
        let (ni, no) = (rule_base.inputs.len(), o.len());
        Some(Self {
            index: Some(FiringIndex::new(&rule_base)),
            rule_base,
            reader,
            output_pos,
            x: vec![0.0; ni],
            y: vec![0.0; no],
        })
    }

    /// The rule base.
    pub fn rule_base(&self) -> &RuleBase {
        &self.rule_base
    }

    /// How its inputs read a perception.
    pub fn reader(&self) -> &InputReader {
        &self.reader
    }

    /// The same controller trying every rule at every step
    /// ([`RuleBase::infer`], without the [`FiringIndex`]): the same
    /// commands, bit for bit, more slowly; for benches and tests.
    pub fn unindexed(mut self) -> Self {
        self.index = None;
        self
    }
}

impl Controller for FuzzyController {
    fn command(&mut self, p: &Perception) -> Command {
        self.reader.read(p, &mut self.x);
        let fired = match &mut self.index {
            Some(index) => index.infer(&self.rule_base, &self.x, &mut self.y),
            None => self.rule_base.infer(&self.x, &mut self.y),
        };
        if fired {
            Command {
                accel_m_s2: self.y[self.output_pos[0]],
                omega_rad_s: self.y[self.output_pos[1]],
                fallback: false,
            }
        } else {
            Command {
                accel_m_s2: 0.0,
                omega_rad_s: 0.0,
                fallback: true,
            }
        }
    }
}

/// A hand-written baseline: turn rate proportional to the distance error
/// and the orientation, target velocity reduced when badly oriented or
/// close to a wall ahead-right, and a slow right turn when no wall is seen.
#[derive(Debug, Clone)]
pub struct ProportionalController {
    reference_m: f64,
    max_velocity_m_s: f64,
    control_period_s: f64,
    /// rad/s per metre of distance error.
    pub k_distance: f64,
    /// rad/s per radian of orientation.
    pub k_orientation: f64,
}

impl ProportionalController {
    /// The baseline for a reference distance (m), a velocity limit (m/s)
    /// and a control period (s).
    pub fn new(reference_m: f64, max_velocity_m_s: f64, control_period_s: f64) -> Self {
        Self {
            reference_m,
            max_velocity_m_s,
            control_period_s,
            k_distance: 1.5,
            k_orientation: 2.0,
        }
    }
}

impl Controller for ProportionalController {
    fn command(&mut self, p: &Perception) -> Command {
        let lost = !p.rd_m.is_finite() || p.rd_m > 3.0;
        let theta = (p.orientation_tenths_deg / 10.0).to_radians();
        let (omega, v_target) = if lost {
            (-0.6, 0.5 * self.max_velocity_m_s)
        } else {
            let err = (p.rd_m - self.reference_m).clamp(-1.0, 1.0);
            let omega = (self.k_orientation * theta - self.k_distance * err).clamp(-1.0, 1.0);
            let slow = 1.0 - (theta.abs() / 45f64.to_radians()).min(1.0) * 0.6;
            (omega, self.max_velocity_m_s * slow)
        };
        let accel = ((v_target - p.lv_m_s) / self.control_period_s).clamp(-1.0, 1.0);
        Command {
            accel_m_s2: accel,
            omega_rad_s: omega,
            fallback: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::fuzzy::{Conjunction, FuzzyRule, Trapezoid};
    use crate::sim::Perception;

    fn perception(rd_m: f64, orientation_tenths_deg: f64) -> Perception {
        Perception {
            rd_m,
            ld_m: f64::INFINITY,
            fd_m: f64::INFINITY,
            orientation_tenths_deg,
            lv_m_s: 0.3,
            right_fitted: true,
        }
    }

    fn one_rule_controller() -> FuzzyController {
        let config = Config::embedded_default().unwrap();
        let inputs = config.inputs();
        let outputs = config.outputs();
        // RD in [0, 1] (any DQ, orientation, LV) -> accelerate 0.5, turn right 0.2.
        let full = |v: &crate::problem::Variable| Trapezoid {
            a: v.lower,
            b: v.lower,
            c: v.upper,
            d: v.upper,
        };
        let mut antecedent: Vec<Trapezoid> = inputs.iter().map(full).collect();
        antecedent[0] = Trapezoid {
            a: 0.0,
            b: 0.0,
            c: 1.0,
            d: 1.2,
        };
        let rb = RuleBase {
            inputs,
            outputs,
            rules: vec![FuzzyRule {
                antecedent,
                consequent: vec![0.5, -0.2],
            }],
            conjunction: Conjunction::Product,
        };
        FuzzyController::new(rb).unwrap()
    }

    #[test]
    fn fuzzy_controller_maps_perception_to_the_rule_outputs() {
        let mut c = one_rule_controller();
        let cmd = c.command(&perception(0.5, 0.0));
        assert_eq!(
            (cmd.accel_m_s2, cmd.omega_rad_s, cmd.fallback),
            (0.5, -0.2, false)
        );
    }

    #[test]
    fn no_firing_rule_falls_back_to_holding_course() {
        let mut c = one_rule_controller();
        // Nothing seen on the right: RD reads as 3 m, outside the rule.
        let cmd = c.command(&perception(f64::INFINITY, 0.0));
        assert_eq!(
            (cmd.accel_m_s2, cmd.omega_rad_s, cmd.fallback),
            (0.0, 0.0, true)
        );
    }

    #[test]
    fn fuzzy_controller_needs_perceived_inputs_and_the_two_outputs() {
        let rb = one_rule_controller().rule_base().clone();
        let mut ld = rb.clone();
        // LD is perceived: a rule base may read it in DQ's place.
        ld.inputs[1].name = "LD".into();
        assert!(FuzzyController::new(ld).is_some());
        let mut unknown = rb.clone();
        unknown.inputs[1].name = "speed".into();
        assert!(FuzzyController::new(unknown).is_none());
        let mut output = rb;
        output.outputs[0].name = "linear_velocity".into();
        assert!(FuzzyController::new(output).is_none());
    }

    #[test]
    fn an_input_reads_its_own_quantity_wherever_it_stands() {
        // The rule fires for RD in [0, 1]; with the rule base's RD input
        // renamed FD, it fires on FD instead, and RD is not read.
        let mut rb = one_rule_controller().rule_base().clone();
        rb.inputs[0].name = "FD".into();
        let mut c = FuzzyController::new(rb).unwrap();
        let mut p = perception(0.5, 0.0);
        assert!(c.command(&p).fallback, "FD unseen: the far end, no rule");
        p.fd_m = 0.5;
        p.rd_m = f64::INFINITY;
        assert!(!c.command(&p).fallback, "FD 0.5 m fires the rule");
    }

    #[test]
    fn baseline_turns_away_when_approaching_and_towards_when_far() {
        let mut b = Config::embedded_default().unwrap().baseline();
        assert!(
            b.command(&perception(0.51, 300.0)).omega_rad_s > 0.0,
            "approaching: turn left"
        );
        assert!(
            b.command(&perception(1.2, 0.0)).omega_rad_s < 0.0,
            "far: turn right"
        );
        assert!(
            b.command(&perception(f64::INFINITY, 0.0)).omega_rad_s < 0.0,
            "lost: search right"
        );
    }
}
