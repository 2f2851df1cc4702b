//! Parameters of the genetic algorithm and of the island model (the
//! `[ga]` and `[islands]` tables of a learner configuration).

use serde::{Deserialize, Serialize};

/// Parameters of the genetic algorithm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaConfig {
    /// Population size (paper: 300).
    pub population: usize,
    /// Generations per rule (paper: 50).
    pub generations: u32,
    /// Probability that a pair is crossed (paper: 0.2).
    pub crossover_probability: f64,
    /// Per-gene mutation probability (paper: 0.4).
    pub mutation_probability: f64,
    /// Linear scaling multiple: the best scaled fitness is this many times
    /// the average (Goldberg's C; 2.0 is usual).
    pub scaling_multiple: f64,
    /// Number of best individuals copied unchanged into the next generation.
    pub elitism: usize,
}

/// Parameters of the island model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IslandConfig {
    /// Number of islands K.
    pub count: usize,
    /// Generations between migrations M.
    pub migration_interval: u32,
    /// Number of migrants N each island sends.
    pub migrants: usize,
    /// Migration topology; only `ring` (island k sends to k+1 mod K).
    pub topology: Topology,
}

/// Migration topology.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Topology {
    /// Island k sends to island (k + 1) mod K.
    Ring,
}
