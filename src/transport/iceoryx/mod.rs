//! The island model across processes on one host, over iceoryx2 shared
//! memory (cargo feature `iceoryx2`, on by default).
//!
//! The core (problem, GA, IRL) does not use this module: the coordinator
//! talks to its islands through [`crate::transport::Transport`], which
//! [`IceoryxTransport`] implements; a worker process runs [`run_worker`]
//! (or [`join_and_run_worker`] when started by hand).
//!
//! # Protocol
//! The messages are [`crate::transport::messages`]; this backend only
//! carries them. Every service name starts with `fuzzy-irl/<run id>/`, so
//! two runs on one host never see each other's messages. All payloads are
//! byte slices holding bincode; no heap type lives in shared memory.
//! - `coord` (coordinator → workers): `CoordMsg::Prepare` has the workers
//!   build their score tables before the first round; `CoordMsg::Start`
//!   carries the round, the covered mask, the configuration and evaluator,
//!   and which worker runs which island (island `k` on worker `k mod N`);
//!   `CoordMsg::Stop` ends the workers.
//! - `migrate` (worker ↔ worker): `Migration`s tagged with round and
//!   generation; each worker keeps those addressed to its islands.
//! - `result` (workers → coordinator): `WorkerMsg::Ready`, then per round
//!   a `ResultMsg`, the best rule of each of a worker's islands.
//!
//! Each pub-sub service has an event service beside it (`…-ev`); a sender
//! notifies after sending and a receiver blocks in `Listener::timed_wait`
//! (no busy loop), draining the subscriber after each wake-up or timeout.
//! Every decoded message is checked (round, generation, island numbers,
//! genomes inside the grid); a bad one is dropped and logged, never applied.
//!
//! # Parts
//! - [`channel`]: a pub-sub service with its wake-up event, the run's three
//!   services, node creation and the fixed service limits.
//! - [`coordinator`]: [`IceoryxTransport`], the coordinator's side.
//! - [`worker`]: the worker loop.
//! - [`cleanup`]: dead nodes, stale resources, what a run left behind.

pub mod channel;
pub mod cleanup;
pub mod coordinator;
pub mod worker;

use crate::transport::TransportError;

pub use channel::{MAX_WORKERS, prefix, publish_raw};
pub use cleanup::{Cleanup, clean_dead_nodes, leftovers};
pub use coordinator::IceoryxTransport;
pub use worker::{WorkerExit, join_and_run_worker, run_worker};

/// Errors of the iceoryx2 transport.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// An iceoryx2 call failed.
    #[error("iceoryx2: {0}")]
    Iceoryx(String),
    /// A message could not be encoded.
    #[error("message: {0}")]
    Message(String),
    /// Waited too long.
    #[error("timed out after {seconds:.1} s waiting for {what}")]
    Timeout {
        /// What was awaited.
        what: String,
        /// How long.
        seconds: f64,
    },
    /// The configuration sent by the coordinator cannot be used.
    #[error("bad setup: {0}")]
    Setup(String),
    /// The coordinator process is gone.
    #[error("the coordinator is gone")]
    CoordinatorGone,
    /// A newer message from the coordinator ends the round in progress.
    #[error("superseded by a newer start")]
    Superseded,
    /// Every worker of the run is gone.
    #[error("every worker has died")]
    NoWorkers,
}

impl From<IpcError> for TransportError {
    fn from(e: IpcError) -> Self {
        match e {
            IpcError::Timeout { what, seconds } => TransportError::Timeout { what, seconds },
            IpcError::NoWorkers => TransportError::Unavailable(IpcError::NoWorkers.to_string()),
            other => TransportError::Io(other.to_string()),
        }
    }
}

fn ice(e: impl std::fmt::Debug) -> IpcError {
    IpcError::Iceoryx(format!("{e:?}"))
}
