//! The GA operators of section 3: linear fitness scaling, stochastic
//! remainder selection without replacement, one-point crossover, ±p
//! mutation. Each takes its random stream explicitly.

use rand::{Rng, RngExt};

use crate::genome::GenomeLayout;

/// Linear fitness scaling (Goldberg): `f' = α·f + β` with the average kept
/// (`avg f' = avg f`) and the best scaled to `multiple × avg`; when that
/// would make the worst negative, the worst is scaled to 0 instead. Equal
/// fitnesses stay equal. Writes the scaled values into `out`.
pub fn linear_scaling(raw: &[f64], multiple: f64, out: &mut Vec<f64>) {
    out.clear();
    if raw.is_empty() {
        return;
    }
    let n = raw.len() as f64;
    let avg = raw.iter().sum::<f64>() / n;
    let max = raw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = raw.iter().copied().fold(f64::INFINITY, f64::min);
    let (alpha, beta) = if max <= avg {
        (1.0, 0.0)
    } else if min > (multiple * avg - max) / (multiple - 1.0) {
        let d = max - avg;
        ((multiple - 1.0) * avg / d, avg * (max - multiple * avg) / d)
    } else {
        let d = avg - min;
        (avg / d, -min * avg / d)
    };
    out.extend(raw.iter().map(|&f| (alpha * f + beta).max(0.0)));
}

/// `rng.random_range(0..n)` for `1 ≤ n ≤ 2^32`, inlined: the same draws and
/// the same value as rand 0.10's single-sample method for `usize` (a
/// 32-bit draw widened-multiplied by `n`, and in the rare case its low
/// half lies in the biased zone, one more draw to carry). A proptest
/// compares it with `random_range`; the generic call costs several times
/// more in the selection loops, which draw a few times per individual.
#[inline]
pub fn index_below<R: Rng + ?Sized>(rng: &mut R, n: usize) -> usize {
    debug_assert!(n >= 1 && n as u64 <= 1 << 32);
    let range = n as u32; // 2^32 wraps to 0: the whole 32-bit range.
    if range == 0 {
        return rng.random::<u32>() as usize;
    }
    let m = u64::from(rng.random::<u32>()) * u64::from(range);
    let (mut hi, lo) = ((m >> 32) as u32, m as u32);
    if lo > range.wrapping_neg() {
        let carry = ((u64::from(rng.random::<u32>()) * u64::from(range)) >> 32) as u32;
        hi += u32::from(lo.checked_add(carry).is_none());
    }
    hi as usize
}

/// Stochastic remainder selection without replacement: individual `i` is
/// expected `e_i = n · f_i / Σf` times; it gets `⌊e_i⌋` copies, then the
/// remaining places go by Bernoulli trials with probability `frac(e_i)`,
/// each individual at most once (Goldberg's draw: a uniformly chosen
/// individual is accepted with probability `frac(e_i)`). With all fitnesses
/// zero the places are drawn uniformly. Holds its scratch, so a generation
/// allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct RemainderSelection {
    frac: Vec<f64>,
}

impl RemainderSelection {
    /// Writes `n` parent indices into `out` (cleared first).
    pub fn select<R: Rng + ?Sized>(
        &mut self,
        fitness: &[f64],
        n: usize,
        rng: &mut R,
        out: &mut Vec<usize>,
    ) {
        out.clear();
        if fitness.is_empty() || n == 0 {
            return;
        }
        let total: f64 = fitness.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            out.extend((0..n).map(|_| index_below(rng, fitness.len())));
            return;
        }
        let frac = &mut self.frac;
        frac.clear();
        for (i, &f) in fitness.iter().enumerate() {
            let e = f * n as f64 / total;
            let whole = e.floor();
            for _ in 0..(whole as usize).min(n - out.len()) {
                out.push(i);
            }
            frac.push(e - whole);
        }
        // Remainder places: draw an individual uniformly, accept it with
        // probability frac(e_i); each individual at most once. The fractions
        // left always sum to at least the places left, so this ends quickly.
        let mut left = frac.iter().filter(|&&f| f > 0.0).count();
        while out.len() < n {
            if left == 0 {
                // Rounding left places but no fractions: fill uniformly.
                out.push(index_below(rng, fitness.len()));
                continue;
            }
            let j = index_below(rng, frac.len());
            if frac[j] > 0.0 && rng.random::<f64>() < frac[j] {
                out.push(j);
                frac[j] = 0.0;
                left -= 1;
            }
        }
    }
}

/// [`RemainderSelection::select`] with a fresh scratch buffer.
pub fn stochastic_remainder<R: Rng + ?Sized>(
    fitness: &[f64],
    n: usize,
    rng: &mut R,
    out: &mut Vec<usize>,
) {
    RemainderSelection::default().select(fitness, n, rng, out);
}

/// One-point crossover: a cut point `k ∈ 1..len` is drawn and the tails
/// `a[k..]`, `b[k..]` are swapped. Genomes of fewer than two genes are left.
pub fn one_point_crossover<R: Rng + ?Sized>(a: &mut [u16], b: &mut [u16], rng: &mut R) {
    let len = a.len().min(b.len());
    if len < 2 {
        return;
    }
    let k = rng.random_range(1..len);
    a[k..len].swap_with_slice(&mut b[k..len]);
}

/// Mutation: each gene, with probability `p`, takes one of three equally
/// likely options: `+p_n`, `−p_n` (one grid step, clamped to the universe)
/// or unchanged. Drawn as one uniform `u` per gene: `u < p/3` steps up,
/// `p/3 ≤ u < 2p/3` steps down, otherwise the gene stays (the same
/// distribution, one draw instead of two).
///
/// `u` is rand's `random::<f64>()` of the stream: `(x >> 11) · 2^-53` for
/// one 64-bit draw `x`. The comparisons are made on the integer `x >> 11`
/// against thresholds computed once, which gives the same outcome for
/// every draw (a test compares it with the floating-point form) without a
/// conversion or an unpredictable branch per gene.
#[derive(Debug, Clone)]
pub struct Mutation {
    /// `x >> 11` below this steps up.
    up_below: u64,
    /// `x >> 11` in `up_below..down_below` steps down.
    down_below: u64,
    /// Largest index of each gene.
    max_index: Vec<u16>,
}

/// The smallest integer `k` with `k · 2^-53 ≥ t`: for an integer `k` in
/// `0..2^53`, `k · 2^-53 < t` exactly when `k < threshold(t)` (scaling by a
/// power of two is exact).
fn draw_threshold(t: f64) -> u64 {
    const ONE: f64 = (1u64 << 53) as f64;
    let s = t * ONE;
    if s.is_nan() || s <= 0.0 {
        0
    } else if s >= ONE {
        1 << 53
    } else {
        s.ceil() as u64
    }
}

impl Mutation {
    /// Mutation with per-gene probability `p` for genomes of `layout`.
    pub fn new(layout: &GenomeLayout, p: f64) -> Self {
        let third = p / 3.0;
        Self {
            up_below: draw_threshold(third),
            down_below: draw_threshold(2.0 * third),
            max_index: (0..layout.genes()).map(|g| layout.max_index(g)).collect(),
        }
    }

    /// Mutates a well-formed genome (every gene within its universe).
    pub fn apply<R: Rng + ?Sized>(&self, genes: &mut [u16], rng: &mut R) {
        for (gene, &max) in genes.iter_mut().zip(&self.max_index) {
            let k = rng.next_u64() >> 11;
            // Branch-free: the outcome is as random as the draw, so a
            // branch would be mispredicted a third of the time.
            let is_up = u16::from(k < self.up_below);
            let is_down = u16::from(k < self.down_below) ^ is_up;
            let g = *gene;
            *gene = g + (is_up & u16::from(g < max)) - (is_down & u16::from(g > 0));
        }
    }
}

/// [`Mutation::apply`] for a one-off call.
pub fn mutate<R: Rng + ?Sized>(genes: &mut [u16], layout: &GenomeLayout, p: f64, rng: &mut R) {
    Mutation::new(layout, p).apply(genes, rng);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fuzzy::Trapezoid;
    use crate::problem::{Role, Variable};
    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn rng() -> Xoshiro256PlusPlus {
        Xoshiro256PlusPlus::seed_from_u64(7)
    }

    fn variables() -> Vec<Variable> {
        let v = |upper: f64, role| Variable {
            name: "v".into(),
            role,
            lower: 0.0,
            upper,
            precision: 1.0,
            unit: String::new(),
        };
        vec![
            v(5.0, Role::Input),
            v(3.0, Role::Input),
            v(8.0, Role::Output),
        ]
    }

    fn layout() -> GenomeLayout {
        let vars = variables();
        GenomeLayout::new(&vars[..2], &vars[2..])
    }

    #[test]
    fn scaling_keeps_average_and_stretches_best() {
        let raw = [1.0, 2.0, 3.0, 4.0, 10.0];
        let mut s = Vec::new();
        linear_scaling(&raw, 2.0, &mut s);
        let avg = raw.iter().sum::<f64>() / 5.0;
        let savg = s.iter().sum::<f64>() / 5.0;
        assert!((avg - savg).abs() < 1e-9);
        // The best would be stretched past 2 x avg unless the worst is clamped to 0.
        assert!(s.iter().all(|&v| v >= 0.0));
        assert!(s.windows(2).all(|w| w[0] <= w[1]));
    }

    #[test]
    fn scaling_hits_the_multiple_when_possible() {
        let raw = [4.0, 5.0, 6.0];
        let mut s = Vec::new();
        linear_scaling(&raw, 2.0, &mut s);
        assert!((s[2] - 10.0).abs() < 1e-9, "{s:?}");
        assert!((s.iter().sum::<f64>() - 15.0).abs() < 1e-9);
        linear_scaling(&[3.0, 3.0], 2.0, &mut s);
        assert_eq!(s, vec![3.0, 3.0]);
    }

    #[test]
    fn remainder_gives_the_integer_parts_deterministically() {
        // Expected counts 2, 1, 1 out of 4: all integer, no random part.
        let mut out = Vec::new();
        stochastic_remainder(&[2.0, 1.0, 1.0], 4, &mut rng(), &mut out);
        assert_eq!(out, vec![0, 0, 1, 2]);
        stochastic_remainder(&[0.0, 0.0], 3, &mut rng(), &mut out);
        assert_eq!(out.len(), 3);
    }

    #[test]
    fn remainder_fractional_parts_are_without_replacement() {
        // Expected 0.5 each: every pick is a fractional pick, so no repeats.
        let f = vec![1.0; 8];
        let mut out = Vec::new();
        let mut r = rng();
        for _ in 0..100 {
            stochastic_remainder(&f, 4, &mut r, &mut out);
            let mut sorted = out.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), 4);
        }
    }

    #[test]
    fn remainder_selection_frequency_follows_fitness() {
        let f = [1.0, 3.0];
        let mut counts = [0usize; 2];
        let mut out = Vec::new();
        let mut r = rng();
        for _ in 0..2000 {
            stochastic_remainder(&f, 3, &mut r, &mut out);
            for &i in &out {
                counts[i] += 1;
            }
        }
        // Expected 0.75 and 2.25 per draw of 3.
        let share = counts[1] as f64 / (counts[0] + counts[1]) as f64;
        assert!((share - 0.75).abs() < 0.02, "{share}");
    }

    #[test]
    fn crossover_swaps_tails() {
        let mut a = vec![0u16; 6];
        let mut b = vec![1u16; 6];
        one_point_crossover(&mut a, &mut b, &mut rng());
        let k = a.iter().position(|&x| x == 1).unwrap();
        assert!(k >= 1);
        assert!(a[..k].iter().all(|&x| x == 0) && a[k..].iter().all(|&x| x == 1));
        assert!(b[..k].iter().all(|&x| x == 1) && b[k..].iter().all(|&x| x == 0));
    }

    #[test]
    fn mutation_moves_genes_by_at_most_one_step_with_equal_odds() {
        let l = layout();
        let mut r = rng();
        let mut moves = [0usize; 3];
        for _ in 0..3000 {
            let before = vec![2u16, 2, 1, 1, 4, 4];
            let mut g = before.clone();
            // p = 1: every gene is mutated, so each option has probability 1/3.
            mutate(&mut g, &l, 1.0, &mut r);
            for (x, y) in before.iter().zip(&g) {
                let d = i32::from(*y) - i32::from(*x);
                assert!(d.abs() <= 1);
                moves[(d + 1) as usize] += 1;
            }
        }
        for m in moves {
            assert!((m as f64 / 18000.0 - 1.0 / 3.0).abs() < 0.02, "{moves:?}");
        }
    }

    /// The mutation as first written: one `random::<f64>()` per gene.
    fn mutate_by_float<R: Rng + ?Sized>(
        genes: &mut [u16],
        layout: &GenomeLayout,
        p: f64,
        rng: &mut R,
    ) {
        let third = p / 3.0;
        for (g, gene) in genes.iter_mut().enumerate() {
            let u: f64 = rng.random();
            if u < third {
                *gene = (*gene + 1).min(layout.max_index(g));
            } else if u < 2.0 * third {
                *gene = gene.saturating_sub(1);
            }
        }
    }

    #[test]
    fn integer_thresholds_split_the_draws_as_the_float_comparison() {
        const ONE: f64 = (1u64 << 53) as f64;
        for t in [
            0.0,
            1e-300,
            0.4 / 3.0,
            0.8 / 3.0,
            0.5,
            1.0 / 3.0,
            2.0 / 3.0,
            1.0,
            2.0,
        ] {
            let k = draw_threshold(t);
            // k is the first integer whose float is not below t.
            if k > 0 {
                assert!(((k - 1) as f64 / ONE) < t, "{t}");
            }
            if k < 1 << 53 {
                assert!((k as f64 / ONE) >= t, "{t}");
            }
        }
    }

    proptest! {
        #[test]
        fn index_below_draws_as_random_range(
            seed in any::<u64>(),
            n in prop_oneof![1usize..1000, (u32::MAX as usize - 1000)..=(1usize << 32)],
        ) {
            let mut a = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut b = a.clone();
            for _ in 0..50 {
                let x = index_below(&mut a, n);
                let y = if n == 1 << 32 {
                    b.random_range(0..=u32::MAX as usize)
                } else {
                    b.random_range(0..n)
                };
                prop_assert_eq!(x, y);
                prop_assert!(x < n);
            }
            prop_assert_eq!(a.next_u64(), b.next_u64(), "the streams stay in step");
        }

        #[test]
        fn mutation_draws_and_moves_as_the_float_form(
            seed in any::<u64>(),
            p in 0.0f64..=1.0,
            genes in proptest::collection::vec(0u16..4, 6),
        ) {
            let l = layout();
            let mut genes = genes;
            l.repair(&mut genes);
            let (mut a, mut b) = (genes.clone(), genes);
            let mut ra = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut rb = ra.clone();
            let m = Mutation::new(&l, p);
            for _ in 0..20 {
                m.apply(&mut a, &mut ra);
                mutate_by_float(&mut b, &l, p, &mut rb);
                prop_assert_eq!(&a, &b);
            }
            prop_assert_eq!(ra.next_u64(), rb.next_u64(), "the streams stay in step");
        }

        #[test]
        fn operators_then_repair_keep_terms_ordered_and_on_grid(
            seed in any::<u64>(),
            a in proptest::collection::vec(0u16..4, 6),
            b in proptest::collection::vec(0u16..4, 6),
        ) {
            let l = layout();
            let mut r = Xoshiro256PlusPlus::seed_from_u64(seed);
            let (mut a, mut b) = (a, b);
            l.repair(&mut a);
            l.repair(&mut b);
            one_point_crossover(&mut a, &mut b, &mut r);
            mutate(&mut a, &l, 0.4, &mut r);
            mutate(&mut b, &l, 0.4, &mut r);
            l.repair(&mut a);
            l.repair(&mut b);
            prop_assert!(l.is_valid(&a) && l.is_valid(&b));
            // Decoded terms are ordered trapezoids inside their universes.
            let vars = variables();
            for g in [&a, &b] {
                for (j, v) in vars.iter().enumerate() {
                    let t = Trapezoid::from_grid(v, g[2 * j], g[2 * j + 1]);
                    prop_assert!(v.lower <= t.a && t.a <= t.b && t.b <= t.c && t.c <= t.d && t.d <= v.upper);
                }
            }
        }
    }
}
