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
use crate::fitness::Evaluator;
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

/// Runs rounds through `primary` until it reports
/// [`TransportError::Unavailable`], then through `local` for the rest of
/// the run. The round that failed is run again from its start, which gives
/// the same answer because an island's work depends only on (seed, round,
/// island, mask).
pub struct Fallback<'a, P, L> {
    primary: P,
    local: L,
    fallen_back: bool,
    on_switch: Box<dyn FnMut(&str) + 'a>,
}

impl<P: std::fmt::Debug, L: std::fmt::Debug> std::fmt::Debug for Fallback<'_, P, L> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fallback")
            .field("primary", &self.primary)
            .field("local", &self.local)
            .field("fallen_back", &self.fallen_back)
            .finish_non_exhaustive()
    }
}

impl<'a, P, L> Fallback<'a, P, L> {
    /// `primary` first, `local` once it is unavailable; `on_switch` is
    /// told why, once, when that happens.
    pub fn new(primary: P, local: L, on_switch: impl FnMut(&str) + 'a) -> Self {
        Self {
            primary,
            local,
            fallen_back: false,
            on_switch: Box::new(on_switch),
        }
    }

    /// The primary transport.
    pub fn primary(&self) -> &P {
        &self.primary
    }

    /// Whether the run has moved to the local transport.
    pub fn fallen_back(&self) -> bool {
        self.fallen_back
    }
}

impl<P: Transport, L: Transport> Transport for Fallback<'_, P, L> {
    fn run_round(&mut self, start: &RoundStart) -> Result<Vec<IslandResult>, TransportError> {
        if !self.fallen_back {
            match self.primary.run_round(start) {
                Err(TransportError::Unavailable(why)) => {
                    self.fallen_back = true;
                    (self.on_switch)(&why);
                }
                other => return other,
            }
        }
        self.local.run_round(start)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coverage::CoverageMask;
    use crate::fitness::EvaluatorKind;
    use crate::problem::toy::Toy;

    /// Answers `ok` rounds through the inner transport, then is unavailable.
    struct Dies<T> {
        inner: T,
        ok: u32,
    }

    impl<T: Transport> Transport for Dies<T> {
        fn run_round(&mut self, start: &RoundStart) -> Result<Vec<IslandResult>, TransportError> {
            if self.ok == 0 {
                return Err(TransportError::Unavailable("test".into()));
            }
            self.ok -= 1;
            self.inner.run_round(start)
        }
    }

    #[test]
    fn fallback_takes_over_with_the_same_answers_and_says_so_once() {
        let problem = Toy::new();
        let mut config = crate::fitness::tests::small_config();
        config.islands.count = 2;
        let eval = Evaluator::build(&problem, 0.5, EvaluatorKind::Scan).unwrap();
        let mut reference = InProcess::new(&eval, &config);
        let mut switches = Vec::new();
        let mut fb = Fallback::new(
            Dies {
                inner: InProcess::new(&eval, &config),
                ok: 1,
            },
            InProcess::new(&eval, &config),
            |why: &str| switches.push(why.to_string()),
        );
        for round in 0..3 {
            let start = RoundStart {
                round,
                covered: CoverageMask::new(eval.examples().len()),
            };
            assert_eq!(
                fb.run_round(&start).unwrap(),
                reference.run_round(&start).unwrap()
            );
            assert_eq!(fb.fallen_back(), round > 0);
        }
        drop(fb);
        assert_eq!(switches, vec!["test".to_string()]);
    }
}
