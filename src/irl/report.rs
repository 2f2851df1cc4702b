//! `learn.json`: the figures of a learning run.

use serde::{Deserialize, Serialize};

/// The content of `learn.json`: the run's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnReport {
    /// Number of committed rules.
    pub rules: usize,
    /// Number of examples.
    pub examples_total: usize,
    /// Examples covered by the rules.
    pub examples_covered: usize,
    /// Whether every example is covered (false after `--max-rules`).
    pub complete: bool,
    /// δ.
    pub delta: f64,
    /// Seed.
    pub seed: u64,
    /// Number of islands K.
    pub islands: usize,
    /// `grid` or `scan`.
    pub evaluator: String,
    /// Rule evaluations spent over all islands and rounds.
    pub rule_evaluations: u64,
    /// Wall time of the learning rounds, s (including time before a resume).
    pub wall_s: f64,
    /// Wall time of the score-table precomputation of this process, s.
    pub precompute_s: f64,
    /// Peak resident memory of this process, bytes (0 if unknown).
    pub peak_rss_bytes: u64,
    /// Rayon threads of the learning: this process's, or with workers each
    /// worker's.
    pub threads: usize,
    /// Threads the score tables were built on (with workers too: this
    /// process builds them on every core while the workers wait).
    pub precompute_threads: usize,
    /// Whether this run continued from a checkpoint.
    pub resumed: bool,
    /// Worker processes (0: islands in this process).
    pub workers: u32,
    /// With workers: mean time per round outside the workers' computation
    /// (messages and wake-ups), s.
    pub messaging_s_per_round: Option<f64>,
    /// With `[examples]`: the measured table the examples scored by.
    #[serde(default)]
    pub examples: Option<ExamplesReport>,
}

/// What `learn.json` says of a measured table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExamplesReport {
    /// The suite whose maps were visited.
    pub from: String,
    /// Cells of the example grid the visits reached.
    pub cells: usize,
    /// Of those, the cells where some action scores other than by the
    /// forward model.
    pub cells_changed: usize,
    /// Control steps recorded by the visits (before the per-cell limit).
    pub visits_recorded: u64,
    /// Visits scored by a look-ahead of every action.
    pub lookaheads: u64,
}

/// Peak resident set size of this process (`VmHWM`), or 0 where unknown.
pub fn peak_rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}
