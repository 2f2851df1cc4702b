//! Which rules can fire where: an exact shortcut for [`RuleBase::infer`]
//! on large rule bases (a learned one has hundreds of rules, of which a
//! handful fire at any input).
//!
//! Each input's universe is cut into [`BINS`] equal bins; each bin keeps
//! the set of rules (a bitset, in rule order) whose term's support
//! `[a, d]` meets the bin, widened by a hair for rounding. A rule fires
//! only where every membership is above 0, which needs `a ≤ x ≤ d` on
//! every input, so the rules outside the AND of the inputs' bins are ones
//! `infer` would find not firing. [`FiringIndex::infer`] then computes the
//! candidates' firing degrees and sums them in rule order with the same
//! operations as [`RuleBase::infer`]: the same bits, tested.

use crate::fuzzy::RuleBase;

/// Bins per input.
pub const BINS: usize = 64;

/// The index of a rule base ([`FiringIndex::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FiringIndex {
    /// Per input: its universe's lower end, and bins per unit.
    lower: Vec<f64>,
    scale: Vec<f64>,
    /// Words per bitset.
    words: usize,
    /// `sets[(input · BINS + bin) · words + w]`.
    sets: Vec<u64>,
    /// Scratch: the clamped inputs, the candidates, the sums.
    clamped: Vec<f64>,
    mask: Vec<u64>,
    acc: Vec<f64>,
}

impl FiringIndex {
    /// Indexes `rb`'s rules.
    pub fn new(rb: &RuleBase) -> Self {
        let n = rb.rules.len();
        let words = n.div_ceil(64).max(1);
        let mut sets = vec![0u64; rb.inputs.len() * BINS * words];
        let (mut lower, mut scale) = (Vec::new(), Vec::new());
        for (i, var) in rb.inputs.iter().enumerate() {
            let span = var.upper - var.lower;
            let s = if span > 0.0 && span.is_finite() {
                BINS as f64 / span
            } else {
                0.0
            };
            lower.push(var.lower);
            scale.push(s);
            // Rounding of a bin's ends and of an input's bin: far below this.
            let hair = 1e-9 * span.abs().max(1.0);
            for bin in 0..BINS {
                let (lo, hi) = if s > 0.0 {
                    (
                        var.lower + bin as f64 / s - hair,
                        var.lower + (bin + 1) as f64 / s + hair,
                    )
                } else {
                    (f64::NEG_INFINITY, f64::INFINITY)
                };
                for (r, rule) in rb.rules.iter().enumerate() {
                    let t = &rule.antecedent[i];
                    // Not `t.d < lo || t.a > hi`: a NaN foot stays in.
                    if !(t.d < lo || t.a > hi) {
                        sets[(i * BINS + bin) * words + r / 64] |= 1 << (r % 64);
                    }
                }
            }
        }
        Self {
            lower,
            scale,
            words,
            sets,
            clamped: vec![0.0; rb.inputs.len()],
            mask: vec![0; words],
            acc: vec![0.0; rb.outputs.len()],
        }
    }

    /// [`RuleBase::infer`] of `rb` (the rule base this indexes) on `x`,
    /// over the candidate rules only: the same outputs, bit for bit.
    pub fn infer(&mut self, rb: &RuleBase, x: &[f64], out: &mut [f64]) -> bool {
        for ((c, &v), var) in self.clamped.iter_mut().zip(x).zip(&rb.inputs) {
            *c = if v.is_nan() {
                var.lower
            } else {
                v.clamp(var.lower, var.upper)
            };
        }
        self.mask.fill(u64::MAX);
        for (i, &v) in self.clamped.iter().enumerate() {
            let bin = (((v - self.lower[i]) * self.scale[i]) as usize).min(BINS - 1);
            let set = &self.sets[(i * BINS + bin) * self.words..][..self.words];
            for (m, s) in self.mask.iter_mut().zip(set) {
                *m &= s;
            }
        }
        let mut total = 0.0;
        self.acc.fill(0.0);
        for (w, &word) in self.mask.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let r = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let Some(rule) = rb.rules.get(r) else {
                    break;
                };
                let f = rb.firing(rule, &self.clamped);
                if f > 0.0 {
                    total += f;
                    for (a, y) in self.acc.iter_mut().zip(&rule.consequent) {
                        *a += f * y;
                    }
                }
            }
        }
        if total > 0.0 {
            for (o, a) in out.iter_mut().zip(&self.acc) {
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
    use crate::fuzzy::{Conjunction, FuzzyRule, Trapezoid};
    use crate::problem::{Role, Variable};
    use proptest::prelude::*;

    fn var(name: &str, role: Role, lower: f64, upper: f64) -> Variable {
        Variable {
            name: name.into(),
            role,
            lower,
            upper,
            precision: 0.1,
            unit: String::new(),
        }
    }

    /// A term on [lower, upper] from four fractions of it.
    fn term(lower: f64, upper: f64, mut p: [f64; 4]) -> Trapezoid {
        p.sort_by(f64::total_cmp);
        let at = |f: f64| lower + f * (upper - lower);
        Trapezoid {
            a: at(p[0]),
            b: at(p[1]),
            c: at(p[2]),
            d: at(p[3]),
        }
    }

    proptest! {
        /// On random rule bases (narrow and wide terms, some spanning the
        /// universe) and random inputs (some outside the universes, some
        /// on a term's corner), the index gives `infer`'s bits.
        #[test]
        fn the_index_gives_infers_bits(
            terms in prop::collection::vec(
                (prop::array::uniform4(0.0f64..1.0), prop::array::uniform4(0.0f64..1.0),
                 -2.0f64..2.0, -1.0f64..1.0),
                1..200,
            ),
            xs in prop::collection::vec((-0.2f64..1.2, -0.2f64..1.2), 1..50),
            min in any::<bool>(),
        ) {
            let universes = [(0.0, 3.0), (-450.0, 450.0)];
            let rules: Vec<FuzzyRule> = terms
                .iter()
                .map(|(p, q, y0, y1)| FuzzyRule {
                    antecedent: vec![
                        term(universes[0].0, universes[0].1, *p),
                        term(universes[1].0, universes[1].1, *q),
                    ],
                    consequent: vec![*y0, *y1],
                })
                .collect();
            let rb = RuleBase {
                inputs: vec![
                    var("x", Role::Input, universes[0].0, universes[0].1),
                    var("y", Role::Input, universes[1].0, universes[1].1),
                ],
                outputs: vec![
                    var("u", Role::Output, -2.0, 2.0),
                    var("v", Role::Output, -1.0, 1.0),
                ],
                rules,
                conjunction: if min { Conjunction::Min } else { Conjunction::Product },
            };
            let mut index = FiringIndex::new(&rb);
            // Random points, and every rule's corners.
            let mut points: Vec<[f64; 2]> = xs
                .iter()
                .map(|&(f, g)| [f * 3.0, -450.0 + g * 900.0])
                .collect();
            for r in &rb.rules {
                let (t, u) = (&r.antecedent[0], &r.antecedent[1]);
                points.extend([[t.a, u.d], [t.b, u.c], [t.c, u.b], [t.d, u.a]]);
            }
            for x in points {
                let (mut want, mut got) = ([7.0; 2], [7.0; 2]);
                let fired = rb.infer(&x, &mut want);
                prop_assert_eq!(index.infer(&rb, &x, &mut got), fired);
                prop_assert_eq!(want.map(f64::to_bits), got.map(f64::to_bits), "at {:?}", x);
            }
        }
    }
}
