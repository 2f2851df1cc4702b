//! The `grid` evaluator: summed-area tables over the example grid.
//!
//! A rule's support on the grid is an index box, so a count over the box is
//! `2^NA` reads of an inclusive prefix-sum table (inclusion–exclusion).
//! Tables are padded by one cell per dimension (`n_j + 1`), so every corner
//! read is a plain load. Sums use wrapping 16/32-bit arithmetic: the exact
//! box sums fit those widths (at most 65535 examples; fixed-point SF chosen
//! so the whole grid's sum fits 32 bits), so the wrapped differences are exact.

use rayon::prelude::*;

use crate::coverage::CoverageMask;
use crate::fitness::shared::Cells;
use crate::fitness::{Fitness, Judge, KeySlots};
use crate::problem::next_grid_point;

/// Most input variables the corner arrays are sized for.
pub(crate) const MAX_INPUTS: usize = 6;

/// Wrapping integer cells of a summed-area table.
trait Cell: Copy + Default + Send + Sync {
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
}

macro_rules! cell {
    ($t:ty) => {
        impl Cell for $t {
            fn add(self, o: Self) -> Self {
                self.wrapping_add(o)
            }
            fn sub(self, o: Self) -> Self {
                self.wrapping_sub(o)
            }
        }
    };
}
cell!(u16);
cell!(u32);

/// Padded geometry shared by every table.
#[derive(Debug, Clone)]
struct Geometry {
    /// Padded extents `n_j + 1`.
    padded: Vec<usize>,
    /// Row-major strides of the padded table.
    strides: Vec<usize>,
    /// Cells per table.
    size: usize,
    /// Padded cell of each example (the cell at `indices + 1`).
    cell_of_example: Vec<u32>,
}

impl Geometry {
    fn new(dims: &[usize]) -> Self {
        let padded: Vec<usize> = dims.iter().map(|d| d + 1).collect();
        let mut strides = vec![1usize; dims.len()];
        for j in (0..dims.len().saturating_sub(1)).rev() {
            strides[j] = strides[j + 1] * padded[j + 1];
        }
        let size = padded.iter().product();
        let total: usize = dims.iter().product();
        let mut cell_of_example = Vec::with_capacity(total);
        let mut cursor = vec![0u16; dims.len()];
        for _ in 0..total {
            let cell: usize = cursor
                .iter()
                .zip(&strides)
                .map(|(&i, s)| (usize::from(i) + 1) * s)
                .sum();
            cell_of_example.push(cell as u32);
            next_grid_point(&mut cursor, dims);
        }
        Self {
            padded,
            strides,
            size,
            cell_of_example,
        }
    }

    /// In-place inclusive prefix sums along every dimension.
    fn prefix<T: Cell>(&self, table: &mut [T]) {
        for (j, &s) in self.strides.iter().enumerate() {
            let block = s * self.padded[j];
            if s == 1 {
                // The innermost dimension: a running sum along each row.
                for row in table.chunks_exact_mut(block) {
                    let mut acc = T::default();
                    for c in row {
                        acc = acc.add(*c);
                        *c = acc;
                    }
                }
                continue;
            }
            for blk in table.chunks_exact_mut(block) {
                for r in 1..self.padded[j] {
                    let (prev, cur) = blk.split_at_mut(r * s);
                    for (c, p) in cur[..s].iter_mut().zip(&prev[(r - 1) * s..]) {
                        *c = c.add(*p);
                    }
                }
            }
        }
    }

    /// The corners of a genome's input box: the offset of its corner on
    /// the lower side of every dimension, and the step to the upper side of
    /// each free one. A dimension whose box starts at index 0 has a lower
    /// side that reads the zero padding, so only its upper side is kept: a
    /// box has `2^f` corners, `f` = dimensions not starting at 0.
    fn corners(&self, genes: &[u16]) -> BoxCorners {
        let mut c = BoxCorners {
            base: 0,
            steps: [0; MAX_INPUTS],
            free: 0,
        };
        for (pair, &s) in genes.chunks_exact(2).zip(&self.strides) {
            let (lo, hi) = (usize::from(pair[0]), usize::from(pair[1]));
            if lo == 0 {
                c.base += (hi + 1) * s;
            } else {
                c.base += lo * s;
                c.steps[c.free] = (hi + 1 - lo) * s;
                c.free += 1;
            }
        }
        c
    }

    /// The sum of `table` over the box (inclusion–exclusion).
    fn box_sum<T: Cell>(table: &[T], c: &BoxCorners) -> T {
        Self::box_sums(table, &[] as &[u16], c).0
    }

    /// The sums of `t` and (when not empty) `u` over the box at once, so
    /// their loads overlap: one unrolled body per number of free
    /// dimensions.
    fn box_sums<T: Cell, U: Cell>(t: &[T], u: &[U], c: &BoxCorners) -> (T, U) {
        match c.free {
            0 => corner_sums!(t, u, c, 0; 0),
            1 => corner_sums!(t, u, c, 1; 0, 1),
            2 => corner_sums!(t, u, c, 2; 0, 1, 2, 3),
            3 => corner_sums!(t, u, c, 3; 0, 1, 2, 3, 4, 5, 6, 7),
            4 => corner_sums!(t, u, c, 4; 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
            5 => sums::<5, 32, T, U>(t, u, c),
            _ => sums::<6, 64, T, U>(t, u, c),
        }
    }
}

/// Inclusion–exclusion over the corners `m` of a box with `F` free
/// dimensions, written out: corner `m` takes the upper side of the free
/// dimensions set in `m`, and is subtracted when it takes the lower side of
/// an odd number of them. With `m` and `F` literals every test folds when
/// compiling, leaving an add, a load and an accumulate per corner and table
/// (a loop of 16 was not unrolled).
macro_rules! corner_sums {
    ($t:ident, $u:ident, $c:ident, $f:literal; $($m:literal),+) => {{
        let (mut ta, mut ts) = (T::default(), T::default());
        let (mut ua, mut us) = (U::default(), U::default());
        let with_u = !$u.is_empty();
        let st = &$c.steps;
        $(
            let mut o = $c.base;
            if $m & 1 != 0 { o += st[0]; }
            if $m & 2 != 0 { o += st[1]; }
            if $m & 4 != 0 { o += st[2]; }
            if $m & 8 != 0 { o += st[3]; }
            if (($f as u32) - ($m as u32).count_ones()).is_multiple_of(2) {
                ta = ta.add($t[o]);
                if with_u { ua = ua.add($u[o]); }
            } else {
                ts = ts.add($t[o]);
                if with_u { us = us.add($u[o]); }
            }
        )+
        (ta.sub(ts), ua.sub(us))
    }};
}
use corner_sums;

/// Inclusion–exclusion over the `N = 2^F` corners of a box with `F` free
/// dimensions (`u` is skipped when empty), for boxes of 5 or 6 free
/// dimensions: corner `m`'s offset is corner `m − 2^k` plus step `k`, for
/// the highest bit `k` of `m`.
fn sums<const F: usize, const N: usize, T: Cell, U: Cell>(
    t: &[T],
    u: &[U],
    c: &BoxCorners,
) -> (T, U) {
    let mut offsets = [0usize; N];
    offsets[0] = c.base;
    let mut half = 1;
    for &step in &c.steps[..F] {
        for m in 0..half {
            offsets[half + m] = offsets[m] + step;
        }
        half *= 2;
    }
    let (mut ta, mut ts, mut ua, mut us) = (T::default(), T::default(), U::default(), U::default());
    let with_u = !u.is_empty();
    for (m, &o) in offsets.iter().enumerate() {
        if (F as u32 - m.count_ones()).is_multiple_of(2) {
            ta = ta.add(t[o]);
            if with_u {
                ua = ua.add(u[o]);
            }
        } else {
            ts = ts.add(t[o]);
            if with_u {
                us = us.add(u[o]);
            }
        }
    }
    (ta.sub(ts), ua.sub(us))
}

/// The corners of an index box on the padded table (see
/// [`Geometry::corners`]).
#[derive(Debug, Clone, Copy)]
struct BoxCorners {
    /// Offset of the corner on the lower side of every free dimension.
    base: usize,
    /// Step from the lower to the upper side, per free dimension.
    steps: [usize; MAX_INPUTS],
    /// Free dimensions.
    free: usize,
}

/// Per-action tables: the summed-area table of the examples that reject
/// the action.
#[derive(Debug)]
pub(super) struct GridTables {
    geo: Geometry,
    fails: Cells<u16>,
}

impl GridTables {
    /// Empty tables for `n_actions` actions over the grid `dims`.
    pub(super) fn new(dims: &[usize], n_actions: usize) -> Self {
        let geo = Geometry::new(dims);
        let size = geo.size;
        Self {
            geo,
            fails: Cells::Owned(vec![0u16; n_actions * size]),
        }
    }

    /// Every action's cells together (for a tables file, and to compare
    /// two constructions in tests).
    pub(super) fn cells(&self) -> &[u16] {
        self.fails.as_slice()
    }

    /// Reads the cells from a mapped tables file instead.
    pub(super) fn use_cells(&mut self, cells: Cells<u16>) {
        self.fails = cells;
    }

    /// Where the cells are held.
    pub(super) fn store(&mut self) -> &mut Cells<u16> {
        &mut self.fails
    }

    /// Judges every action's table from the SF keys the first pass left
    /// in its cells and turns it into a summed-area table, a task per
    /// action (the table stays in cache from the first cell to the last
    /// prefix sum): example `l` rejects action `a` unless the judge says it
    /// accepts it.
    pub(super) fn fill(&mut self, judge: &Judge<'_>) {
        let size = self.geo.size;
        let geo = &self.geo;
        let Some(cells) = self.fails.owned_mut() else {
            return;
        };
        cells.par_chunks_mut(size).enumerate().for_each(|(a, f)| {
            for (l, &c) in geo.cell_of_example.iter().enumerate() {
                let c = c as usize;
                f[c] = u16::from(!judge.accepts(a, l, f[c]));
            }
            geo.prefix(f);
        });
    }

    /// The cells as room for the first pass's SF keys (each example's at
    /// its cell; the padding stays zero), if the tables are this
    /// process's own.
    pub(super) fn key_slots(&mut self) -> Option<KeySlots<'_>> {
        let stride = self.geo.size;
        let slots = &self.geo.cell_of_example;
        self.fails.owned_mut().map(|keys| KeySlots {
            keys,
            stride,
            slots,
        })
    }

    /// Sets example `l`'s cell of `action` (for a reference construction
    /// in tests).
    #[cfg(test)]
    pub(super) fn set(&mut self, action: usize, l: usize, pass: bool) {
        let c = action * self.geo.size + self.geo.cell_of_example[l] as usize;
        if let Some(f) = self.fails.owned_mut() {
            f[c] = u16::from(!pass);
        }
    }

    /// Turns the cells into summed-area tables (for a reference
    /// construction in tests).
    #[cfg(test)]
    pub(super) fn finish(&mut self) {
        let size = self.geo.size;
        let geo = &self.geo;
        if let Some(f) = self.fails.owned_mut() {
            f.par_chunks_mut(size).for_each(|f| geo.prefix(f));
        }
    }

    /// The summed-area table of the uncovered examples.
    pub(super) fn uncovered_sat(&self, covered: &CoverageMask) -> Vec<u16> {
        let mut t = vec![0u16; self.geo.size];
        for (l, &c) in self.geo.cell_of_example.iter().enumerate() {
            t[c as usize] = u16::from(!covered.is_covered(l));
        }
        self.geo.prefix(&mut t);
        t
    }

    pub(super) fn fitness(
        &self,
        uncovered: Option<&[u16]>,
        genes: &[u16],
        action: usize,
    ) -> Fitness {
        let size = self.geo.size;
        let fails = &self.fails.as_slice()[action * size..(action + 1) * size];
        let corners = self.geo.corners(&genes[..2 * self.geo.strides.len()]);
        let (failing, ff) = match uncovered {
            Some(u) => Geometry::box_sums(fails, u, &corners),
            None => (Geometry::box_sum(fails, &corners), 0),
        };
        Fitness {
            valid: failing == 0,
            ff: if failing == 0 { u32::from(ff) } else { 0 },
        }
    }
}
