//! The `scan` evaluator: visits the examples one by one. Works for any
//! example set; the reference the `grid` evaluator is tested against.

use rayon::prelude::*;

use crate::coverage::CoverageMask;
use crate::fitness::shared::Cells;
use crate::fitness::{Fitness, Judge};
use crate::genome::GenomeLayout;
use crate::problem::ExampleSet;

/// Per-action acceptance bits, action-major.
#[derive(Debug)]
pub(super) struct ScanTables {
    n_ex: usize,
    words: usize,
    pass: Cells<u64>,
}

impl ScanTables {
    /// Empty tables for `n_ex` examples and `n_actions` actions.
    pub(super) fn new(n_ex: usize, n_actions: usize) -> Self {
        let words = n_ex.div_ceil(64);
        Self {
            n_ex,
            words,
            pass: Cells::Owned(vec![0u64; n_actions * words]),
        }
    }

    /// Every action's bits together (for a tables file).
    pub(super) fn cells(&self) -> &[u64] {
        self.pass.as_slice()
    }

    /// Reads the bits from a mapped tables file instead.
    pub(super) fn use_cells(&mut self, cells: Cells<u64>) {
        self.pass = cells;
    }

    /// Where the bits are held.
    pub(super) fn store(&mut self) -> &mut Cells<u64> {
        &mut self.pass
    }

    /// Fills every action's acceptance bits from the first pass's SF keys
    /// (`keys`: each action's, example by example), a task per action.
    pub(super) fn fill(&mut self, judge: &Judge<'_>, keys: &[u16]) {
        let (words, n_ex) = (self.words, self.n_ex);
        let Some(pass) = self.pass.owned_mut() else {
            return;
        };
        pass.par_chunks_mut(words)
            .zip(keys.par_chunks(n_ex))
            .enumerate()
            .for_each(|(a, (bits, keys))| {
                for (l, &key) in keys.iter().enumerate() {
                    bits[l / 64] |= u64::from(judge.accepts(a, l, key)) << (l % 64);
                }
            });
    }

    pub(super) fn accepts(&self, action: usize, l: usize) -> bool {
        self.pass.as_slice()[action * self.words + l / 64] >> (l % 64) & 1 == 1
    }

    pub(super) fn fitness(
        &self,
        examples: &ExampleSet,
        layout: &GenomeLayout,
        covered: &CoverageMask,
        genes: &[u16],
        action: usize,
    ) -> Fitness {
        let mut ff = 0u32;
        for l in 0..self.n_ex {
            if layout.fires_on(genes, examples.example(l)) {
                if !self.accepts(action, l) {
                    return Fitness {
                        valid: false,
                        ff: 0,
                    };
                }
                ff += u32::from(!covered.is_covered(l));
            }
        }
        Fitness { valid: true, ff }
    }
}
