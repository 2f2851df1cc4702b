//! How the learner runs a round on its islands: the [`Transport`] every
//! backend implements (in this process, [`InProcess`]; across processes
//! and hosts, the backends of [`crate::transport`]), its errors, what
//! a round starts from ([`RoundStart`]), and [`Fallback`], which moves a
//! run to another transport when the first has no island host left. The
//! core names nothing more of where islands live.

pub mod fallback;
pub mod in_process;

use serde::{Deserialize, Serialize};

use crate::coverage::CoverageMask;
use crate::ga::archipelago::IslandResult;

pub use fallback::Fallback;
pub use in_process::InProcess;

/// Starts a round: its number and the covered-example mask.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoundStart {
    /// Round number (the index of the rule being learned).
    pub round: u32,
    /// Examples covered by the rules committed so far.
    pub covered: CoverageMask,
}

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
