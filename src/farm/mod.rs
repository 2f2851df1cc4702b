//! Where a job's tasks run: the [`Job`] trait (what a worker is sent to
//! get ready, its tasks and answers, how one task is run) and the one
//! [`Farm`] that runs any job on this process's threads, on worker
//! processes (over whatever implements [`Workers`]: the transport's farm,
//! over iceoryx2 or Zenoh alike), and on the threads again for the tasks
//! left when every worker is gone.
//!
//! A task's answer is a function of the job and the task alone, so the
//! answers, and whatever is built from them, have the same bytes wherever
//! the tasks ran, in any order, with any number of threads or workers.
//! Refine's rule bases ([`crate::refine::RefineJob`]), a world table's
//! look-aheads ([`crate::survey::MeasureJob`]) and a study's points
//! ([`crate::study::StudyJob`]) are the jobs; learning rounds are not (an
//! island's work waits on its neighbours' migrants), and keep their own
//! protocol ([`crate::irl::rounds::Transport`]).
//!
//! The farm knows no stage: it sees a job through this trait, and a
//! worker sees it as bytes ([`PreparedJob`]).

use std::ops::ControlFlow;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::wire::{decode, encode};

#[cfg(test)]
pub(crate) mod testing;
mod threads;
mod worker;

pub use threads::on_threads;
pub use worker::prepare;
// The farm's wire side (what a worker process is handed, the encoded
// tasks and answers, the workers' trait) lives in the transport crate.
pub use crate::transport::farm::{
    Answer, CarryOn, JobKinds, OnAnswer, Payload, PreparedJob, Progress, Shares, WireJob, Workers,
    WorkersError,
};

/// Work made of independent tasks. The job itself (`Self`) is what a
/// worker is sent to get ready; [`Job::ready`] is what running its tasks
/// needs, built from it once per batch (on a worker, once per share).
pub trait Job: Serialize + DeserializeOwned + Sync {
    /// Its kind, in a worker's prepare ([`JobKinds`] finds it by this).
    const KIND: &'static str;
    /// What its tasks are, in messages ("rule bases", "points").
    const TASKS: &'static str;
    /// One task.
    type Task: Serialize + DeserializeOwned + Sync;
    /// One task's answer.
    type Answer: Serialize + DeserializeOwned + Send;
    /// What running the tasks needs, built from the job (a refinement's
    /// refiner, a suite's look-aheads).
    type Ready<'a>: Sync
    where
        Self: 'a;
    /// A thread's buffers, kept from one task to its next.
    type Scratch: Send;

    /// Checks the job and builds what running its tasks needs: why not, if
    /// it cannot be done.
    fn ready(&self) -> Result<Self::Ready<'_>, String>;

    /// A thread's fresh buffers.
    fn scratch(ready: &Self::Ready<'_>) -> Self::Scratch;

    /// Runs one task. `carry_on` may be asked, between steps of a long
    /// task, whether to go on (an error: stop, and fail the task with it).
    /// An error is the task's own failure: running it again would fail
    /// the same way.
    fn run(
        &self,
        ready: &Self::Ready<'_>,
        scratch: &mut Self::Scratch,
        task: &Self::Task,
        carry_on: &CarryOn<'_>,
    ) -> Result<Self::Answer, String>;

    /// How its tasks are handed to workers (one per worker thread at a
    /// time unless the job says otherwise).
    fn shares(&self) -> Shares {
        Shares::PerThread(1)
    }
}

/// The workers' workload of `job`: its kind and its encoding (what a
/// coordinator hands its workers to get ready before the first batch).
pub fn workload_of<J: Job>(
    job: &J,
) -> Result<crate::transport::messages::Workload, crate::wire::WireError> {
    Ok(crate::transport::messages::Workload::of_job(&wire_job(
        job,
    )?))
}

/// `job` as the workers get it: its kind, its encoding, how its tasks
/// are shared.
fn wire_job<J: Job>(job: &J) -> Result<WireJob, crate::wire::WireError> {
    Ok(WireJob {
        kind: J::KIND,
        spec: Payload(encode(job)?),
        shares: job.shares(),
    })
}

/// Why a job's batch did not finish.
#[derive(Debug, thiserror::Error)]
pub enum FarmError {
    /// A task failed (the first to).
    #[error("{0}")]
    TaskFailed(String),
    /// The job could not be got ready.
    #[error("{0}")]
    NotReady(String),
    /// The workers failed in another way than dying.
    #[error("the workers: {0}")]
    Workers(String),
    /// A stop signal.
    #[error("{}", crate::interrupt::INTERRUPTED)]
    Interrupted,
    /// The caller's `on_answer` said stop.
    #[error("stopped by the caller")]
    Stopped,
}

/// Where a run's jobs go: its workers while one is left, then this
/// process's threads (the current rayon pool).
pub struct Farm<'f> {
    workers: Option<&'f mut dyn Workers>,
    /// Told once, when the farm moves here, why and what is left.
    on_switch: Box<dyn FnMut(&str) + 'f>,
}

impl std::fmt::Debug for Farm<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Farm")
            .field("on_workers", &self.workers.is_some())
            .finish_non_exhaustive()
    }
}

impl Farm<'static> {
    /// A farm of this process's threads alone.
    pub fn here() -> Self {
        Farm {
            workers: None,
            on_switch: Box::new(|_| {}),
        }
    }
}

impl<'f> Farm<'f> {
    /// A farm of `workers`, then of this process's threads once every
    /// worker is gone; `on_switch` hears then, once, a sentence saying
    /// why and what is left ("…; the 12 rule bases left now run in the
    /// coordinator").
    pub fn on(workers: &'f mut dyn Workers, on_switch: impl FnMut(&str) + 'f) -> Self {
        Farm {
            workers: Some(workers),
            on_switch: Box::new(on_switch),
        }
    }

    /// Whether the farm still sends work to workers.
    pub fn on_workers(&self) -> bool {
        self.workers.is_some()
    }

    /// Runs `tasks` of `job` (`ready` is [`Job::ready`]'s, built here
    /// once); `on_answer` hears each answer as it comes, on one thread at
    /// a time, with its task's index (`Break` ends the batch:
    /// [`FarmError::Stopped`]). After a task fails no task is started;
    /// those under way are still heard, and the failure is returned.
    pub fn run<J: Job>(
        &mut self,
        job: &J,
        ready: &J::Ready<'_>,
        tasks: &[J::Task],
        mut on_answer: impl FnMut(usize, J::Answer, Progress) -> ControlFlow<()> + Send,
    ) -> Result<(), FarmError> {
        let mut answered = vec![false; tasks.len()];
        if let Some(workers) = self.workers.as_mut() {
            match on_workers(&mut **workers, job, tasks, &mut answered, &mut on_answer) {
                Err(WorkersError::NoWorkers(why)) => {
                    let left = answered.iter().filter(|a| !**a).count();
                    (self.on_switch)(&format!(
                        "{why}; the {left} {} left now run in the coordinator",
                        J::TASKS
                    ));
                    self.workers = None;
                }
                other => return other.map_err(FarmError::from),
            }
        }
        // A stop signal that did not end the process (a run that had
        // workers holds it open for a clean stop) ends the batch here too:
        // no task is started, and a long one stops at its next step.
        if crate::interrupt::requested() {
            return Err(FarmError::Interrupted);
        }
        let carry_on = || {
            if crate::interrupt::requested() {
                Err(crate::interrupt::INTERRUPTED.to_string())
            } else {
                Ok(())
            }
        };
        let left: Vec<usize> = (0..tasks.len()).filter(|&i| !answered[i]).collect();
        let mut first_error = None;
        let mut stopped = false;
        on_threads(
            job,
            ready,
            tasks,
            &left,
            &carry_on,
            |i, answer, progress| {
                if stopped {
                    return ControlFlow::Break(());
                }
                match answer {
                    Ok(a) => {
                        if on_answer(i, a, progress).is_break() {
                            stopped = true;
                            first_error.get_or_insert(FarmError::Stopped);
                            return ControlFlow::Break(());
                        }
                        match first_error {
                            Some(_) => ControlFlow::Break(()),
                            None => ControlFlow::Continue(()),
                        }
                    }
                    Err(why) => {
                        first_error.get_or_insert(FarmError::TaskFailed(why));
                        ControlFlow::Break(())
                    }
                }
            },
        );
        if crate::interrupt::requested() {
            return Err(FarmError::Interrupted);
        }
        match first_error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The answers to `tasks` of `job`, in order ([`Self::run`]).
    pub fn map<J: Job>(
        &mut self,
        job: &J,
        ready: &J::Ready<'_>,
        tasks: &[J::Task],
    ) -> Result<Vec<J::Answer>, FarmError> {
        let mut out: Vec<Option<J::Answer>> =
            std::iter::repeat_with(|| None).take(tasks.len()).collect();
        self.run(job, ready, tasks, |i, a, _| {
            out[i] = Some(a);
            ControlFlow::Continue(())
        })?;
        out.into_iter()
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| FarmError::Workers(format!("some of the {} left unanswered", J::TASKS)))
    }
}

impl From<WorkersError> for FarmError {
    fn from(e: WorkersError) -> Self {
        match e {
            WorkersError::NoWorkers(why) | WorkersError::Transport(why) => FarmError::Workers(why),
            WorkersError::Interrupted => FarmError::Interrupted,
            WorkersError::TaskFailed(why) => FarmError::TaskFailed(why),
            WorkersError::Stopped => FarmError::Stopped,
        }
    }
}

/// Runs `tasks` of `job` on `workers`, marking in `answered` each one
/// heard.
fn on_workers<J: Job>(
    workers: &mut dyn Workers,
    job: &J,
    tasks: &[J::Task],
    answered: &mut [bool],
    on_answer: &mut impl FnMut(usize, J::Answer, Progress) -> ControlFlow<()>,
) -> Result<(), WorkersError> {
    let bad = |e: crate::wire::WireError| WorkersError::Transport(e.to_string());
    let wire = wire_job(job).map_err(bad)?;
    let payloads = tasks
        .iter()
        .map(|t| encode(t).map(Payload))
        .collect::<Result<Vec<_>, _>>()
        .map_err(bad)?;
    let mut undecodable = None;
    let r = workers.farm(
        &wire,
        &payloads,
        &mut |i, bytes, progress| match decode::<J::Answer>(bytes) {
            Ok(a) => {
                answered[i as usize] = true;
                on_answer(i as usize, a, progress)
            }
            Err(e) => {
                undecodable = Some(e);
                ControlFlow::Break(())
            }
        },
    );
    match undecodable {
        Some(e) => Err(WorkersError::Transport(format!(
            "a worker's answer to one of the {}: {e}",
            J::TASKS
        ))),
        None => r,
    }
}

#[cfg(test)]
mod tests;
