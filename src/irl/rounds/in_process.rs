//! All islands in this process, on the current rayon pool.

use super::{RoundStart, Transport, TransportError};
use crate::config::Config;
use crate::fitness::Evaluator;
use crate::fitness::RoundView;
use crate::ga::archipelago::{IslandResult, RoundSpec, ring_exchange, run_islands};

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
        let spec = round_spec(self.config, start.round, &view);
        let ids: Vec<u32> = (0..k).collect();
        run_islands(self.eval, spec, &ids, |_, out| {
            Ok::<_, TransportError>(ring_exchange(k, out))
        })
    }
}

/// The round `round` of the run of `config` over the uncovered examples
/// `view`: what every island of it, wherever it runs, is a function of.
pub(crate) fn round_spec<'a>(config: &'a Config, round: u32, view: &'a RoundView) -> RoundSpec<'a> {
    RoundSpec {
        seed: config.seed,
        round,
        view,
        ga: &config.ga,
        islands: &config.islands,
    }
}
