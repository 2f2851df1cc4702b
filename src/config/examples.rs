//! The `[examples]` section of a configuration: a score table measured
//! in a suite's maps instead of the forward model's alone.

use serde::{Deserialize, Serialize};

use super::{ConfigError, InputError};
pub use crate::problem::world_table::Unvisited;

/// The `[examples]` section: a score table measured in a suite's maps
/// (docs/method.md, "Examples measured in the world").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExamplesConfig {
    /// The suite whose maps are visited: `training`, `validation`,
    /// `evaluation`, a folder of maps or one map file.
    pub from: String,
    /// Rounds of visits: the first drives the forward model's rule base,
    /// each later one the rule base learned from the table so far
    /// (DAgger); every round's visits are kept.
    #[serde(default = "default_visit_rounds")]
    pub rounds: u32,
    /// Runs per map and round, each with its own sonar noise and
    /// exploration.
    #[serde(default = "default_runs_per_map")]
    pub runs_per_map: u32,
    /// The probability, per control step, that the behaviour controller's
    /// action is replaced by a uniformly drawn action of the output grid
    /// (held for `exploration_steps`).
    #[serde(default = "default_exploration")]
    pub exploration: f64,
    /// How many control steps an exploring action is held.
    #[serde(default = "default_exploration_steps")]
    pub exploration_steps: u32,
    /// The most visits a cell keeps (those of lowest seeded priority):
    /// bounds the look-ahead's cost where the robot dwells.
    #[serde(default = "default_visits_per_cell")]
    pub visits_per_cell: u32,
    /// What an unvisited cell scores.
    #[serde(default)]
    pub unvisited: Unvisited,
    /// The look-ahead after the control period, s (`None`: the forward
    /// model's `horizon_s`).
    #[serde(default = "default_lookahead_horizon_s")]
    pub horizon_s: Option<f64>,
    /// What drives the look-ahead once the action's schedule is over.
    #[serde(default = "default_continuation")]
    pub then: Continuation,
    /// Where SF is taken along a look-ahead.
    #[serde(default = "default_score_at")]
    pub score: ScoreAt,
}

/// Where a look-ahead's SF is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScoreAt {
    /// At the horizon only (the forward model's).
    Horizon,
    /// The mean over the look-ahead's control steps.
    Path,
    /// The forward model's SF of the visited cell, where the look-ahead in
    /// the map does not touch a wall (0 where it does): the measured world
    /// says only which actions are safe.
    ForwardModel,
}

/// What drives a look-ahead after the scored action's schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Continuation {
    /// The action's own schedule to the end (the forward model's: the turn
    /// for `turn_s`, then straight on).
    Action,
    /// The round's behaviour controller (without exploration), fed the
    /// true situation: the action's value to the controller that will
    /// follow it.
    Controller,
    /// Braking as hard as the output grid allows, straight on: with
    /// `score = "forward_model"`, an action is unsafe only where even a
    /// stop right after it does not avoid the wall.
    Brake,
}

fn default_visit_rounds() -> u32 {
    3
}
fn default_runs_per_map() -> u32 {
    2
}
fn default_exploration() -> f64 {
    0.1
}
fn default_exploration_steps() -> u32 {
    2
}
fn default_visits_per_cell() -> u32 {
    4
}
// The defaults below won on `validation` (docs/experiments/measured-table.md).
fn default_lookahead_horizon_s() -> Option<f64> {
    Some(2.0)
}
fn default_continuation() -> Continuation {
    Continuation::Action
}
fn default_score_at() -> ScoreAt {
    ScoreAt::ForwardModel
}

impl ExamplesConfig {
    /// The defaults, visiting `from`.
    pub fn from_suite(from: &str) -> Self {
        Self {
            from: from.to_string(),
            rounds: default_visit_rounds(),
            runs_per_map: default_runs_per_map(),
            exploration: default_exploration(),
            exploration_steps: default_exploration_steps(),
            visits_per_cell: default_visits_per_cell(),
            unvisited: Unvisited::default(),
            horizon_s: default_lookahead_horizon_s(),
            then: default_continuation(),
            score: default_score_at(),
        }
    }

    /// Checks every value; `file` names the source in errors.
    pub(super) fn validate(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, expected: String| {
            InputError::expected(file, &format!("examples.{field}"), expected)
        };
        if self.from.trim().is_empty() {
            return Err(bad("from", "a suite's name or a path to maps".into()));
        }
        for (field, n, max) in [
            ("rounds", self.rounds, 100),
            ("runs_per_map", self.runs_per_map, 1000),
            ("exploration_steps", self.exploration_steps, 1000),
            ("visits_per_cell", self.visits_per_cell, 1000),
        ] {
            if !(1..=max).contains(&n) {
                return Err(bad(field, format!("a whole number in 1..={max}, got {n}")));
            }
        }
        if let Some(h) = self.horizon_s
            && !(h.is_finite() && (0.0..=60.0).contains(&h))
        {
            return Err(bad(
                "horizon_s",
                format!("a duration in [0, 60] s, got {h}"),
            ));
        }
        if !(0.0..=1.0).contains(&self.exploration) {
            return Err(bad(
                "exploration",
                format!("a probability in [0, 1], got {}", self.exploration),
            ));
        }
        Ok(())
    }
}
