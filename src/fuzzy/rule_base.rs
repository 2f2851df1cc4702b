//! Inference over a learned rule base: trapezoid memberships, conjunction
//! by product (or minimum), and the height defuzzifier of eq. (13) with the
//! crisp consequents: `O_k = Σ_i w_i · y_ik / Σ_i w_i`, `w_i` the rule's
//! firing degree.

use serde::{Deserialize, Serialize};

use crate::fuzzy::Trapezoid;
use crate::problem::Variable;

/// How antecedent memberships combine into a rule's firing degree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Conjunction {
    /// The product t-norm (default).
    #[default]
    Product,
    /// The minimum t-norm.
    Min,
}

/// One rule: a trapezoid per input, a crisp value per output.
#[derive(Debug, Clone, PartialEq)]
pub struct FuzzyRule {
    /// Antecedent terms, in input order.
    pub antecedent: Vec<Trapezoid>,
    /// Crisp consequents, in output order.
    pub consequent: Vec<f64>,
}

/// A rule base ready for inference.
#[derive(Debug, Clone, PartialEq)]
pub struct RuleBase {
    /// Input variables (inputs are clamped to their universes).
    pub inputs: Vec<Variable>,
    /// Output variables.
    pub outputs: Vec<Variable>,
    /// The rules.
    pub rules: Vec<FuzzyRule>,
    /// The conjunction.
    pub conjunction: Conjunction,
}

impl RuleBase {
    /// Firing degree of `rule` on inputs already clamped to their universes.
    pub fn firing(&self, rule: &FuzzyRule, x: &[f64]) -> f64 {
        let mut w = 1.0f64;
        for (t, &xi) in rule.antecedent.iter().zip(x) {
            let m = t.membership(xi);
            w = match self.conjunction {
                Conjunction::Product => w * m,
                Conjunction::Min => w.min(m),
            };
            if w == 0.0 {
                break;
            }
        }
        w
    }

    /// Eq. (13) on `x` (one value per input, clamped to the universes);
    /// writes one value per output into `out` and returns whether any rule
    /// fired (when none does, `out` is left unchanged).
    pub fn infer(&self, x: &[f64], out: &mut [f64]) -> bool {
        let clamped: Vec<f64> = x
            .iter()
            .zip(&self.inputs)
            .map(|(&v, var)| {
                if v.is_nan() {
                    var.lower
                } else {
                    v.clamp(var.lower, var.upper)
                }
            })
            .collect();
        let mut total = 0.0;
        let mut acc = vec![0.0; self.outputs.len()];
        for r in &self.rules {
            let w = self.firing(r, &clamped);
            if w > 0.0 {
                total += w;
                for (a, y) in acc.iter_mut().zip(&r.consequent) {
                    *a += w * y;
                }
            }
        }
        if total > 0.0 {
            for (o, a) in out.iter_mut().zip(acc) {
                *o = a / total;
            }
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Role;

    fn rb(conjunction: Conjunction) -> RuleBase {
        let v = |name: &str, role, lower, upper| Variable {
            name: name.into(),
            role,
            lower,
            upper,
            precision: 1.0,
            unit: String::new(),
        };
        let t = |a, b, c, d| Trapezoid { a, b, c, d };
        RuleBase {
            inputs: vec![
                v("x", Role::Input, 0.0, 10.0),
                v("y", Role::Input, 0.0, 10.0),
            ],
            outputs: vec![v("u", Role::Output, -1.0, 1.0)],
            rules: vec![
                FuzzyRule {
                    antecedent: vec![t(0.0, 0.0, 4.0, 6.0), t(0.0, 0.0, 10.0, 10.0)],
                    consequent: vec![1.0],
                },
                FuzzyRule {
                    antecedent: vec![t(4.0, 6.0, 10.0, 10.0), t(0.0, 2.0, 10.0, 10.0)],
                    consequent: vec![-1.0],
                },
            ],
            conjunction,
        }
    }

    #[test]
    fn height_defuzzification_weights_crisp_consequents() {
        let r = rb(Conjunction::Product);
        let mut out = [0.0];
        assert!(r.infer(&[2.0, 5.0], &mut out));
        assert_eq!(out[0], 1.0);
        // x = 5: both at 0.5 -> average of 1 and -1.
        assert!(r.infer(&[5.0, 5.0], &mut out));
        assert!(out[0].abs() < 1e-12);
        // x = 5.5, y = 1: w1 = 0.25, w2 = 0.75 * 0.5 = 0.375.
        assert!(r.infer(&[5.5, 1.0], &mut out));
        assert!((out[0] - (0.25 - 0.375) / 0.625).abs() < 1e-12);
        let m = rb(Conjunction::Min);
        assert!(m.infer(&[5.5, 1.0], &mut out));
        assert!((out[0] - (0.25 - 0.5) / 0.75).abs() < 1e-12);
    }

    #[test]
    fn inputs_are_clamped_and_no_rule_is_reported() {
        let r = rb(Conjunction::Product);
        let mut out = [7.0];
        assert!(r.infer(&[-3.0, 50.0], &mut out), "clamped to (0, 10)");
        assert_eq!(out[0], 1.0);
        let mut only_second = r.clone();
        only_second.rules.remove(0);
        let mut out = [7.0];
        assert!(!only_second.infer(&[1.0, 5.0], &mut out));
        assert_eq!(out[0], 7.0);
    }
}
