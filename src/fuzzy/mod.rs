//! Fuzzy sets of the learned rules (paper, section 3, Fig. 1 and
//! eqs. 4–5). Knows nothing of genetic algorithms.

pub mod index;
pub mod rule_base;

use serde::{Deserialize, Serialize};

use crate::problem::Variable;

pub use rule_base::{Conjunction, FuzzyRule, RuleBase};

/// A trapezoidal membership function `a ≤ b ≤ c ≤ d` (Fig. 1): 0 outside
/// `(a, d)`, 1 on `[b, c]`, linear in between. When `a = b` (or `c = d`)
/// the side is vertical: the function is 1 at `b` (at `c`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Trapezoid {
    /// Left foot.
    pub a: f64,
    /// Left shoulder.
    pub b: f64,
    /// Right shoulder.
    pub c: f64,
    /// Right foot.
    pub d: f64,
}

impl Trapezoid {
    /// The trapezoid of a rule's term on `var` with learned points
    /// `b = value(b_index)`, `c = value(c_index)`, and `a`, `d` from
    /// eqs. (4)–(5): `a = max(b − p, lower)`, `d = min(c + p, upper)`.
    pub fn from_grid(var: &Variable, b_index: u16, c_index: u16) -> Self {
        let b = var.value(b_index);
        let c = var.value(c_index);
        let a = if b_index == 0 {
            var.lower
        } else {
            var.value(b_index - 1).max(var.lower)
        };
        let last = (var.steps() - 1) as u16;
        let d = if c_index >= last {
            var.upper
        } else {
            var.value(c_index + 1).min(var.upper)
        };
        Self { a, b, c, d }
    }

    /// Membership degree of `x`, in `[0, 1]`.
    pub fn membership(&self, x: f64) -> f64 {
        if x >= self.b && x <= self.c {
            1.0
        } else if x <= self.a || x >= self.d {
            0.0
        } else if x < self.b {
            ((x - self.a) / (self.b - self.a)).clamp(0.0, 1.0)
        } else {
            ((self.d - x) / (self.d - self.c)).clamp(0.0, 1.0)
        }
    }

    /// True when the term spans the whole universe of `var`: the rule
    /// ignores that variable.
    pub fn spans(&self, var: &Variable) -> bool {
        self.b <= var.lower && self.c >= var.upper
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Role;
    use proptest::prelude::*;

    fn var() -> Variable {
        Variable {
            name: "v".into(),
            role: Role::Input,
            lower: 0.0,
            upper: 60.0,
            precision: 10.0,
            unit: String::new(),
        }
    }

    #[test]
    fn papers_worked_example() {
        // lower 0, upper 60, p 10, b 40, c 60 -> a 30, d 60.
        let t = Trapezoid::from_grid(&var(), 4, 6);
        assert_eq!(
            t,
            Trapezoid {
                a: 30.0,
                b: 40.0,
                c: 60.0,
                d: 60.0
            }
        );
        assert_eq!(t.membership(35.0), 0.5);
        assert_eq!(t.membership(60.0), 1.0);
        assert_eq!(t.membership(30.0), 0.0);
    }

    #[test]
    fn grid_neighbours_of_the_shoulders_have_zero_membership() {
        let t = Trapezoid::from_grid(&var(), 2, 3);
        assert_eq!(t.membership(10.0), 0.0);
        assert_eq!(t.membership(40.0), 0.0);
        assert_eq!(t.membership(20.0), 1.0);
        assert_eq!(t.membership(30.0), 1.0);
    }

    #[test]
    fn clamped_side_is_vertical() {
        let t = Trapezoid::from_grid(&var(), 0, 0);
        assert_eq!((t.a, t.b, t.c, t.d), (0.0, 0.0, 0.0, 10.0));
        assert_eq!(t.membership(0.0), 1.0);
        assert!(Trapezoid::from_grid(&var(), 0, 6).spans(&var()));
    }

    proptest! {
        #[test]
        fn ordered_and_bounded(b in 0u16..7, c in 0u16..7, x in -10.0f64..70.0) {
            let (b, c) = (b.min(c), b.max(c));
            let t = Trapezoid::from_grid(&var(), b, c);
            prop_assert!(t.a <= t.b && t.b <= t.c && t.c <= t.d);
            prop_assert!(t.a >= 0.0 && t.d <= 60.0);
            let m = t.membership(x);
            prop_assert!((0.0..=1.0).contains(&m));
        }
    }
}
