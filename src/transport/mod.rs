//! How the coordinator reaches its islands.
//!
//! A [`Transport`] runs one IRL round on all K islands and returns their
//! results. The coordinator knows nothing else about where islands live:
//! - [`in_process`]: [`InProcess`] runs them on the rayon pool of this process;
//! - [`remote`]: the island model across processes for any backend that
//!   carries bytes (the coordinator's [`remote::RemoteTransport`], the
//!   worker loop); `iceoryx` (cargo feature `iceoryx2`) is its backend
//!   for worker processes on this host, over shared memory;
//! - [`fallback`]: [`Fallback`] moves a run to another transport when the
//!   first has no island host left.
//!
//! Messages are plain serialisable values ([`messages`]), the same for
//! every backend, so no implementation needs shared memory or a single
//! host; [`supervise`] starts, watches and ends local worker processes for
//! any backend.

#[cfg(feature = "zenoh")]
pub mod auth;
pub mod fallback;
#[cfg(feature = "iceoryx2")]
pub mod iceoryx;
pub mod in_process;
pub mod messages;
pub mod remote;
pub mod supervise;
#[cfg(feature = "iceoryx2")]
pub mod worker_cli;
#[cfg(feature = "zenoh")]
pub mod zenoh;

use crate::ga::archipelago::IslandResult;

pub use fallback::Fallback;
pub use in_process::InProcess;
pub use messages::RoundStart;

/// Errors a transport can report to the coordinator.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// Islands did not answer in time.
    #[error("timed out after {seconds} s waiting for {what}")]
    Timeout {
        /// What was awaited.
        what: String,
        /// How long.
        seconds: f64,
    },
    /// A peer broke the protocol.
    #[error("protocol error: {0}")]
    Protocol(String),
    /// The transport's own machinery failed.
    #[error("transport failure: {0}")]
    Io(String),
    /// No island host is left (every worker is gone); another transport
    /// can take over the run (see [`Fallback`]).
    #[error("no island host is left: {0}")]
    Unavailable(String),
}

/// Runs rounds of the island model.
pub trait Transport {
    /// Runs round `start.round` on every island against `start.covered` and
    /// returns one result per island, in island order.
    fn run_round(&mut self, start: &RoundStart) -> Result<Vec<IslandResult>, TransportError>;

    /// Ends the run: tells remote islands' hosts to stop. Called once,
    /// after the last round; a failure is only reported.
    fn close(&mut self) -> Result<(), TransportError> {
        Ok(())
    }

    /// Mean time per round spent moving messages rather than evolving
    /// (`None` for a transport without messaging).
    fn messaging_s_per_round(&self) -> Option<f64> {
        None
    }
}
