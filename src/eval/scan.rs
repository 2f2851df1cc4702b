//! The `scan` evaluator: visits the examples one by one. Works for any
//! example set; the reference the `grid` evaluator is tested against.

use rayon::prelude::*;

use crate::coverage::CoverageMask;
use crate::eval::Fitness;
use crate::ga::genome::GenomeLayout;
use crate::problem::ExampleSet;

/// Per-action acceptance bits and fixed-point SF, action-major.
#[derive(Debug)]
pub(super) struct ScanTables {
    n_ex: usize,
    words: usize,
    pass: Vec<u64>,
    q: Vec<u32>,
}

impl ScanTables {
    /// Builds the tables; `column(a, pass, q)` fills action `a`'s column.
    pub(super) fn build(
        n_ex: usize,
        n_actions: usize,
        column: impl Fn(usize, &mut [bool], &mut [u32]) + Sync,
    ) -> Self {
        let words = n_ex.div_ceil(64);
        let mut pass = vec![0u64; n_actions * words];
        let mut q = vec![0u32; n_actions * n_ex];
        pass.par_chunks_mut(words)
            .zip(q.par_chunks_mut(n_ex))
            .enumerate()
            .for_each_init(
                || vec![false; n_ex],
                |ok, (a, (bits, qa))| {
                    column(a, ok, qa);
                    for (l, &p) in ok.iter().enumerate() {
                        bits[l / 64] |= u64::from(p) << (l % 64);
                    }
                },
            );
        Self {
            n_ex,
            words,
            pass,
            q,
        }
    }

    fn accepts(&self, action: usize, l: usize) -> bool {
        self.pass[action * self.words + l / 64] >> (l % 64) & 1 == 1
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

    pub(super) fn sf_sum(
        &self,
        examples: &ExampleSet,
        layout: &GenomeLayout,
        genes: &[u16],
        action: usize,
    ) -> (u64, u64) {
        let q = &self.q[action * self.n_ex..(action + 1) * self.n_ex];
        let mut sum = 0u64;
        let mut count = 0u64;
        for (l, &ql) in q.iter().enumerate() {
            if layout.fires_on(genes, examples.example(l)) {
                sum += u64::from(ql);
                count += 1;
            }
        }
        (sum, count)
    }
}
