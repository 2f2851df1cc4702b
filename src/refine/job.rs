//! A refinement's rule bases as a farmed job ([`crate::farm::Job`]): the
//! job is the [`RefineJob`], ready as its [`Refiner`]; a task is a
//! [`Candidate`], its answer the rule base's [`Objectives`].

use super::*;
use crate::farm::{CarryOn, Job, Shares};

impl Job for RefineJob {
    const KIND: &'static str = "refine";
    const TASKS: &'static str = "rule bases";
    type Task = Candidate;
    type Answer = Objectives;
    type Ready<'a> = Refiner<'a>;
    type Scratch = ();

    fn ready(&self) -> Result<Refiner<'_>, String> {
        self.refiner("<coordinator's rules>")
            .map_err(|e| e.to_string())
    }

    fn scratch(_: &Refiner<'_>) {}

    fn run(
        &self,
        refiner: &Refiner<'_>,
        (): &mut (),
        candidate: &Candidate,
        _: &CarryOn<'_>,
    ) -> Result<Objectives, String> {
        if !refiner.accepts(&candidate.genome) {
            return Err("a rule base that does not fit the refinement".into());
        }
        Ok(refiner.evaluate_candidate(candidate))
    }

    /// A rule base's runs take a thread about a second: one per thread.
    fn shares(&self) -> Shares {
        Shares::PerThread(1)
    }
}
