//! The refine stage's settings (`RefineSettings`, with `--racing`'s
//! `Racing`) and their check.

use serde::{Deserialize, Serialize};

use super::RefineError;
use super::objectives::CostScales;
use super::search::{SearchParams, Selection};

/// The stage's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefineSettings {
    /// The GA of each island.
    pub search: SearchParams,
    /// Generations after the initial one.
    pub generations: u32,
    /// Islands K of each restart.
    pub islands: u32,
    /// Independent searches R (`--restarts`): restart `r` evolves its own
    /// K islands from the GA streams of seed `S + r` ([`crate::refine`]),
    /// every restart judged on the same runs, and a pass writes the best
    /// over them all.
    pub restarts: u32,
    /// Generations between migrations.
    pub migration_interval: u32,
    /// Individuals each island sends its neighbour.
    pub migrants: usize,
    /// Runs per training map (different noise seeds).
    pub runs_per_map: usize,
    /// A run ends when the robot stays within 0.25 m of a point this long, s.
    pub stall_s: f64,
    /// The cost's weights.
    pub scales: CostScales,
    /// A budget of rule bases driven over all passes (`--evaluations`),
    /// counted in runs: `N` is `N` times a rule base's runs, and a rule
    /// base that racing stopped counts by the runs it drove. A pass stops
    /// before a generation once its passes together have driven this
    /// many (a generation is not cut short, so the last one may pass the
    /// budget by its children), and no pass starts after; `None`: the
    /// generations alone decide.
    #[serde(default)]
    pub max_evaluations: Option<u64>,
    /// How the GA selects (`--selection`).
    pub selection: Selection,
    /// Racing (`--racing`): a child stops being driven once it has failed
    /// more runs than its island's bound ([`crate::refine::racing::bounds`]).
    pub racing: Racing,
}

/// Whether a refinement races its children (`--racing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Racing {
    /// Every child is driven on every run.
    #[value(help = "every child is driven on every run")]
    Off,
    /// A child stops once it has failed more runs than it may and still
    /// win: [`crate::refine::racing::bounds`].
    #[value(help = "a child stops once it has failed too many runs to win")]
    On,
}

impl Default for RefineSettings {
    fn default() -> Self {
        Self {
            search: SearchParams {
                population: 20,
                crossover_probability: 0.9,
                mutated_genes: 4.0,
                max_widen: 3,
                max_rules: 100,
                elitism: 1,
                output_shift_steps: 2,
            },
            generations: 30,
            islands: 2,
            restarts: 1,
            migration_interval: 5,
            migrants: 2,
            runs_per_map: 1,
            stall_s: 15.0,
            scales: CostScales::default(),
            max_evaluations: None,
            selection: Selection::Ranked,
            racing: Racing::On,
        }
    }
}

impl RefineSettings {
    /// Whether `runs_driven` runs, of rule bases of `runs_per_base` runs
    /// each, spend the budget (never without one).
    pub fn budget_spent(&self, runs_driven: u64, runs_per_base: u64) -> bool {
        self.max_evaluations
            .is_some_and(|n| runs_driven >= n.saturating_mul(runs_per_base))
    }
}

pub(super) fn check_settings(s: &RefineSettings) -> Result<(), RefineError> {
    let bad = |field: &'static str, expected: String| Err(RefineError::Setting { field, expected });
    if s.max_evaluations == Some(0) {
        return bad("--evaluations", "at least 1 rule base, got 0".into());
    }
    if s.search.max_rules == 0 {
        return bad("--max-rules", "at least 1 rule, got 0".into());
    }
    if s.search.population < 2 {
        return bad(
            "--population",
            format!("at least 2 individuals, got {}", s.search.population),
        );
    }
    if s.islands == 0 || s.islands > 64 {
        return bad("--islands", format!("1 to 64 islands, got {}", s.islands));
    }
    if s.restarts == 0 || s.restarts > 64 {
        return bad(
            "--restarts",
            format!("1 to 64 restarts, got {}", s.restarts),
        );
    }
    if s.runs_per_map == 0 {
        return bad("--runs", "at least 1 run per map, got 0".into());
    }
    if s.migrants >= s.search.population {
        return bad(
            "migrants",
            format!(
                "fewer migrants than the population {}, got {}",
                s.search.population, s.migrants
            ),
        );
    }
    if s.search.output_shift_steps > 10 {
        return bad(
            "--tune-outputs",
            format!("0 to 10 grid steps, got {}", s.search.output_shift_steps),
        );
    }
    if !(s.stall_s.is_finite() && s.stall_s > 0.0) {
        return bad("stall_s", format!("a time > 0, got {}", s.stall_s));
    }
    Ok(())
}
