//! The learning configuration: `configs/wall_following.toml` holds the
//! paper's setting and is embedded in the binary as the default.
//!
//! Unknown keys are rejected, and [`Config::validate`] checks every value
//! before any work starts; errors name the file, the field and what was
//! expected.

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use crate::input::{InputError, Limit, read_input};

use crate::controller::ProportionalController;
use crate::ga::{GaConfig, IslandConfig};
use crate::problem::Problem;
use crate::problem::wall_following::{
    ForwardModelConfig, WALL_FOLLOWING_VARIABLES, WallFollowing, WallFollowingConfig,
};
pub use crate::problem::world_table::Unvisited;
use crate::problem::world_table::{MeasuredProblem, MeasuredTable};
use crate::problem::{Role, Variable};
use crate::sim::SimulatorConfig;
use crate::sim::batch::BatchSetup;
use crate::sim::inputs::Quantity;

/// The embedded default configuration (the paper's setting).
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../configs/wall_following.toml");

/// Name under which the embedded default is reported in messages.
pub const DEFAULT_CONFIG_NAME: &str = "<embedded configs/wall_following.toml>";

/// A configuration error: which file, which field, what was expected.
pub type ConfigError = InputError;

/// The most generations a configuration may ask for per rule (the paper
/// uses 50): more is refused rather than run for days.
pub const MAX_GENERATIONS: u32 = 100_000;

/// The whole learning configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The one seed every random stream derives from.
    pub seed: u64,
    /// δ of condition (3): the minimum `SF / max SF` of a valid rule, in (0, 1].
    pub delta: f64,
    /// The variables of Table 1, inputs then outputs in genome order.
    pub variables: Vec<Variable>,
    /// The wall-following scoring function (section 4).
    pub wall_following: WallFollowingConfig,
    /// The forward model that predicts the state SF scores.
    pub forward_model: ForwardModelConfig,
    /// The genetic algorithm (sections 3 and 5).
    pub ga: GaConfig,
    /// The island model.
    pub islands: IslandConfig,
    /// The simulated robot the learned controller is run on (optional;
    /// defaults to a Nomad 200).
    #[serde(default)]
    pub simulator: SimulatorConfig,
    /// Where the examples' scores come from: absent, the forward model's
    /// grid (the paper); `[examples] from = SUITE`, a score table measured
    /// in that suite's maps ([`crate::survey`]).
    #[serde(default)]
    pub examples: Option<ExamplesConfig>,
}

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
    fn validate(&self, file: &str) -> Result<(), ConfigError> {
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

impl Config {
    /// Parses and validates a TOML text; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| ConfigError::Parse {
            file: file.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        cfg.validate(file)?;
        Ok(cfg)
    }

    /// Reads, parses and validates a TOML file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let (file, text) = read_input(path, Limit::CONFIG)?;
        Self::from_toml_str(&text, &file)
    }

    /// The embedded default (the paper's setting).
    pub fn embedded_default() -> Result<Self, ConfigError> {
        Self::from_toml_str(DEFAULT_CONFIG_TOML, DEFAULT_CONFIG_NAME)
    }

    /// Input variables, in order.
    pub fn inputs(&self) -> Vec<Variable> {
        Variable::of_role(&self.variables, Role::Input)
    }

    /// Output variables, in order.
    pub fn outputs(&self) -> Vec<Variable> {
        Variable::of_role(&self.variables, Role::Output)
    }

    /// The wall-following problem this configuration describes (it must be
    /// validated).
    pub fn problem(&self) -> WallFollowing {
        WallFollowing::new(&self.variables, &self.wall_following, &self.forward_model)
    }

    /// The problem this configuration describes, shared: the forward
    /// model's, or, with `[examples]` and `table`, the one whose scores
    /// come from the measured table. Fails if the table does not fit.
    pub fn problem_with(
        &self,
        table: Option<std::sync::Arc<MeasuredTable>>,
    ) -> Result<std::sync::Arc<dyn Problem + Send + Sync>, String> {
        match (table, &self.examples) {
            (Some(t), Some(ex)) => Ok(std::sync::Arc::new(MeasuredProblem::new(
                self.problem(),
                t,
                ex.unvisited,
            )?)),
            _ => Ok(std::sync::Arc::new(self.problem())),
        }
    }

    /// The simulator setup this configuration implies: its robot and
    /// sensors, the control period and velocity limit the rules were
    /// learned for, its reference distance, and RD's upper end as the cap
    /// of the true side distances.
    pub fn batch_setup(&self) -> BatchSetup<'_> {
        BatchSetup {
            sim: &self.simulator,
            control_period_s: self.forward_model.control_period_s,
            max_velocity_m_s: self.wall_following.max_velocity_m_s,
            rd_cap_m: self
                .variables
                .iter()
                .find(|v| v.name == "RD")
                .map_or(3.0, |v| v.upper),
            reference_m: self.wall_following.reference_distance_m,
            stall_s: None,
        }
    }

    /// The proportional baseline for this configuration's reference
    /// distance, velocity limit and control period.
    pub fn baseline(&self) -> ProportionalController {
        ProportionalController::new(
            self.wall_following.reference_distance_m,
            self.wall_following.max_velocity_m_s,
            self.forward_model.control_period_s,
        )
    }

    /// Checks every value; `file` names the source in errors.
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        if !(self.delta > 0.0 && self.delta <= 1.0) {
            return Err(InputError::expected(
                file,
                "delta",
                format!("a value in (0, 1], got {}", self.delta),
            ));
        }
        self.validate_variables(file)?;
        self.validate_wall_following(file)?;
        self.validate_forward_model(file)?;
        self.validate_ga(file)?;
        if let Err((field, expected)) = self.simulator.check() {
            return Err(InputError::expected(
                file,
                &format!("simulator.{field}"),
                expected,
            ));
        }
        self.validate_islands(file)?;
        if let Some(examples) = &self.examples {
            examples.validate(file)?;
        }
        Ok(())
    }

    /// Checks `[wall_following]`: SF's reference, limits and weights.
    fn validate_wall_following(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, expected: String| InputError::expected(file, field, expected);
        let wf = &self.wall_following;
        positive(
            file,
            "wall_following.reference_distance_m",
            wf.reference_distance_m,
        )?;
        positive(file, "wall_following.max_velocity_m_s", wf.max_velocity_m_s)?;
        for (field, w) in [
            ("wall_following.distance_weight", wf.distance_weight),
            ("wall_following.velocity_weight", wf.velocity_weight),
            ("wall_following.orientation_weight", wf.orientation_weight),
        ] {
            if !(w.is_finite() && w >= 0.0) {
                return Err(bad(field, format!("a finite weight >= 0, got {w}")));
            }
        }
        if !(0.0..=1.0).contains(&wf.corridor_velocity_floor) {
            return Err(bad(
                "wall_following.corridor_velocity_floor",
                format!("a fraction in [0, 1], got {}", wf.corridor_velocity_floor),
            ));
        }
        Ok(())
    }

    /// Checks `[forward_model]`.
    fn validate_forward_model(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, expected: String| InputError::expected(file, field, expected);
        let fm = &self.forward_model;
        positive(file, "forward_model.control_period_s", fm.control_period_s)?;
        if !(fm.horizon_s.is_finite() && fm.horizon_s >= 0.0) {
            return Err(bad(
                "forward_model.horizon_s",
                format!("a finite duration >= 0, got {}", fm.horizon_s),
            ));
        }
        if !(fm.turn_s.is_finite() && fm.turn_s >= fm.control_period_s) {
            return Err(bad(
                "forward_model.turn_s",
                format!(
                    "a duration >= control_period_s ({}), got {}",
                    fm.control_period_s, fm.turn_s
                ),
            ));
        }
        Ok(())
    }

    /// Checks `[ga]`.
    fn validate_ga(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, expected: String| InputError::expected(file, field, expected);
        let ga = &self.ga;
        if ga.population < 2 {
            return Err(bad(
                "ga.population",
                format!("a population >= 2, got {}", ga.population),
            ));
        }
        if ga.population > 1_000_000 {
            return Err(bad(
                "ga.population",
                format!("a population <= 1000000, got {}", ga.population),
            ));
        }
        if ga.generations < 1 {
            return Err(bad("ga.generations", "at least 1 generation, got 0".into()));
        }
        if ga.generations > MAX_GENERATIONS {
            return Err(bad(
                "ga.generations",
                format!(
                    "at most {MAX_GENERATIONS} generations, got {}",
                    ga.generations
                ),
            ));
        }
        probability(file, "ga.crossover_probability", ga.crossover_probability)?;
        probability(file, "ga.mutation_probability", ga.mutation_probability)?;
        if !(ga.scaling_multiple.is_finite() && ga.scaling_multiple > 1.0) {
            return Err(bad(
                "ga.scaling_multiple",
                format!("a finite multiple > 1, got {}", ga.scaling_multiple),
            ));
        }
        if ga.elitism >= ga.population {
            return Err(bad(
                "ga.elitism",
                format!(
                    "fewer elites than the population ({}), got {}",
                    ga.population, ga.elitism
                ),
            ));
        }
        Ok(())
    }

    /// Checks `[islands]` (against `[ga]`'s population and elites).
    fn validate_islands(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, expected: String| InputError::expected(file, field, expected);
        let ga = &self.ga;
        let isl = &self.islands;
        if isl.count < 1 {
            return Err(bad("islands.count", "at least 1 island, got 0".into()));
        }
        if isl.count > 4096 {
            return Err(bad(
                "islands.count",
                format!("at most 4096 islands, got {}", isl.count),
            ));
        }
        if isl.migration_interval < 1 {
            return Err(bad(
                "islands.migration_interval",
                "at least 1 generation between migrations, got 0".into(),
            ));
        }
        if isl.migrants > ga.population - ga.elitism {
            return Err(bad(
                "islands.migrants",
                format!(
                    "at most population - elitism = {} migrants, got {}",
                    ga.population - ga.elitism,
                    isl.migrants
                ),
            ));
        }
        Ok(())
    }

    fn validate_variables(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |field: String, expected: String| InputError::expected(file, &field, expected);
        for (i, v) in self.variables.iter().enumerate() {
            if let Err((field, expected)) = v.check() {
                return Err(bad(
                    format!("variables[{i}].{field}"),
                    format!("{expected} (variable `{}`)", v.name),
                ));
            }
            if self.variables[..i].iter().any(|w| w.name == v.name) {
                return Err(bad(
                    format!("variables[{i}].name"),
                    format!("unique variable names, `{}` appears twice", v.name),
                ));
            }
        }
        for (i, v) in self.variables.iter().enumerate() {
            // The paper's six are checked by role below.
            if v.role != Role::Input || WALL_FOLLOWING_VARIABLES.iter().any(|(n, _)| *n == v.name) {
                continue;
            }
            let field = format!("variables[{i}].name");
            match Quantity::named(&v.name) {
                None => {
                    return Err(bad(
                        field,
                        format!(
                            "an input named after a perceived quantity ({}), got `{}`",
                            Quantity::names(),
                            v.name
                        ),
                    ));
                }
                // FD and LD are perceived (a rule file may read them), but
                // the forward model and the survey score the paper's four.
                Some(Quantity::Fd | Quantity::Ld) => {
                    return Err(bad(
                        field,
                        format!(
                            "an input learning can score (RD, DQ, orientation, LV); `{}` is perceived, but no stage scores its examples yet",
                            v.name
                        ),
                    ));
                }
                Some(_) => {}
            }
        }
        for (name, role) in WALL_FOLLOWING_VARIABLES {
            match self.variables.iter().position(|v| v.name == name) {
                None => {
                    return Err(bad(
                        "variables".into(),
                        format!("a variable named `{name}` with role {role:?}"),
                    ));
                }
                Some(i) if self.variables[i].role != role => {
                    return Err(bad(
                        format!("variables[{i}].role"),
                        format!("role {role:?} for `{name}`"),
                    ));
                }
                Some(_) => {}
            }
        }
        if self.variables.len() != WALL_FOLLOWING_VARIABLES.len() {
            return Err(bad(
                "variables".into(),
                format!(
                    "exactly the six wall-following variables (RD, DQ, orientation, LV, linear_acceleration, angular_velocity), got {}",
                    self.variables.len()
                ),
            ));
        }
        let examples: usize = self.inputs().iter().map(Variable::steps).product();
        let actions: usize = self.outputs().iter().map(Variable::steps).product();
        if examples.saturating_mul(actions) > 1 << 31 {
            return Err(bad(
                "variables".into(),
                format!(
                    "at most 2^31 (example, action) pairs, got {examples} examples x {actions} actions; coarsen the precisions"
                ),
            ));
        }
        Ok(())
    }
}

fn positive(file: &str, field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(InputError::expected(
            file,
            field,
            format!("a finite value > 0, got {v}"),
        ))
    }
}

fn probability(file: &str, field: &str, v: f64) -> Result<(), ConfigError> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(InputError::expected(
            file,
            field,
            format!("a probability in [0, 1], got {v}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(err: ConfigError) -> String {
        match err {
            ConfigError::Invalid { field, .. } => field,
            other => panic!("expected Invalid, got {other}"),
        }
    }

    fn with(edit: impl FnOnce(&mut Config)) -> Result<(), ConfigError> {
        let mut c = Config::embedded_default().unwrap();
        edit(&mut c);
        c.validate("test.toml")
    }

    #[test]
    fn an_input_must_name_a_quantity_learning_can_score() {
        let message = |e: ConfigError| e.to_string();
        let m = message(with(|c| c.variables[1].name = "speed".into()).unwrap_err());
        assert!(
            m.contains("variables[1].name") && m.contains("RD, DQ, orientation, LV, FD, LD"),
            "{m}"
        );
        for perceived in ["FD", "LD"] {
            let m = message(with(|c| c.variables[1].name = perceived.into()).unwrap_err());
            assert!(
                m.contains("variables[1].name") && m.contains("no stage scores its examples yet"),
                "{m}"
            );
        }
    }

    #[test]
    fn embedded_default_is_the_papers_setting() {
        let c = Config::embedded_default().unwrap();
        assert_eq!(c.ga.population, 300);
        assert_eq!(c.ga.generations, 50);
        assert_eq!(c.ga.crossover_probability, 0.2);
        assert_eq!(c.ga.mutation_probability, 0.4);
        assert_eq!(c.wall_following.reference_distance_m, 0.51);
        assert_eq!(c.wall_following.max_velocity_m_s, 0.61);
        let examples: usize = c.inputs().iter().map(Variable::steps).product();
        let actions: usize = c.outputs().iter().map(Variable::steps).product();
        assert_eq!((examples, actions), (27_360, 697));
    }

    #[test]
    fn validation_names_the_field() {
        assert_eq!(field_of(with(|c| c.delta = 0.0).unwrap_err()), "delta");
        assert_eq!(field_of(with(|c| c.delta = 1.5).unwrap_err()), "delta");
        assert_eq!(
            field_of(with(|c| c.ga.population = 1).unwrap_err()),
            "ga.population"
        );
        assert_eq!(
            field_of(with(|c| c.ga.generations = 0).unwrap_err()),
            "ga.generations"
        );
        assert_eq!(
            field_of(with(|c| c.ga.mutation_probability = 1.2).unwrap_err()),
            "ga.mutation_probability"
        );
        assert_eq!(
            field_of(with(|c| c.islands.count = 0).unwrap_err()),
            "islands.count"
        );
        assert_eq!(
            field_of(with(|c| c.variables[0].precision = 0.7).unwrap_err()),
            "variables[0].precision"
        );
        assert_eq!(
            field_of(with(|c| c.variables[2].upper = -500.0).unwrap_err()),
            "variables[2].upper"
        );
        assert_eq!(
            field_of(with(|c| c.variables[1].name = "RD".into()).unwrap_err()),
            "variables[1].name"
        );
        assert_eq!(
            field_of(with(|c| c.variables[4].role = Role::Input).unwrap_err()),
            "variables[4].role"
        );
        assert_eq!(
            field_of(with(|c| c.ga.elitism = 300).unwrap_err()),
            "ga.elitism"
        );
    }

    #[test]
    fn a_bad_simulator_value_says_expected_once() {
        let err = with(|c| c.simulator.body_diameter_m = 0.0)
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "test.toml: field `simulator.body_diameter_m`: expected a diameter > 0, got 0"
        );
    }

    #[test]
    fn unknown_keys_are_rejected() {
        let text = DEFAULT_CONFIG_TOML.replace("[ga]", "[ga]\npopulaton = 3");
        let err = Config::from_toml_str(&text, "x.toml").unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with("x.toml:"), "{msg}");
        assert!(msg.contains("populaton"), "{msg}");
    }
}
