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

    /// FF and validity of `genes` (action `action`) against `covered`:
    /// on a full grid, over the genome's index box, run by run of
    /// consecutive examples, 64 bits at a time; otherwise example by example.
    /// The same answer either way.
    pub(super) fn fitness(
        &self,
        examples: &ExampleSet,
        layout: &GenomeLayout,
        covered: &CoverageMask,
        genes: &[u16],
        action: usize,
    ) -> Fitness {
        if !examples.is_full_grid() {
            return self.fitness_by_example(examples, layout, covered, genes, action);
        }
        let pass = &self.pass.as_slice()[action * self.words..(action + 1) * self.words];
        let cover = covered.words();
        let mut ff = 0u32;
        let valid = box_runs(examples.dims(), layout, genes, |start, len| {
            word_masks(start, start + len, |w, mask| {
                ff += (!cover[w] & mask).count_ones();
                pass[w] & mask == mask
            })
        });
        if valid {
            Fitness { valid: true, ff }
        } else {
            Fitness::INVALID
        }
    }

    /// [`Self::fitness`] by testing every example (any example set).
    pub(super) fn fitness_by_example(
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
                    return Fitness::INVALID;
                }
                ff += u32::from(!covered.is_covered(l));
            }
        }
        Fitness { valid: true, ff }
    }
}

/// Calls `run(start, len)` for each maximal run of consecutive examples
/// in the genome's index box on the full grid of `dims` (row-major), in
/// increasing order, until it returns false; returns whether none did.
fn box_runs(
    dims: &[usize],
    layout: &GenomeLayout,
    genes: &[u16],
    mut run: impl FnMut(usize, usize) -> bool,
) -> bool {
    let n = dims.len();
    if n == 0 {
        return true;
    }
    let mut lo = [0usize; crate::fitness::grid::MAX_INPUTS];
    let mut hi = [0usize; crate::fitness::grid::MAX_INPUTS];
    for (j, &d) in dims.iter().enumerate() {
        let (b, c) = layout.input_range(genes, j);
        let c = usize::from(c).min(d.saturating_sub(1));
        if usize::from(b) > c {
            return true;
        }
        (lo[j], hi[j]) = (usize::from(b), c);
    }
    // The trailing dimensions the box spans whole merge into one run.
    let mut inner = n - 1;
    let mut run_len = hi[inner] + 1 - lo[inner];
    let mut stride = dims[inner];
    while inner > 0 && lo[inner] == 0 && hi[inner] + 1 == dims[inner] {
        inner -= 1;
        run_len = (hi[inner] + 1 - lo[inner]) * stride;
        stride *= dims[inner];
    }
    // Row-major strides; the outer dimensions are walked with a cursor.
    let mut strides = [1usize; crate::fitness::grid::MAX_INPUTS];
    for j in (0..n - 1).rev() {
        strides[j] = strides[j + 1] * dims[j + 1];
    }
    let mut cursor = lo;
    loop {
        let start: usize = (0..=inner).map(|j| cursor[j] * strides[j]).sum();
        if !run(start, run_len) {
            return false;
        }
        // Next outer cell (dimensions before `inner`), odometer-wise.
        let mut j = inner;
        loop {
            if j == 0 {
                return true;
            }
            j -= 1;
            if cursor[j] < hi[j] {
                cursor[j] += 1;
                break;
            }
            cursor[j] = lo[j];
        }
    }
}

/// Calls `f(word, mask)` for each 64-bit word that examples
/// `start..end` touch, with the mask of their bits in it, until it
/// returns false; returns whether none did.
fn word_masks(start: usize, end: usize, mut f: impl FnMut(usize, u64) -> bool) -> bool {
    let mut l = start;
    while l < end {
        let (w, bit) = (l / 64, l % 64);
        let bits = (end - l).min(64 - bit);
        let mask = if bits == 64 {
            u64::MAX
        } else {
            ((1u64 << bits) - 1) << bit
        };
        if !f(w, mask) {
            return false;
        }
        l += bits;
    }
    true
}
