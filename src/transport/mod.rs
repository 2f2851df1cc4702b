//! How the coordinator reaches its islands.
//!
//! A [`Transport`] runs one IRL round on all K islands and returns their
//! results. The coordinator knows nothing else about where islands live:
//! [`InProcess`] runs them on the rayon pool of this process; the
//! iceoryx2 implementation (crate `workers/`) runs them in worker
//! processes; a networked one can run them on other hosts. Messages are
//! plain serialisable values ([`messages`]), so no implementation needs
//! shared memory or a single host.

pub mod messages;

use crate::config::Config;
use crate::eval::Evaluator;
use crate::ga::archipelago::{IslandResult, RoundSpec, ring_exchange, run_islands};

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
}

/// Runs rounds of the island model.
pub trait Transport {
    /// Runs round `start.round` on every island against `start.covered` and
    /// returns one result per island, in island order.
    fn run_round(&mut self, start: &RoundStart) -> Result<Vec<IslandResult>, TransportError>;
}

/// All islands in this process, on the current rayon pool.
#[derive(Debug)]
pub struct InProcess<'a> {
    eval: &'a Evaluator,
    config: &'a Config,
}

impl<'a> InProcess<'a> {
    /// A transport that evolves `config.islands.count` islands over `eval`.
    pub fn new(eval: &'a Evaluator, config: &'a Config) -> Self {
        Self { eval, config }
    }
}

impl Transport for InProcess<'_> {
    fn run_round(&mut self, start: &RoundStart) -> Result<Vec<IslandResult>, TransportError> {
        let view = self.eval.view(&start.covered);
        let k = self.config.islands.count as u32;
        let spec = RoundSpec {
            seed: self.config.seed,
            round: start.round,
            view: &view,
            ga: &self.config.ga,
            islands: &self.config.islands,
        };
        let ids: Vec<u32> = (0..k).collect();
        run_islands(self.eval, spec, &ids, |_, out| {
            Ok::<_, TransportError>(ring_exchange(k, out))
        })
    }
}
