//! The island model across processes on one host, over iceoryx2 shared
//! memory (cargo feature `iceoryx2`, on by default).
//!
//! The core (problem, GA, IRL) does not use this module: the coordinator
//! talks to its islands through the library's `Transport`, which
//! [`IceoryxTransport`] implements (`fuzzy_irl::irl::remote`); a worker
//! process runs [`run_worker`]
//! (or [`join_and_run_worker`] when started by hand).
//!
//! # Protocol
//! The messages are [`crate::messages`]; this backend only
//! carries them. Every service name starts with `fuzzy-irl/<run id>/`, so
//! two runs on one host never see each other's messages. All payloads are
//! byte slices holding bincode; no heap type lives in shared memory.
//! - `coord` (coordinator → workers): `CoordMsg::Prepare` has the workers
//!   get ready for the run's workload (learning: build their score tables
//!   before the first round; refining: check the rules, suite and
//!   settings); `CoordMsg::Start` carries a learning round, the covered
//!   mask, the configuration and evaluator, and which worker runs which
//!   island (island `k` on worker `k mod N`); `CoordMsg::Tasks` carries
//!   a share of other work to one worker (a refine generation's rule
//!   bases, a study's points, a measured table's look-aheads);
//!   `CoordMsg::Stop` ends the workers.
//! - `migrate` (worker ↔ worker): `Migration`s tagged with round and
//!   generation; each worker keeps those addressed to its islands.
//! - `result` (workers → coordinator): `WorkerMsg::Ready`, then per round
//!   a `ResultMsg`, the best rule of each of a worker's islands, or per
//!   share of tasks a `WorkerMsg::Answers` with their answers.
//!
//! Each pub-sub service has an event service beside it (`…-ev`); a sender
//! notifies after sending. A receiver's listener blocks on a thread of its
//! own ([`wakeups`]), which turns each wake-up into a token on a crossbeam
//! channel; the receiver's wait is a `select!` over those tokens, the stop
//! signal and a timeout (no busy loop), and it drains the subscriber after
//! each wake-up or timeout.
//! Every decoded message is checked (round, generation, island numbers,
//! genomes inside the grid); a bad one is dropped and logged, never applied.
//!
//! # Parts
//! The protocol (rounds, checks, migration routing, dead-worker re-runs) is
//! [`crate::remote`], shared by every backend; this module only
//! carries its bytes and watches processes.
//! - [`channel`]: a pub-sub service with its wake-up event, the run's three
//!   services, node creation and the services' limits (sized per run).
//! - [`link`]: [`IceoryxLink`], the generic protocol's `Link`.
//! - `wakeups`: a listener's wake-ups as a crossbeam channel.
//! - [`coordinator`]: [`IceoryxTransport`], the coordinator's side, and how
//!   it sees workers (node monitoring).
//! - [`worker`]: the worker's side, and how it sees the coordinator.
//! - [`cleanup`]: dead nodes, stale resources, what a run left behind.

pub mod channel;
pub mod cleanup;
pub mod coordinator;
pub mod link;
mod wakeups;
pub mod worker;

use crate::remote::RemoteError;

/// The iceoryx2 service variant of every port here: the thread-safe one,
/// so that a listener can block on its own thread ([`wakeups`]); its
/// shared memory is the same as `ipc`'s.
type Svc = iceoryx2::prelude::ipc_threadsafe::Service;

pub use crate::remote::{MAX_WORKERS, WorkerExit};
pub use channel::{prefix, publish_raw};
pub use cleanup::{Cleanup, clean_dead_nodes, leftovers};
pub use coordinator::IceoryxTransport;
pub use link::IceoryxLink;
pub use worker::{join_and_run_worker, run_worker};

/// iceoryx2's global configuration, loaded quietly (see [`quiet_logs`]).
fn config() -> &'static iceoryx2::config::Config {
    quiet_logs();
    iceoryx2::config::Config::global_config()
}

/// Loads iceoryx2's global configuration once per process without its
/// "No config file was loaded, a config with default values will be used"
/// warning (running on the defaults is how this project runs), then logs
/// iceoryx2's warnings and errors only, or what `IOX2_LOG_LEVEL` says.
/// Every use of iceoryx2 here goes through this function first.
fn quiet_logs() {
    use iceoryx2::prelude::{LogLevel, set_log_level, set_log_level_from_env_or};
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        set_log_level(LogLevel::Error);
        let _ = iceoryx2::config::Config::global_config();
        set_log_level_from_env_or(LogLevel::Warn);
    });
}

fn ice(e: impl std::fmt::Debug) -> RemoteError {
    RemoteError::Link(format!("iceoryx2: {e:?}"))
}
