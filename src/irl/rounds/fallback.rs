//! A transport that falls back to another when the first has no island
//! host left.

use super::{RoundStart, Transport, TransportError};
use crate::ga::archipelago::IslandResult;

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
        if crate::interrupt::requested() {
            // The primary held the run open for a clean stop; the local
            // rounds must not carry it on.
            return Err(TransportError::Io(crate::interrupt::INTERRUPTED.into()));
        }
        self.local.run_round(start)
    }

    fn close(&mut self) -> Result<(), TransportError> {
        self.primary.close()
    }

    fn messaging_s_per_round(&self) -> Option<f64> {
        self.primary.messaging_s_per_round()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coverage::CoverageMask;
    use crate::fitness::{Evaluator, EvaluatorKind};
    use crate::irl::rounds::InProcess;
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
        let eval = Evaluator::build(problem.clone(), 0.5, EvaluatorKind::Scan).unwrap();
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
