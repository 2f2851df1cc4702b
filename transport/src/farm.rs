//! The farm's wire side, as a worker process and the coordinator's
//! transport see it: a job as its kind and bytes ([`WireJob`]), its tasks
//! and answers as bytes ([`Payload`], [`Answer`]), the coordinator's
//! [`Workers`], and a worker's [`PreparedJob`] by its kind
//! ([`JobKinds`]). What a job is and how its tasks run here is the
//! caller's (the library's `farm`).

use std::ops::ControlFlow;

use serde::{Deserialize, Serialize};

/// Asked between a long task's steps whether to go on (the library's `farm::Job::run`).
pub type CarryOn<'c> = dyn Fn() -> Result<(), String> + Sync + 'c;

/// How a job's tasks are handed to workers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Shares {
    /// Short tasks (a rule base's runs, a look-ahead): each worker gets
    /// this many per thread it has, the next share as soon as it answers;
    /// a share gone too long without its answer goes back to the queue
    /// for whoever is free, and a batch has the round timeout.
    PerThread(u32),
    /// Long tasks that use every thread of a worker (a study's point): one
    /// per worker at a time, no batch timeout; a point gone long without
    /// its answer is asked of the same worker again, which answers it
    /// from what it did, so a point is never done twice for a stall.
    OneAtATime,
}

/// Where a batch stands, told with each answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Tasks answered.
    pub done: usize,
    /// Tasks running now.
    pub running: usize,
    /// Tasks in the batch.
    pub total: usize,
}

/// An encoded task or answer.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Payload(#[serde(with = "serde_bytes")] pub Vec<u8>);

/// A worker's answer to one task, as sent.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Answer {
    /// The encoded answer.
    Done(Payload),
    /// The task failed, and would fail again the same way: why. The
    /// batch ends with this error, as it would in one process.
    Failed(String),
}

/// A job as the workers get it: its kind, its encoding, how to share it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireJob {
    /// The job's kind (`farm::Job::KIND` in the library).
    pub kind: &'static str,
    /// The job, encoded.
    pub spec: Payload,
    /// How its tasks are shared (`farm::Job::shares`).
    pub shares: Shares,
}

/// Why a batch on workers ended before all its answers.
#[derive(Debug, thiserror::Error)]
pub enum WorkersError {
    /// Every worker is gone (the farm runs what is left here).
    #[error("{0}")]
    NoWorkers(String),
    /// A stop signal.
    #[error("{}", crate::interrupt::INTERRUPTED)]
    Interrupted,
    /// A task failed on its worker.
    #[error("{0}")]
    TaskFailed(String),
    /// The caller's `on_answer` said stop.
    #[error("stopped by the caller")]
    Stopped,
    /// The workers' transport failed.
    #[error("{0}")]
    Transport(String),
}

/// What hears each encoded answer of a batch on workers, with its task's
/// index and the batch's progress (`Break` ends the batch).
pub type OnAnswer<'a> = dyn FnMut(u32, &[u8], Progress) -> ControlFlow<()> + 'a;

/// Worker processes that run a job's encoded tasks: the transport's farm.
pub trait Workers {
    /// Has the workers do `tasks` of `job` (getting them ready for it
    /// first if they are not); `on_answer` hears each answer as it comes,
    /// with the batch's progress (`Break` ends the batch:
    /// [`WorkersError::Stopped`]).
    fn farm(
        &mut self,
        job: &WireJob,
        tasks: &[Payload],
        on_answer: &mut OnAnswer<'_>,
    ) -> Result<(), WorkersError>;
}

/// A job a worker got ready for, seen as bytes in and bytes out.
pub trait PreparedJob: Send + Sync {
    /// The job's kind (`farm::Job::KIND` in the library).
    fn kind(&self) -> &'static str;

    /// Runs the tasks of a share, `(index in the batch, encoded task)`,
    /// on this process's threads: each one's answer, or its failure
    /// ([`Answer::Failed`]). An error is the share's: a task that does not
    /// decode, or a job that cannot be got ready.
    fn run_share(
        &self,
        tasks: &[(u32, &Payload)],
        carry_on: &CarryOn<'_>,
    ) -> Result<Vec<(u32, Answer)>, String>;
}

/// The jobs a worker can do: the [`PreparedJob`] of a job's kind and
/// bytes (`Err`: an unknown kind, or a job that does not decode or cannot
/// be got ready). The library's is `fuzzy_irl::jobs::prepare`.
pub type JobKinds = fn(kind: &str, spec: &[u8]) -> Result<Box<dyn PreparedJob>, String>;
