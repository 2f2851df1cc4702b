//! Where a generation's rule bases are driven: the `EvaluationPool`
//! trait, this process's pool (`InProcessPool`), and `FallbackPool`, which
//! moves a refinement to another pool when the first has no worker left.

use super::*;

/// Where the rule bases of a generation are driven: in this process
/// ([`InProcessPool`]) or on worker processes (the remote transport's
/// pool). Every genome is evaluated alone, so the answer never depends on
/// the pool.
pub trait EvaluationPool {
    /// The objectives of each candidate, in order, on `refiner`'s trial
    /// ([`Refiner::evaluate_candidate`]).
    fn evaluate(
        &mut self,
        refiner: &Refiner<'_>,
        candidates: &[Candidate],
    ) -> Result<Vec<Objectives>, RefineError>;
}

/// Evaluates on the rayon pool of this process, one genome per task.
#[derive(Debug, Default, Clone, Copy)]
pub struct InProcessPool;

impl EvaluationPool for InProcessPool {
    fn evaluate(
        &mut self,
        refiner: &Refiner<'_>,
        candidates: &[Candidate],
    ) -> Result<Vec<Objectives>, RefineError> {
        Ok(candidates
            .par_iter()
            .map(|c| refiner.evaluate_candidate(c))
            .collect())
    }
}

/// Uses `first` until it has no worker left, then `second` for the rest
/// of the run (the answer is the same); `switched` is told once, why.
#[derive(Debug)]
pub struct FallbackPool<A, B, F> {
    first: Option<A>,
    second: B,
    switched: F,
}

impl<A, B, F: FnMut(&str)> FallbackPool<A, B, F> {
    /// `first`, then `second`.
    pub fn new(first: A, second: B, switched: F) -> Self {
        Self {
            first: Some(first),
            second,
            switched,
        }
    }

    /// The first pool, while it is in use.
    pub fn first(&mut self) -> Option<&mut A> {
        self.first.as_mut()
    }
}

impl<A: EvaluationPool, B: EvaluationPool, F: FnMut(&str)> EvaluationPool
    for FallbackPool<A, B, F>
{
    fn evaluate(
        &mut self,
        refiner: &Refiner<'_>,
        candidates: &[Candidate],
    ) -> Result<Vec<Objectives>, RefineError> {
        if let Some(first) = &mut self.first {
            match first.evaluate(refiner, candidates) {
                Err(RefineError::NoWorkers(why)) => {
                    (self.switched)(&why);
                    self.first = None;
                }
                other => return other,
            }
        }
        if crate::interrupt::requested() {
            return Err(RefineError::Workers(crate::interrupt::INTERRUPTED.into()));
        }
        self.second.evaluate(refiner, candidates)
    }
}
