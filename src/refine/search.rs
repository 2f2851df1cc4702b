//! The refine GA on one island: initial population, and one generation
//! (elitism, binary tournaments, uniform crossover, per-gene mutation,
//! the rule cap). Each call draws from the stream it is given, so a
//! generation is a pure function of (seed, generation, island, population).

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::refine::decode::{BaseRules, RefineGenome};
use crate::refine::objectives::CostScales;

pub use crate::refine::objectives::Individual;

/// The GA's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchParams {
    /// Individuals per island.
    pub population: usize,
    /// Probability that a child is a uniform crossover of its parents
    /// (else a copy of the first).
    pub crossover_probability: f64,
    /// Expected number of genes a mutation changes per child.
    pub mutated_genes: f64,
    /// Largest widening the genome itself holds (the repair may go farther).
    pub max_widen: u8,
    /// Most rules a rule base may keep.
    pub max_rules: usize,
    /// Best individuals copied unchanged into the next generation.
    pub elitism: usize,
    /// Output tuning: each kept rule's crisp values may move this many
    /// grid steps either way (0: consequents stay as learned).
    pub output_shift_steps: u8,
}

fn uniform<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    rng.random::<f64>()
}

/// The initial genomes of an island: each keeps the `m` rules with the
/// largest FF (`m` drawn from `max_rules / 4 ..= max_rules`) with feet
/// widened by 0 or 1, then a few random changes; island 0's first genome
/// is exactly the top `max_rules` rules by FF, unwidened.
pub fn initial_genomes<R: Rng + ?Sized>(
    base: &BaseRules,
    params: &SearchParams,
    island: u32,
    rng: &mut R,
) -> Vec<RefineGenome> {
    let n = base.len();
    let mut by_ff: Vec<usize> = (0..n).collect();
    by_ff.sort_by(|&a, &b| base.ff[b].cmp(&base.ff[a]).then(a.cmp(&b)));
    let max = params.max_rules.min(n);
    (0..params.population)
        .map(|i| {
            let mut sel = vec![0u8; n];
            if island == 0 && i == 0 {
                for &r in &by_ff[..max] {
                    sel[r] = 1;
                }
                return base.genome(&sel);
            }
            let m = rng.random_range((max / 4).max(1)..=max);
            for &r in &by_ff[..m] {
                sel[r] = 1 + u8::from(rng.random_bool(0.5));
            }
            let mut g = base.genome(&sel);
            mutate(&mut g, n, params, rng);
            base.cap(&mut g, params.max_rules);
            g
        })
        .collect()
}

/// Changes each selection gene (the first `n_select`) with probability
/// `mutated_genes / n_select`: a dropped rule comes back with a random
/// widening, a kept one is dropped (one time in three) or widened or
/// narrowed by one step. Each output gene after them changes with
/// probability `mutated_genes / (their number)`, by one step either way.
pub fn mutate<R: Rng + ?Sized>(
    genome: &mut [u8],
    n_select: usize,
    params: &SearchParams,
    rng: &mut R,
) {
    let n_select = n_select.min(genome.len());
    let (select, shifts) = genome.split_at_mut(n_select);
    let p = (params.mutated_genes / select.len().max(1) as f64).min(1.0);
    let top = params.max_widen + 1;
    for g in select.iter_mut() {
        if uniform(rng) >= p {
            continue;
        }
        *g = if *g == 0 {
            rng.random_range(1..=top)
        } else {
            match rng.random_range(0..3) {
                0 => 0,
                1 => (*g + 1).min(top),
                _ => (*g - 1).max(1),
            }
        };
    }
    let p = (params.mutated_genes / shifts.len().max(1) as f64).min(1.0);
    let top = 2 * params.output_shift_steps;
    for g in shifts.iter_mut() {
        if uniform(rng) < p {
            *g = if rng.random_bool(0.5) {
                (*g + 1).min(top)
            } else {
                g.saturating_sub(1)
            };
        }
    }
}

/// The index of the winner of a binary tournament; `better(b, a)`: `b`
/// wins against `a`.
fn tournament<R: Rng + ?Sized>(
    n: usize,
    better: &dyn Fn(usize, usize) -> bool,
    rng: &mut R,
) -> usize {
    let a = rng.random_range(0..n);
    let b = rng.random_range(0..n);
    if better(b, a) { b } else { a }
}

/// How a population is ordered, best first, and who wins a tournament.
#[derive(Debug, Clone)]
pub struct Ranking {
    /// The population's indices, best first.
    pub order: Vec<usize>,
    /// Each individual's place in `order`, for [`Selection::Pareto`];
    /// empty for [`Selection::Ranked`] (its tournaments compare
    /// objectives).
    place: Vec<usize>,
}

impl Ranking {
    /// The ranking of `pop` under `selection`.
    pub fn of(pop: &[Individual], selection: Selection, scales: &CostScales) -> Self {
        match selection {
            Selection::Ranked => Self {
                order: ranked(pop),
                place: Vec::new(),
            },
            Selection::Pareto => {
                let order = crate::refine::pareto::order(pop, scales);
                let mut place = vec![0; pop.len()];
                for (p, &i) in order.iter().enumerate() {
                    place[i] = p;
                }
                Self { order, place }
            }
        }
    }

    /// Whether individual `b` wins a tournament against `a`.
    fn better(&self, pop: &[Individual], b: usize, a: usize) -> bool {
        if self.place.is_empty() {
            pop[b].objectives.beats(&pop[a].objectives)
        } else {
            self.place[b] < self.place[a]
        }
    }
}

/// How the refine GA selects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Selection {
    /// One order (completed runs, collisions, cost, rules), `elitism`
    /// best kept, the rest children.
    #[value(
        help = "one order: completed runs, collisions, cost, rules; the best on the suite is written"
    )]
    Ranked,
    /// NSGA-II ([`crate::refine::pareto`]): parents and as many children
    /// ranked together by non-domination (fewer failed runs first) and
    /// crowding, the better half kept.
    #[value(help = "NSGA-II; the front's best on the validation suite is written")]
    Pareto,
}

/// Ranks a population, best first (ties keep their order).
pub fn ranked(pop: &[Individual]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..pop.len()).collect();
    order.sort_by(|&a, &b| pop[a].objectives.rank(&pop[b].objectives).then(a.cmp(&b)));
    order
}

/// The next generation's genomes: the `elitism` best of `ranking`
/// unchanged (and not re-evaluated: they come back as `Ok`), the rest
/// children of tournament winners to evaluate (`Err`).
pub fn next_genomes<R: Rng + ?Sized>(
    base: &BaseRules,
    pop: &[Individual],
    ranking: &Ranking,
    elitism: usize,
    params: &SearchParams,
    rng: &mut R,
) -> Vec<Result<Individual, RefineGenome>> {
    let mut out: Vec<Result<Individual, RefineGenome>> = ranking
        .order
        .iter()
        .take(elitism.min(pop.len()))
        .map(|&i| Ok(pop[i].clone()))
        .collect();
    let better = |b: usize, a: usize| ranking.better(pop, b, a);
    while out.len() < params.population {
        let (a, b) = (
            tournament(pop.len(), &better, rng),
            tournament(pop.len(), &better, rng),
        );
        let mut child = pop[a].genome.clone();
        if uniform(rng) < params.crossover_probability {
            for (c, &o) in child.iter_mut().zip(&pop[b].genome) {
                if rng.random_bool(0.5) {
                    *c = o;
                }
            }
        }
        mutate(&mut child, base.len(), params, rng);
        base.cap(&mut child, params.max_rules);
        out.push(Err(child));
    }
    out
}

/// Replaces the worst individuals of `pop` (by `order`, best first) by
/// `immigrants` (best first in, worst first out).
pub fn immigrate(pop: &mut [Individual], order: &[usize], immigrants: &[Individual]) {
    for (slot, m) in order.iter().rev().zip(immigrants) {
        pop[*slot] = m.clone();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::refine::objectives::Objectives;

    fn ind(genome: Vec<u8>, completed: u32, cost: f64) -> Individual {
        Individual {
            genome,
            objectives: Objectives {
                completed,
                runs: 4,
                runs_driven: 4,
                collisions: 0,
                rd_error_cm: 0.0,
                velocity_cm_s: 0.0,
                velocity_change_cm_s: 0.0,
                progress_of_failed: 0.0,
                no_rule_steps: 0,
                rules: 1,
                cost,
            },
        }
    }

    #[test]
    fn immigrants_replace_the_worst() {
        let mut pop = vec![
            ind(vec![1], 3, 1.0),
            ind(vec![2], 1, 1.0),
            ind(vec![3], 2, 1.0),
        ];
        let order = ranked(&pop);
        immigrate(&mut pop, &order, &[ind(vec![9], 4, 0.0)]);
        assert_eq!(
            pop.iter().map(|i| i.genome[0]).collect::<Vec<_>>(),
            [1, 9, 3]
        );
        assert_eq!(ranked(&pop), [1, 0, 2]);
    }

    #[test]
    fn mutation_keeps_genes_in_range() {
        let params = SearchParams {
            population: 4,
            crossover_probability: 0.9,
            mutated_genes: 50.0,
            max_widen: 3,
            max_rules: 100,
            elitism: 1,
            output_shift_steps: 2,
        };
        let mut rng = crate::seed::stream(1, 2, 3);
        let mut g = vec![0u8; 100];
        g.extend(vec![2u8; 200]);
        for _ in 0..20 {
            mutate(&mut g, 100, &params, &mut rng);
            assert!(g.iter().all(|&x| x <= 4));
        }
        assert!(g[..100].iter().any(|&x| x > 0));
        assert!(g[100..].iter().any(|&x| x != 2));
    }
}
