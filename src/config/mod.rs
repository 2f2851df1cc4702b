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

mod examples;

/// The embedded default configuration (the paper's setting).
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../configs/wall_following.toml");

/// Name under which the embedded default is reported in messages.
pub const DEFAULT_CONFIG_NAME: &str = "<embedded configs/wall_following.toml>";

/// The embedded five-input configuration `configs/front.toml` (the
/// paper's four inputs and FD; docs/method.md, "Inputs beyond the
/// paper's four"), which `reproduce` learns beside the default.
pub const FRONT_CONFIG_TOML: &str = include_str!("../../configs/front.toml");

/// Name under which the embedded five-input configuration is reported.
pub const FRONT_CONFIG_NAME: &str = "<embedded configs/front.toml>";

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

pub use examples::{Continuation, ExamplesConfig, ScoreAt};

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
            perception: crate::sim::perception::PerceptionVariant::Standard,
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
        if let Some(h) = fm.front_horizon_s
            && !(h.is_finite() && h >= 0.0)
        {
            return Err(bad(
                "forward_model.front_horizon_s",
                format!("a finite duration >= 0, got {h}"),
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
            self.check_role(i, v)
                .map_err(|(field, expected)| bad(field, expected))?;
        }
        for (name, role) in WALL_FOLLOWING_VARIABLES {
            let needed = role == Role::Output || name == "RD";
            if needed && !self.variables.iter().any(|v| v.name == name) {
                return Err(bad(
                    "variables".into(),
                    format!("a variable named `{name}` with role {role:?}"),
                ));
            }
        }
        let named = |n: &str| self.variables.iter().position(|v| v.name == n);
        if let (Some(_), Some(i)) = (named("DQ"), named("LD")) {
            return Err(bad(
                format!("variables[{i}].name"),
                "DQ or LD as an input, not both (DQ is LD / RD)".into(),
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

impl Config {
    /// Checks variable `i`'s name against its role: an input names a
    /// perceived quantity ([`Quantity`]), an output is the linear
    /// acceleration or the angular velocity.
    fn check_role(&self, i: usize, v: &Variable) -> Result<(), (String, String)> {
        let outputs = ["linear_acceleration", "angular_velocity"];
        let is_output = outputs.contains(&v.name.as_str());
        match v.role {
            Role::Input if is_output => Err((
                format!("variables[{i}].role"),
                format!("role Output for `{}`", v.name),
            )),
            Role::Input if Quantity::named(&v.name).is_none() => Err((
                format!("variables[{i}].name"),
                format!(
                    "an input named after a perceived quantity ({}), got `{}`",
                    Quantity::names(),
                    v.name
                ),
            )),
            Role::Output if Quantity::named(&v.name).is_some() => Err((
                format!("variables[{i}].role"),
                format!("role Input for `{}`", v.name),
            )),
            Role::Output if !is_output => Err((
                format!("variables[{i}].name"),
                format!(
                    "an output named linear_acceleration or angular_velocity, got `{}`",
                    v.name
                ),
            )),
            _ => Ok(()),
        }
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
    fn an_input_must_name_a_perceived_quantity() {
        let message = |e: ConfigError| e.to_string();
        let m = message(with(|c| c.variables[1].name = "speed".into()).unwrap_err());
        assert!(
            m.contains("variables[1].name") && m.contains("RD, DQ, orientation, LV, FD, LD"),
            "{m}"
        );
        // FD in DQ's place: five perceived inputs of the paper's grid.
        with(|c| c.variables[1].name = "FD".into()).unwrap();
        // LD with DQ: one of them.
        let m = message(
            with(|c| {
                let mut ld = c.variables[1].clone();
                ld.name = "LD".into();
                c.variables.insert(2, ld);
            })
            .unwrap_err(),
        );
        assert!(
            m.contains("variables[2].name") && m.contains("not both"),
            "{m}"
        );
        // RD is what SF scores; an output cannot be an input.
        let m = message(
            with(|c| {
                c.variables.remove(0);
            })
            .unwrap_err(),
        );
        assert!(m.contains("`RD`"), "{m}");
        let m = message(with(|c| c.variables[4].role = Role::Input).unwrap_err());
        assert!(m.contains("variables[4].role"), "{m}");
        // N from 1: RD alone.
        with(|c| c.variables.drain(1..4).for_each(drop)).unwrap();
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
