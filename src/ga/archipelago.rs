//! Several islands evolving the same round in lockstep.
//!
//! Islands advance generation by generation; after every
//! `migration_interval` generations (never after the last) each island's
//! best `migrants` go to its ring neighbour `(k + 1) mod K`, which replaces
//! its worst. Because exchanges happen only at these fixed boundaries and
//! each island's stream depends only on (seed, round, island), the result
//! does not depend on thread count or timing. The driver runs any subset of
//! the K islands: the exchange callback routes emigrants to local or remote
//! neighbours and returns the immigrants of the local islands.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::fitness::{Evaluator, RoundView};
use crate::ga::island::{Island, island_rng};
use crate::ga::params::{GaConfig, IslandConfig};
use crate::genome::ScoredRule;

/// What every island of a round shares.
#[derive(Debug, Clone, Copy)]
pub struct RoundSpec<'a> {
    /// The run's seed.
    pub seed: u64,
    /// Round number (0 for the first rule).
    pub round: u32,
    /// The uncovered examples.
    pub view: &'a RoundView,
    /// GA parameters.
    pub ga: &'a GaConfig,
    /// Island-model parameters (`count` is K).
    pub islands: &'a IslandConfig,
}

/// One island's answer for a round.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IslandResult {
    /// Island index.
    pub island: u32,
    /// Round number.
    pub round: u32,
    /// Its best rule.
    pub best: ScoredRule,
    /// Rule evaluations it spent.
    pub evaluations: u64,
}

/// Emigrants of one island at a migration boundary.
pub type Emigrants = (u32, Vec<Vec<u16>>);

/// The generations after which islands exchange migrants.
pub fn migration_generations(ga: &GaConfig, islands: &IslandConfig) -> Vec<u32> {
    if islands.count < 2 || islands.migrants == 0 {
        return Vec::new();
    }
    (1..ga.generations)
        .filter(|g| islands.migration_interval > 0 && g % islands.migration_interval == 0)
        .collect()
}

/// Runs the islands `ids` through one round. At each migration boundary
/// `exchange(generation, emigrants)` receives `(from, genomes)` for every
/// local island and returns `(to, genomes)` for every local island.
pub fn run_islands<E>(
    eval: &Evaluator,
    spec: RoundSpec<'_>,
    ids: &[u32],
    mut exchange: impl FnMut(u32, Vec<Emigrants>) -> Result<Vec<Emigrants>, E>,
) -> Result<Vec<IslandResult>, E> {
    let mut islands: Vec<(u32, Island<'_>)> = ids
        .par_iter()
        .map(|&k| {
            let rng = island_rng(spec.seed, spec.round, k);
            (k, Island::new(eval, spec.view, spec.ga, rng))
        })
        .collect();
    let mut done = 0u32;
    let boundaries = migration_generations(spec.ga, spec.islands);
    for stop in boundaries.iter().copied().chain([spec.ga.generations]) {
        let steps = stop - done;
        islands.par_iter_mut().for_each(|(_, isl)| {
            for _ in 0..steps {
                isl.step();
            }
        });
        done = stop;
        if stop == spec.ga.generations {
            break;
        }
        let out: Vec<Emigrants> = islands
            .iter_mut()
            .map(|(k, isl)| (*k, isl.emigrants(spec.islands.migrants)))
            .collect();
        let incoming = exchange(stop, out)?;
        for (to, genomes) in incoming {
            if let Some((_, isl)) = islands.iter_mut().find(|(k, _)| *k == to) {
                isl.immigrate(&genomes);
            }
        }
    }
    Ok(islands
        .par_iter_mut()
        .map(|(k, isl)| {
            let best = isl.best();
            IslandResult {
                island: *k,
                round: spec.round,
                best,
                evaluations: isl.evaluations(),
            }
        })
        .collect())
}

/// The exchange of a ring when every island is local: island k's emigrants
/// go to island (k + 1) mod K.
pub fn ring_exchange(k_total: u32, out: Vec<Emigrants>) -> Vec<Emigrants> {
    out.into_iter()
        .map(|(from, genomes)| ((from + 1) % k_total, genomes))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ga::params::Topology;

    fn params(k: usize, interval: u32, migrants: usize) -> (GaConfig, IslandConfig) {
        let ga = GaConfig {
            population: 20,
            generations: 50,
            crossover_probability: 0.2,
            mutation_probability: 0.4,
            scaling_multiple: 2.0,
            elitism: 1,
        };
        let islands = IslandConfig {
            count: k,
            migration_interval: interval,
            migrants,
            topology: Topology::Ring,
        };
        (ga, islands)
    }

    #[test]
    fn migration_happens_every_interval_but_never_after_the_last_generation() {
        let (ga, isl) = params(4, 10, 2);
        assert_eq!(migration_generations(&ga, &isl), vec![10, 20, 30, 40]);
        let (ga, isl) = params(4, 7, 2);
        assert_eq!(
            migration_generations(&ga, &isl),
            vec![7, 14, 21, 28, 35, 42, 49]
        );
        let (ga, isl) = params(4, 50, 2);
        assert!(migration_generations(&ga, &isl).is_empty());
    }

    #[test]
    fn one_island_or_no_migrants_means_no_migration() {
        let (ga, isl) = params(1, 10, 2);
        assert!(migration_generations(&ga, &isl).is_empty());
        let (ga, isl) = params(4, 10, 0);
        assert!(migration_generations(&ga, &isl).is_empty());
    }

    #[test]
    fn the_ring_sends_island_k_to_k_plus_one() {
        let out = vec![(0, vec![vec![1]]), (1, vec![vec![2]]), (2, vec![vec![3]])];
        let routed = ring_exchange(3, out);
        assert_eq!(
            routed,
            vec![(1, vec![vec![1]]), (2, vec![vec![2]]), (0, vec![vec![3]])]
        );
    }
}
