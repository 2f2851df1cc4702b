//! The island model across processes, written once for every backend that
//! carries bytes between a coordinator and its workers: the coordinator's
//! side ([`RemoteTransport`]) and the
//! worker loop ([`worker::serve`], [`worker::join`]), which hands a
//! round to its [`rounds::PreparedRounds`].
//!
//! A backend implements [`Link`] (send, drain and wait on the run's three
//! channels) and, per role, [`CoordinatorLink`] (how many workers listen,
//! which are alive) or [`WorkerLink`] (whether the coordinator is alive).
//! The protocol itself (the [`crate::messages`] types, their
//! checks, the assignment of islands, migration routing, re-running a round
//! when a worker dies) lives here, so every backend keeps the same promises.
//!
//! Channels:
//! - [`Channel::Coord`] (coordinator → workers): prepare, start, stop,
//!   welcome;
//! - [`Channel::Migrate`] (worker ↔ worker): migrants tagged with round,
//!   generation and the start's digest;
//! - [`Channel::Result`] (workers → coordinator): hello, ready, results.

pub mod coordinator;
pub mod rounds;
pub mod worker;

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::messages::{decode, encode};

pub use coordinator::RemoteTransport;
pub use worker::WorkerExit;

/// Largest score tables a coordinator sends with its prepare
/// ([`crate::messages::CoordMsg::Prepare`]) over a transport
/// that may reach other hosts (Zenoh), bytes: the `scan` evaluator's 2.7 MB
/// for the paper's grid go, the `grid` evaluator's 52 MB do not (over a
/// 1 Gbit/s link they would take longer than a worker takes to build
/// them), so remote `grid` workers build their own.
pub const MAX_TABLES_BYTES: usize = 8 << 20;

/// Largest message a worker or the coordinator sends, bytes: 1 MiB, or that
/// beside a prepare's tables.
pub const MAX_MESSAGE_BYTES: usize = MAX_TABLES_BYTES + (1 << 20);

/// Most workers a run may have.
pub const MAX_WORKERS: u32 = 60;

/// The three channels of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// Coordinator → workers.
    Coord,
    /// Worker ↔ worker.
    Migrate,
    /// Workers → coordinator.
    Result,
}

impl Channel {
    /// The channel's name (a suffix of the backend's service or key names).
    pub fn name(self) -> &'static str {
        match self {
            Self::Coord => "coord",
            Self::Migrate => "migrate",
            Self::Result => "result",
        }
    }
}

/// Errors of the island model across processes.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError {
    /// The backend failed (its own message).
    #[error("{0}")]
    Link(String),
    /// A message could not be encoded or sent.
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
    /// A worker could not do a task, and no other would do better (see
    /// [`crate::farm::Answer::Failed`]).
    #[error("a worker could not do its task: {0}")]
    TaskFailed(String),
    /// Every worker of the run is gone.
    #[error("every worker has died")]
    NoWorkers,
    /// Whoever farmed the batch stopped it (it could not use an answer).
    #[error("the batch was stopped by its caller")]
    Stopped,
    /// A stop was asked for (a signal: see [`crate::interrupt`]).
    #[error("{}", crate::interrupt::INTERRUPTED)]
    Interrupted,
    /// A worker started by hand reached the run's link but no coordinator
    /// admitted it in time: none is running under that run id, or it
    /// drops this worker's messages (another key).
    #[error(
        "timed out after {seconds:.1} s waiting for a coordinator of run {run} to admit this worker"
    )]
    NotAdmitted {
        /// The run id asked for.
        run: String,
        /// How long.
        seconds: f64,
    },
}

/// One process's end of a run's channels.
pub trait Link {
    /// Sends one message's bytes on `channel` and wakes its receivers.
    fn send_bytes(&self, channel: Channel, bytes: &[u8]) -> Result<(), RemoteError>;

    /// Every message waiting on `channel` for this process, oldest first.
    fn receive_bytes(&self, channel: Channel) -> Result<Vec<Vec<u8>>, RemoteError>;

    /// Blocks until something may have arrived on `channel`, or `timeout`
    /// passes (no busy loop).
    fn wait(&self, channel: Channel, timeout: Duration) -> Result<(), RemoteError>;

    /// Encodes `msg` and sends it on `channel`.
    fn send<T: Serialize>(&self, channel: Channel, msg: &T) -> Result<(), RemoteError>
    where
        Self: Sized,
    {
        let bytes = encode(msg).map_err(|e| RemoteError::Message(e.to_string()))?;
        if bytes.len() > MAX_MESSAGE_BYTES {
            return Err(RemoteError::Message(format!(
                "message of {} bytes exceeds {MAX_MESSAGE_BYTES}",
                bytes.len()
            )));
        }
        self.send_bytes(channel, &bytes)
    }

    /// Decodes every waiting message on `channel`; undecodable ones are
    /// logged (as `who`) and dropped.
    fn drain<T: Serialize + for<'de> Deserialize<'de>>(
        &self,
        channel: Channel,
        who: &str,
    ) -> Result<Vec<T>, RemoteError>
    where
        Self: Sized,
    {
        let mut out = Vec::new();
        for bytes in self.receive_bytes(channel)? {
            match decode::<T>(&bytes) {
                Ok(m) => out.push(m),
                Err(e) => report_dropped(who, bytes.len(), &e),
            }
        }
        Ok(out)
    }
}

/// A loop's periodic check (the coordinator's look at its workers, a
/// worker's at its coordinator): [`Every::due`] once per period, and
/// [`Every::next`] the latest its loop's wait may end.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Every {
    period: Duration,
    next: Instant,
}

impl Every {
    /// A check due `period` from now, then every `period`.
    pub(crate) fn new(period: Duration) -> Self {
        Self {
            period,
            next: Instant::now() + period,
        }
    }

    /// Whether the check is due; if so, the next is a period from now.
    pub(crate) fn due(&mut self) -> bool {
        let now = Instant::now();
        if now < self.next {
            return false;
        }
        self.next = now + self.period;
        true
    }

    /// When the check is due next.
    pub(crate) fn next(&self) -> Instant {
        self.next
    }
}

/// The wait of every backend whose arrivals come on a crossbeam channel
/// (Zenoh's samples, iceoryx2's wake-ups): blocks until `arrivals` yields
/// one, `timeout` passes or, on `channel`'s wait by the coordinator, a stop
/// is asked for ([`crate::interrupt::stopped`]), and gives what arrived,
/// if anything. `Err` if `arrivals` is disconnected.
///
/// Only the coordinator's wait (on [`Channel::Result`]) selects on the
/// stop, with no exception for a stop asked for before the wait began: it
/// looks at [`crate::interrupt::requested`] right after, so a signal that
/// comes between that look and this wait ends the wait at once, not at
/// its timeout. A worker's loops do not look at the stop (a worker process
/// ends at its signal; in a coordinator's process, its workers end at the
/// coordinator's stop message), and would spin on a stop already asked for.
#[cfg_attr(not(feature = "iceoryx2"), allow(dead_code))]
pub(crate) fn select_arrival<T>(
    channel: Channel,
    arrivals: &crossbeam_channel::Receiver<T>,
    timeout: Duration,
) -> Result<Option<T>, crossbeam_channel::RecvError> {
    let stop = if channel == Channel::Result {
        crate::interrupt::stopped()
    } else {
        crossbeam_channel::never()
    };
    crossbeam_channel::select! {
        recv(arrivals) -> got => got.map(Some),
        recv(stop) -> _ => Ok(None),
        recv(crossbeam_channel::after(timeout)) -> _ => Ok(None),
    }
}

/// Says that an undecodable message was dropped: the first
/// [`DROPS_REPORTED`] of this process one by one, then every 1000th with
/// the count, so a flood of garbage cannot flood the log.
fn report_dropped(who: &str, len: usize, e: &crate::messages::MessageError) {
    static DROPPED: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    match count_drop(&DROPPED) {
        DropLine::Full => crate::say!("{who}: dropped a bad message ({len} bytes): {e}"),
        DropLine::Count(n) => {
            crate::say!("{who}: dropped {n} bad messages so far (the last: {len} bytes, {e})");
        }
        DropLine::Quiet => {}
    }
}

/// The log line a dropped message gets (see [`count_drop`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DropLine {
    /// One of the first [`DROPS_REPORTED`]: said in full.
    Full,
    /// Every 1000th after them: the count so far.
    Count(u64),
    /// Otherwise nothing.
    Quiet,
}

/// Counts one more dropped message on `counter` and says how to log it,
/// so that a flood of bad messages can neither flood a log nor block a
/// process whose stderr is a pipe read slowly.
pub(crate) fn count_drop(counter: &std::sync::atomic::AtomicU64) -> DropLine {
    crate::fault::crash_if_worker_drops();
    DROPPED_IN_ALL.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let n = counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
    if n <= DROPS_REPORTED {
        DropLine::Full
    } else if n.is_multiple_of(1000) {
        DropLine::Count(n)
    } else {
        DropLine::Quiet
    }
}

/// Every message this process dropped through [`count_drop`] (undecodable,
/// unauthenticated, replayed), whatever its counter.
static DROPPED_IN_ALL: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// How many messages this process has dropped as undecodable,
/// unauthenticated or replayed (said at the end of a coordinator's run
/// and of a worker's life when not 0).
pub fn dropped_in_all() -> u64 {
    DROPPED_IN_ALL.load(std::sync::atomic::Ordering::Relaxed)
}

/// How many dropped messages a process reports one by one.
pub const DROPS_REPORTED: u64 = 20;

/// Who a worker is: its process id, and for a worker that joined by hand
/// the nonce of its hello. Process ids repeat across hosts (and every
/// worker in its own container may be pid 1), so a backend whose workers
/// may live on other hosts tells them apart by the nonce.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WorkerId {
    /// The worker's process id, as it said in its hello (in its own pid
    /// namespace).
    pub pid: u32,
    /// The nonce of its hello; `None` for a worker this coordinator
    /// started itself (on this host, so its pid is enough).
    pub nonce: Option<u64>,
}

/// The coordinator's end: who is there.
pub trait CoordinatorLink: Link {
    /// Workers listening on the run's coordinator channel now.
    fn connected_workers(&self) -> usize;

    /// Per worker, whether it is still alive.
    fn workers_alive(&self, workers: &[WorkerId]) -> Vec<bool>;

    /// Per worker, whether its process is stopped (SIGSTOP, or a
    /// debugger) as far as this host can tell; a backend whose workers run
    /// elsewhere says no (it finds them by their lease).
    fn workers_stopped(&self, workers: &[WorkerId]) -> Vec<bool> {
        vec![false; workers.len()]
    }

    /// Told once a worker was found dead (a backend may clean up after it).
    fn worker_died(&self) {}

    /// How many times so far a worker's link went down, even if it came
    /// back at once: what was in flight on it may be lost. A backend whose
    /// links cannot drop messages says 0. A round (or a share of a batch)
    /// under way when this count rises is sent again.
    fn links_lost(&self) -> u64 {
        0
    }
}

/// A worker's end: whether its coordinator is there.
pub trait WorkerLink: Link {
    /// Whether the run's coordinator process is alive now.
    fn coordinator_alive(&self) -> bool;

    /// The nonce this worker's hello must carry, when the backend already
    /// published it (Zenoh names the worker's liveliness token with it, so
    /// the coordinator can watch the very worker it admitted); `None`: the
    /// join draws a fresh one.
    fn join_nonce(&self) -> Option<u64> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropped_messages_are_logged_in_full_then_every_thousandth() {
        let counter = std::sync::atomic::AtomicU64::new(0);
        let lines: Vec<(u64, DropLine)> = (1..=3000)
            .map(|n| (n, count_drop(&counter)))
            .filter(|(_, l)| *l != DropLine::Quiet)
            .collect();
        let mut expected: Vec<(u64, DropLine)> =
            (1..=DROPS_REPORTED).map(|n| (n, DropLine::Full)).collect();
        expected.extend([1000, 2000, 3000].map(|n| (n, DropLine::Count(n))));
        assert_eq!(lines, expected);
    }
}
