//! A study's points as a farmed job ([`crate::farm::Job`]): the job is
//! the [`StudyJob`], ready with the problem its points share; a task is
//! a [`PointKey`], its answer the point's rules and figures.

use std::sync::Arc;

use super::{PointKey, PointOutcome, StudyJob};
use crate::farm::{CarryOn, Job, Shares};
use crate::problem::Problem;

/// What a study's points need: the problem they share (`None` with
/// `[examples]`: each point learns from its own measured table, read
/// from the cache or built).
#[derive(Clone)]
pub struct SharedProblem(pub Option<Arc<dyn Problem + Send + Sync>>);

impl std::fmt::Debug for SharedProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("SharedProblem")
            .field(&self.0.as_ref().map(|p| p.name().to_string()))
            .finish()
    }
}

impl Job for StudyJob {
    const KIND: &'static str = "study";
    const TASKS: &'static str = "points";
    type Task = PointKey;
    type Answer = PointOutcome;
    type Ready<'a> = SharedProblem;
    type Scratch = ();

    /// Checks the job (its configuration valid, each environment with its
    /// route, the suite's maps exactly with `[examples]`) and builds the
    /// problem its points share.
    fn ready(&self) -> Result<SharedProblem, String> {
        self.config
            .validate("<coordinator>")
            .map_err(|e| e.to_string())?;
        if self.envs.len() != self.routes.len() || self.envs.is_empty() {
            return Err("a study needs environments, each with its route".into());
        }
        if self.config.examples.is_some() == self.examples_maps.is_empty() {
            return Err(
                "a measured study ([examples]) needs its suite's maps, and only it may carry them"
                    .into(),
            );
        }
        Ok(SharedProblem(match self.config.examples {
            Some(_) => None,
            None => Some(Arc::new(self.config.problem())),
        }))
    }

    fn scratch(_: &SharedProblem) {}

    /// Learns and drives point `k`; `carry_on` is asked after every
    /// committed rule.
    fn run(
        &self,
        shared: &SharedProblem,
        (): &mut (),
        &k: &PointKey,
        carry_on: &CarryOn<'_>,
    ) -> Result<PointOutcome, String> {
        let failed = |why: String| format!("δ {} seed {}: {why}", k.delta, k.seed);
        let problem = match &shared.0 {
            Some(p) => p.clone(),
            None => self.point_problem(k).map_err(failed)?,
        };
        self.run_point(k, problem, carry_on)
            .map_err(|e| failed(e.to_string()))
    }

    /// A point's islands take every thread of its worker: one at a time.
    fn shares(&self) -> Shares {
        Shares::OneAtATime
    }
}

impl StudyJob {
    /// Point `k`'s problem with `[examples]`: its own measured table, read
    /// from the cache or built (and cached); only its warnings are said.
    fn point_problem(&self, k: PointKey) -> Result<Arc<dyn Problem + Send + Sync>, String> {
        let config = self.point_config(k).map_err(|e| e.to_string())?;
        let (table, _) = crate::survey::cache::load_or_build(
            &config,
            &self.examples_maps,
            self.table_cache.as_deref(),
            |line| {
                if line.starts_with("warning") {
                    crate::say!("{line}");
                }
            },
        )
        .map_err(|e| format!("the point's measured table: {e}"))?;
        config
            .problem_with(Some(Arc::new(table)))
            .map_err(|e| format!("the measured table: {e}"))
    }
}
