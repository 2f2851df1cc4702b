//! One point of a study, learned and driven: what a study in this process
//! and a study's worker processes share ([`StudyJob::run_point`]), so a
//! point has the same bytes wherever it runs.
//!
//! A point learns its rules in this process (its islands on the current
//! rayon pool: the learner's bytes whatever the thread count), then drives
//! them [`StudyJob::runs_per_env`] times in each of the study's
//! environments on the same noise streams ([`StudyJob::sim_seed`]) as
//! every other point, so points differ only by their rules.

use std::sync::Arc;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::{PointKey, StudyPoint, run_means};
use crate::config::{Config, ConfigError};
use crate::controller::FuzzyController;
use crate::fitness::{Evaluator, EvaluatorKind, FitnessError};
use crate::fuzzy::Conjunction;
use crate::irl::rounds::InProcess;
use crate::irl::{IrlError, Learner};
use crate::problem::Problem;
use crate::rules_file::RulesFile;
use crate::sim::batch::run_batch;
use crate::sim::route::Route;
use crate::sim::{Environment, RunMetrics};

/// Everything a study's points share: sent once to each worker.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyJob {
    /// The learner configuration every point starts from (δ and seed are
    /// the point's).
    pub config: Config,
    /// How rules are evaluated (a measured configuration may need `scan`:
    /// [`crate::survey::evaluator_kind`]).
    pub evaluator: EvaluatorKind,
    /// The environments every point is driven in.
    pub envs: Vec<Environment>,
    /// Each environment's route (`None`: a run completes on coming back
    /// near its start).
    pub routes: Vec<Option<Route>>,
    /// Runs per environment and point.
    pub runs_per_env: usize,
    /// Seed of the sonar-noise streams of every point's runs.
    pub sim_seed: u64,
    /// With `[examples]`: the maps of the suite each point's table is
    /// measured in (loaded once, by the coordinator, so a worker on
    /// another host needs no copy of a suite folder).
    pub examples_maps: Vec<Environment>,
    /// With `[examples]`: where a point's table is cached (`--table-cache`;
    /// on a worker's host, the same path there), `None` for the default
    /// folder ([`crate::survey::cache::default_dir`]).
    pub table_cache: Option<std::path::PathBuf>,
}

/// A point learned and driven.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointOutcome {
    /// Its rules, as `points/<point>/rules.json` holds them.
    pub rules: RulesFile,
    /// Its figures (a row of `study.csv`).
    pub point: StudyPoint,
}

/// Why a point could not be learned or driven.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The point's configuration is not valid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Its score tables could not be built.
    #[error(transparent)]
    Fitness(#[from] FitnessError),
    /// Its learning failed (or was stopped by the observer).
    #[error("learning δ {delta} seed {seed} failed: {source}")]
    Learn {
        /// The point's δ.
        delta: f64,
        /// Its seed.
        seed: u64,
        /// Why.
        source: IrlError,
    },
    /// The configuration's variables cannot drive the robot.
    #[error(
        "the learner config does not use the wall-following variables RD, DQ, orientation, LV, linear_acceleration, angular_velocity"
    )]
    NoController,
}

impl StudyJob {
    /// The learner configuration of point `k`.
    pub fn point_config(&self, k: PointKey) -> Result<Config, ConfigError> {
        let mut c = self.config.clone();
        c.delta = k.delta;
        c.seed = k.seed;
        c.validate("the study's δ")?;
        Ok(c)
    }

    /// Learns point `k` from `problem` (the configuration's, or with
    /// `[examples]` the point's measured one) and drives it.
    /// `after_round` is heard after every committed rule; an error from
    /// it ends the learning (a stop, or a coordinator gone).
    pub fn run_point(
        &self,
        k: PointKey,
        problem: Arc<dyn Problem + Send + Sync>,
        mut after_round: impl FnMut() -> Result<(), String>,
    ) -> Result<PointOutcome, StudyError> {
        let config = self.point_config(k)?;
        let kind = crate::survey::evaluator_kind(&config, self.evaluator);
        let eval = Evaluator::build_shared(problem.clone(), config.delta, kind)?;
        let began = Instant::now();
        let mut learner = Learner::new(&eval, InProcess::new(&eval, &config));
        learner
            .run(|_| after_round())
            .map_err(|source| StudyError::Learn {
                delta: k.delta,
                seed: k.seed,
                source,
            })?;
        let learn_wall_s = began.elapsed().as_secs_f64();
        let state = learner.into_state();
        let rules = RulesFile::new(
            problem.name(),
            &config,
            &eval,
            problem.inputs(),
            problem.outputs(),
            &state.rules,
            state.covered.covered(),
        );
        drop(eval);
        let point = self.drive(k, &rules, learn_wall_s)?;
        Ok(PointOutcome { rules, point })
    }

    /// Drives point `k`'s `rules` in the study's environments.
    pub fn drive(
        &self,
        k: PointKey,
        rules: &RulesFile,
        learn_wall_s: f64,
    ) -> Result<StudyPoint, StudyError> {
        let controller = FuzzyController::new(rules.rule_base(Conjunction::Product))
            .ok_or(StudyError::NoController)?;
        let episodes = run_batch(
            &self.envs,
            &self.routes,
            rules.config.batch_setup(),
            self.runs_per_env,
            self.sim_seed,
            || controller.clone(),
        );
        let runs: Vec<RunMetrics> = episodes
            .iter()
            .flatten()
            .map(|e| e.metrics.clone())
            .collect();
        let (dv, rd, v, completed_runs, collisions) = run_means(&runs);
        Ok(StudyPoint {
            delta: k.delta,
            seed: k.seed,
            rules: rules.rules.len(),
            avg_velocity_change_cm_s: dv,
            avg_rd_cm: rd,
            avg_velocity_cm_s: v,
            completed_runs,
            total_runs: runs.len(),
            collisions,
            learn_wall_s,
        })
    }
}
