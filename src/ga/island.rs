//! One island: a population evolving the next rule (paper, section 3,
//! step 1), with its own random stream.
//!
//! Generation 0 is the initial population (evaluated, bad rules eliminated,
//! scaled). Each later generation: elites are kept, the other places are
//! filled by stochastic remainder selection, shuffled into pairs, crossed
//! with probability `crossover_probability`, mutated, repaired, evaluated;
//! bad rules are replaced by copies of the best rules; fitness is scaled.

use rand::RngExt;
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::fitness::{Evaluator, Fitness, RoundView};
use crate::ga::operators::{
    Mutation, RemainderSelection, index_below, linear_scaling, one_point_crossover,
};
use crate::ga::params::GaConfig;
use crate::genome::ScoredRule;

/// A random stream for `island` in `round`, derived from the run's seed
/// alone: the same triple always gives the same stream, whatever ran
/// before (so a round can be re-run anywhere, and a run resumed).
pub fn island_rng(seed: u64, round: u32, island: u32) -> Xoshiro256PlusPlus {
    crate::seed::stream(seed, round, island)
}

/// Scratch of [`rank_population`].
#[derive(Debug, Default)]
struct RankScratch {
    keys: Vec<u32>,
    swap: Vec<usize>,
}

/// Writes the individuals from best to worst into `order`: valid first,
/// then FF descending, then index ascending. A stable LSD radix sort (8
/// bits a pass) of `max FF − FF` (invalid: `max FF + 1`) over the indices
/// in increasing order, so equal keys keep the index order; one or two
/// passes for the paper's grid, instead of a comparison sort. (An invalid
/// rule's FF is 0, so invalid rules rank among themselves by index, as
/// the comparison sort of (invalid, FF, index) had them.)
fn rank_population(fit: &[Fitness], order: &mut Vec<usize>, s: &mut RankScratch) {
    let max_ff = fit
        .iter()
        .filter(|f| f.valid)
        .map(|f| f.ff)
        .max()
        .unwrap_or(0);
    s.keys.clear();
    s.keys.extend(fit.iter().map(|f| {
        if f.valid {
            max_ff - f.ff
        } else {
            max_ff.saturating_add(1)
        }
    }));
    let top = max_ff.saturating_add(1);
    order.clear();
    order.extend(0..fit.len());
    let mut shift = 0u32;
    while shift < 32 && (top >> shift) != 0 {
        let mut count = [0u32; 257];
        for &i in order.iter() {
            count[((s.keys[i] >> shift) & 0xFF) as usize + 1] += 1;
        }
        for d in 1..257 {
            count[d] += count[d - 1];
        }
        s.swap.clear();
        s.swap.resize(order.len(), 0);
        for &i in order.iter() {
            let d = ((s.keys[i] >> shift) & 0xFF) as usize;
            s.swap[count[d] as usize] = i;
            count[d] += 1;
        }
        std::mem::swap(order, &mut s.swap);
        shift += 8;
    }
}

/// One island's population for one round.
#[derive(Debug)]
pub struct Island<'a> {
    eval: &'a Evaluator,
    view: &'a RoundView,
    params: &'a GaConfig,
    rng: Xoshiro256PlusPlus,
    genes: Vec<u16>,
    fit: Vec<Fitness>,
    scaled: Vec<f64>,
    generation: u32,
    evaluations: u64,
    mutation: Mutation,
    selection: RemainderSelection,
    // Scratch buffers reused across generations, so a generation
    // allocates nothing.
    next: Vec<u16>,
    parents: Vec<usize>,
    order: Vec<usize>,
    ranks: RankScratch,
    raw: Vec<f64>,
    elite_fit: Vec<Fitness>,
    parent_fit: Vec<Fitness>,
}

impl<'a> Island<'a> {
    /// Generation 0: `population` rules, each covering one randomly chosen
    /// uncovered example with that example's best action (b = c at the
    /// example's grid indices), evaluated, eliminated and scaled.
    pub fn new(
        eval: &'a Evaluator,
        view: &'a RoundView,
        params: &'a GaConfig,
        rng: Xoshiro256PlusPlus,
    ) -> Self {
        let g = eval.layout().genes();
        let n = params.population;
        let mut island = Self {
            eval,
            view,
            params,
            rng,
            genes: Vec::with_capacity(n * g),
            fit: vec![Fitness::default(); n],
            scaled: Vec::with_capacity(n),
            generation: 0,
            evaluations: 0,
            mutation: Mutation::new(eval.layout(), params.mutation_probability),
            selection: RemainderSelection::default(),
            next: Vec::with_capacity(n * g),
            parents: Vec::with_capacity(n),
            order: Vec::with_capacity(n),
            ranks: RankScratch::default(),
            raw: Vec::with_capacity(n),
            elite_fit: Vec::with_capacity(n),
            parent_fit: Vec::with_capacity(n),
        };
        for _ in 0..n {
            let seed = island.random_seed_genome();
            island.genes.extend_from_slice(&seed);
        }
        for i in 0..n {
            island.fit[i] = island.evaluate(i);
        }
        island.eliminate_and_refill();
        island.scale();
        island
    }

    fn random_seed_genome(&mut self) -> Vec<u16> {
        let unc = self.view.uncovered();
        let l = if unc.is_empty() {
            self.rng.random_range(0..self.eval.examples().len())
        } else {
            unc[self.rng.random_range(0..unc.len())] as usize
        };
        self.eval.seed_genome(l)
    }

    fn genome(&self, i: usize) -> &[u16] {
        let g = self.eval.layout().genes();
        &self.genes[i * g..(i + 1) * g]
    }

    fn evaluate(&mut self, i: usize) -> Fitness {
        self.evaluations += 1;
        let g = self.eval.layout().genes();
        self.eval
            .fitness(self.view, &self.genes[i * g..(i + 1) * g])
    }

    /// The current population's genomes.
    pub fn genomes(&self) -> impl Iterator<Item = &[u16]> {
        self.genes.chunks_exact(self.eval.layout().genes())
    }

    /// Completed generations (0 after initialisation).
    pub fn generation(&self) -> u32 {
        self.generation
    }

    /// Rule evaluations so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// Puts the individuals from best to worst into `self.order`: valid
    /// first, then FF descending, then index ascending.
    fn rank(&mut self) {
        rank_population(&self.fit, &mut self.order, &mut self.ranks);
    }

    /// The individuals from best to worst (see [`Self::rank`]).
    fn ranking(&mut self) -> Vec<usize> {
        self.rank();
        self.order.clone()
    }

    /// Step (c)/(iv): every rule that fires on an example rejecting its
    /// action is replaced by a copy of the best valid rules, in rank order.
    /// With no valid rule left, replacements are fresh seed rules.
    fn eliminate_and_refill(&mut self) {
        let n_valid = self.fit.iter().filter(|f| f.valid).count();
        if n_valid == self.fit.len() {
            return;
        }
        // The valid rules lead the ranking.
        self.rank();
        let g = self.eval.layout().genes();
        let mut r = 0usize;
        for i in 0..self.fit.len() {
            if self.fit[i].valid {
                continue;
            }
            if n_valid == 0 {
                let seed = self.random_seed_genome();
                self.genes[i * g..(i + 1) * g].copy_from_slice(&seed);
                self.fit[i] = self.evaluate(i);
            } else {
                let src = self.order[r % n_valid];
                r += 1;
                self.genes.copy_within(src * g..(src + 1) * g, i * g);
                self.fit[i] = self.fit[src];
            }
        }
    }

    fn scale(&mut self) {
        self.raw.clear();
        self.raw.extend(self.fit.iter().map(|f| f64::from(f.ff)));
        linear_scaling(&self.raw, self.params.scaling_multiple, &mut self.scaled);
    }

    /// Runs one generation.
    pub fn step(&mut self) {
        let g = self.eval.layout().genes();
        let n = self.params.population;
        let elites = self.params.elitism.min(n);
        self.rank();

        self.next.clear();
        self.elite_fit.clear();
        for &e in &self.order[..elites] {
            self.next.extend_from_slice(&self.genes[e * g..(e + 1) * g]);
            self.elite_fit.push(self.fit[e]);
        }
        let mut parents = std::mem::take(&mut self.parents);
        self.selection
            .select(&self.scaled, n - elites, &mut self.rng, &mut parents);
        // Shuffle the mating pool (Fisher–Yates) so copies are not paired together.
        for i in (1..parents.len()).rev() {
            let j = index_below(&mut self.rng, i + 1);
            parents.swap(i, j);
        }
        for &p in &parents {
            self.next.extend_from_slice(&self.genes[p * g..(p + 1) * g]);
        }
        self.parents = parents;

        let layout = self.eval.layout();
        let offspring = &mut self.next[elites * g..];
        let mut pairs = offspring.chunks_exact_mut(2 * g);
        for pair in &mut pairs {
            if self.rng.random_bool(self.params.crossover_probability) {
                let (a, b) = pair.split_at_mut(g);
                one_point_crossover(a, b, &mut self.rng);
            }
        }
        for child in offspring.chunks_exact_mut(g) {
            self.mutation.apply(child, &mut self.rng);
            layout.repair(child);
        }

        std::mem::swap(&mut self.genes, &mut self.next);
        // A child that crossover and mutation left as its parent was keeps
        // the parent's fitness (a fitness depends on the genome alone).
        self.parent_fit.clear();
        self.parent_fit.extend_from_slice(&self.fit);
        self.fit[..elites].copy_from_slice(&self.elite_fit);
        for i in elites..n {
            let p = self.parents[i - elites];
            let child = &self.genes[i * g..(i + 1) * g];
            self.fit[i] = if child == &self.next[p * g..(p + 1) * g] {
                self.parent_fit[p]
            } else {
                self.evaluate(i)
            };
        }
        self.eliminate_and_refill();
        self.scale();
        self.generation += 1;
    }

    /// The best `n` rules, to send to the neighbour island.
    pub fn emigrants(&mut self, n: usize) -> Vec<Vec<u16>> {
        let ranking = self.ranking();
        ranking
            .iter()
            .take(n)
            .map(|&i| self.genome(i).to_vec())
            .collect()
    }

    /// Replaces the worst rules by `migrants` (well-formed genomes), which
    /// are evaluated here; then eliminates and rescales.
    pub fn immigrate(&mut self, migrants: &[Vec<u16>]) {
        let g = self.eval.layout().genes();
        let ranking = self.ranking();
        let layout = self.eval.layout();
        let fitting: Vec<&Vec<u16>> = migrants.iter().filter(|m| layout.is_valid(m)).collect();
        for (&slot, m) in ranking.iter().rev().zip(fitting) {
            self.genes[slot * g..(slot + 1) * g].copy_from_slice(m);
            self.fit[slot] = self.evaluate(slot);
        }
        self.eliminate_and_refill();
        self.scale();
    }

    /// The rule to commit: highest FF, then highest ASF, then the smallest
    /// genome. ASF is computed once per distinct genome of top FF.
    pub fn best(&mut self) -> ScoredRule {
        let top = self
            .fit
            .iter()
            .filter(|f| f.valid)
            .map(|f| f.ff)
            .max()
            .unwrap_or(0);
        let mut tops: Vec<Vec<u16>> = (0..self.fit.len())
            .filter(|&i| self.fit[i].valid && self.fit[i].ff == top)
            .map(|i| self.genome(i).to_vec())
            .collect();
        tops.sort();
        tops.dedup();
        let mut best: Option<ScoredRule> = None;
        for genes in tops {
            self.evaluations += 1;
            let asf = self.eval.asf(&genes);
            let c = ScoredRule {
                genes,
                ff: top,
                asf,
            };
            if best.as_ref().is_none_or(|b| c.beats(b)) {
                best = Some(c);
            }
        }
        best.unwrap_or_else(|| ScoredRule {
            genes: self.genome(0).to_vec(),
            ff: 0,
            asf: 0.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::coverage::CoverageMask;
    use crate::fitness::EvaluatorKind;
    use crate::fitness::tests::small_config;

    /// The small wall-following grid (840 examples) at δ = 0.5, with a
    /// population of 40 so a test runs in milliseconds.
    fn setup() -> (Config, Evaluator) {
        let mut c = small_config();
        c.ga.population = 40;
        c.ga.elitism = 1;
        let eval = Evaluator::build(c.problem(), c.delta, EvaluatorKind::Grid).unwrap();
        (c, eval)
    }

    fn best_ff(isl: &Island<'_>) -> u32 {
        isl.fit
            .iter()
            .filter(|f| f.valid)
            .map(|f| f.ff)
            .max()
            .unwrap()
    }

    /// Every cached fitness is the evaluator's answer for its genome, and
    /// every individual is valid (elimination and refill left no bad rule).
    fn assert_consistent_and_valid(isl: &Island<'_>) {
        for (i, g) in isl.genomes().enumerate() {
            assert!(isl.eval.layout().is_valid(g));
            let f = isl.eval.fitness(isl.view, g);
            assert_eq!(isl.fit[i], f, "individual {i}: cached fitness is stale");
            assert!(f.valid, "individual {i} is an invalid rule");
        }
    }

    #[test]
    fn no_invalid_rule_survives_and_elitism_keeps_the_best_ff() {
        let (c, eval) = setup();
        let view = eval.view(&CoverageMask::new(eval.examples().len()));
        let mut isl = Island::new(&eval, &view, &c.ga, island_rng(c.seed, 0, 0));
        assert_consistent_and_valid(&isl);
        let mut best = best_ff(&isl);
        for _ in 0..c.ga.generations {
            let first = isl.ranking()[0];
            let champion = isl.genome(first).to_vec();
            isl.step();
            assert_consistent_and_valid(&isl);
            // The elite is copied unchanged into the next generation.
            assert!(isl.genomes().any(|g| g == champion.as_slice()));
            let now = best_ff(&isl);
            assert!(now >= best, "best FF fell from {best} to {now}");
            best = now;
        }
        assert_eq!(isl.generation(), c.ga.generations);
        // The GA does better than the one-example rules it starts from.
        assert!(best > 1, "best FF {best}");
    }

    #[test]
    fn without_elitism_the_population_still_holds_only_valid_rules() {
        let (mut c, eval) = setup();
        c.ga.elitism = 0;
        let view = eval.view(&CoverageMask::new(eval.examples().len()));
        let mut isl = Island::new(&eval, &view, &c.ga, island_rng(c.seed, 3, 1));
        for _ in 0..10 {
            isl.step();
            assert_consistent_and_valid(&isl);
        }
    }

    #[test]
    fn immigrants_replace_the_worst_ranked_rules() {
        let (c, eval) = setup();
        let view = eval.view(&CoverageMask::new(eval.examples().len()));
        let mut isl = Island::new(&eval, &view, &c.ga, island_rng(c.seed, 0, 0));
        for _ in 0..5 {
            isl.step();
        }
        // Migrants from another island's stream, all valid rules.
        let mut other = Island::new(&eval, &view, &c.ga, island_rng(c.seed, 0, 1));
        for _ in 0..5 {
            other.step();
        }
        let migrants = other.emigrants(3);
        assert_eq!(migrants.len(), 3);
        let ranking = isl.ranking();
        let worst: Vec<usize> = ranking.iter().rev().take(3).copied().collect();
        let kept: Vec<Vec<u16>> = ranking[..ranking.len() - 3]
            .iter()
            .map(|&i| isl.genome(i).to_vec())
            .collect();
        isl.immigrate(&migrants);
        for (slot, m) in worst.iter().zip(&migrants) {
            assert_eq!(isl.genome(*slot), m.as_slice(), "slot {slot}");
        }
        // Everyone else is where it was.
        for (&i, g) in ranking[..ranking.len() - 3].iter().zip(&kept) {
            assert_eq!(isl.genome(i), g.as_slice());
        }
        assert_consistent_and_valid(&isl);
    }

    #[test]
    fn malformed_immigrants_are_ignored() {
        let (c, eval) = setup();
        let view = eval.view(&CoverageMask::new(eval.examples().len()));
        let mut isl = Island::new(&eval, &view, &c.ga, island_rng(c.seed, 0, 0));
        let before: Vec<Vec<u16>> = isl.genomes().map(<[u16]>::to_vec).collect();
        let genes = eval.layout().genes();
        isl.immigrate(&[vec![0; genes + 1], vec![u16::MAX; genes]]);
        let after: Vec<Vec<u16>> = isl.genomes().map(<[u16]>::to_vec).collect();
        assert_eq!(before, after);
    }

    proptest::proptest! {
        #[test]
        fn the_radix_ranking_is_the_sort_by_validity_ff_and_index(
            fit in proptest::collection::vec((proptest::bool::ANY, 0u32..70_000), 0..400),
        ) {
            let fit: Vec<Fitness> = fit
                .into_iter()
                .map(|(valid, ff)| Fitness { valid, ff: if valid { ff } else { 0 } })
                .collect();
            let mut expected: Vec<usize> = (0..fit.len()).collect();
            expected.sort_by_key(|&i| (!fit[i].valid, std::cmp::Reverse(fit[i].ff), i));
            let mut order = Vec::new();
            rank_population(&fit, &mut order, &mut RankScratch::default());
            proptest::prop_assert_eq!(order, expected);
        }
    }

    #[test]
    fn ranking_puts_valid_first_then_higher_ff_then_lower_index() {
        let (c, eval) = setup();
        let view = eval.view(&CoverageMask::new(eval.examples().len()));
        let mut isl = Island::new(&eval, &view, &c.ga, island_rng(c.seed, 0, 0));
        let f = |valid, ff| Fitness { valid, ff };
        let n = isl.fit.len();
        for i in 0..n {
            isl.fit[i] = f(true, 1);
        }
        isl.fit[0] = f(false, 0);
        isl.fit[1] = f(true, 5);
        isl.fit[2] = f(true, 9);
        isl.fit[3] = f(true, 5);
        let r = isl.ranking();
        assert_eq!(&r[..4], &[2, 1, 3, 4]);
        assert_eq!(r[n - 1], 0, "the invalid rule ranks last");
        let expected = vec![isl.genome(2).to_vec(), isl.genome(1).to_vec()];
        assert_eq!(isl.emigrants(2), expected);
    }

    #[test]
    fn best_breaks_ff_ties_by_asf_then_by_the_smaller_genome() {
        let a = ScoredRule {
            genes: vec![1, 2],
            ff: 7,
            asf: 0.5,
        };
        let more_asf = ScoredRule {
            genes: vec![9, 9],
            asf: 0.6,
            ..a.clone()
        };
        let smaller = ScoredRule {
            genes: vec![0, 9],
            ..a.clone()
        };
        let more_ff = ScoredRule {
            genes: vec![9, 9],
            ff: 8,
            asf: 0.0,
        };
        assert!(more_asf.beats(&a) && !a.beats(&more_asf));
        assert!(smaller.beats(&a) && !a.beats(&smaller));
        assert!(more_ff.beats(&more_asf));
        assert!(!a.beats(&a), "a rule does not beat itself");

        // On a real island: the committed rule has the top FF, and no
        // other top-FF genome beats it.
        let (c, eval) = setup();
        let view = eval.view(&CoverageMask::new(eval.examples().len()));
        let mut isl = Island::new(&eval, &view, &c.ga, island_rng(c.seed, 0, 0));
        for _ in 0..10 {
            isl.step();
        }
        let best = isl.best();
        assert_eq!(best.ff, best_ff(&isl));
        assert_eq!(best.asf, eval.asf(&best.genes));
        let rivals: Vec<Vec<u16>> = isl
            .genomes()
            .zip(&isl.fit)
            .filter(|(_, f)| f.valid && f.ff == best.ff)
            .map(|(g, _)| g.to_vec())
            .collect();
        for g in rivals {
            let rival = ScoredRule {
                asf: eval.asf(&g),
                genes: g,
                ff: best.ff,
            };
            assert!(!rival.beats(&best), "{rival:?} beats {best:?}");
        }
    }

    #[test]
    fn the_same_stream_gives_the_same_population() {
        let (c, eval) = setup();
        let view = eval.view(&CoverageMask::new(eval.examples().len()));
        let run = |island| {
            let mut isl = Island::new(&eval, &view, &c.ga, island_rng(c.seed, 2, island));
            for _ in 0..5 {
                isl.step();
            }
            isl.genomes().map(<[u16]>::to_vec).collect::<Vec<_>>()
        };
        assert_eq!(run(0), run(0));
        assert_ne!(run(0), run(1));
    }
}
