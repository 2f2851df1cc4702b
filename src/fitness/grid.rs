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
use crate::fitness::{Fitness, Judge};
use crate::problem::next_grid_point;

/// Most input variables the corner arrays are sized for.
pub(super) const MAX_INPUTS: usize = 6;

/// Wrapping integer cells of a summed-area table.
trait Cell: Copy + Default + Send + Sync {
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
}

impl Cell for u16 {
    fn add(self, o: Self) -> Self {
        self.wrapping_add(o)
    }
    fn sub(self, o: Self) -> Self {
        self.wrapping_sub(o)
    }
}

impl Cell for u32 {
    fn add(self, o: Self) -> Self {
        self.wrapping_add(o)
    }
    fn sub(self, o: Self) -> Self {
        self.wrapping_sub(o)
    }
}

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

    /// Writes the corner offsets of a genome's input box into `out` and
    /// returns how many there are, with the parity of the sign of corner 0.
    /// A dimension whose box starts at index 0 has a lower side that reads
    /// the zero padding, so only its upper side is kept: a box has
    /// `2^f` corners, `f` = dimensions not starting at 0. Corner `m` takes
    /// the upper side of the `k`-th such dimension when bit `k` is set.
    fn corners(&self, genes: &[u16], out: &mut [u32; 1 << MAX_INPUTS]) -> (usize, u32) {
        let mut base = 0usize;
        let mut steps = [0usize; MAX_INPUTS];
        let mut free = 0usize;
        for (j, &s) in self.strides.iter().enumerate() {
            let (lo, hi) = (usize::from(genes[2 * j]), usize::from(genes[2 * j + 1]));
            if lo == 0 {
                base += (hi + 1) * s;
            } else {
                base += lo * s;
                steps[free] = (hi + 1 - lo) * s;
                free += 1;
            }
        }
        out[0] = base as u32;
        let n = 1usize << free;
        for m in 1..n {
            let k = m.trailing_zeros() as usize;
            out[m] = out[m & (m - 1)] + steps[k] as u32;
        }
        (n, free as u32)
    }

    /// Inclusion–exclusion over the corners: corner `m` is subtracted when
    /// it takes the lower side of an odd number of dimensions.
    fn box_sum<T: Cell>(table: &[T], corners: &[u32], free: u32) -> T {
        let mut acc = [T::default(); 2];
        for (m, &c) in corners.iter().enumerate() {
            let lower_sides = free - (m as u32).count_ones();
            acc[(lower_sides & 1) as usize] =
                acc[(lower_sides & 1) as usize].add(table[c as usize]);
        }
        acc[0].sub(acc[1])
    }
}

/// Per-action tables: examples that reject the action, and fixed-point SF.
#[derive(Debug)]
pub(super) struct GridTables {
    geo: Geometry,
    fails: Vec<u16>,
    sf: Vec<u32>,
}

impl GridTables {
    /// Empty tables for `n_actions` actions over the grid `dims`.
    pub(super) fn new(dims: &[usize], n_actions: usize) -> Self {
        let geo = Geometry::new(dims);
        let size = geo.size;
        Self {
            geo,
            fails: vec![0u16; n_actions * size],
            sf: vec![0u32; n_actions * size],
        }
    }

    /// Fills every action's tables and turns them into summed-area
    /// tables, a task per action (its two tables stay in cache from the
    /// first cell to the last prefix sum): example `l` rejects action `a`
    /// unless the judge says it accepts it, and adds the fixed-point SF.
    pub(super) fn fill(&mut self, judge: &Judge<'_>) {
        let size = self.geo.size;
        let geo = &self.geo;
        self.fails
            .par_chunks_mut(size)
            .zip(self.sf.par_chunks_mut(size))
            .enumerate()
            .for_each_init(Vec::new, |column, (a, (f, s))| {
                judge.action(a, column, |l, pass, q| {
                    let c = geo.cell_of_example[l] as usize;
                    f[c] = u16::from(!pass);
                    s[c] = q;
                });
                geo.prefix(f);
                geo.prefix(s);
            });
    }

    /// Sets example `l`'s cells of `action` (for a reference construction
    /// in tests).
    #[cfg(test)]
    pub(super) fn set(&mut self, action: usize, l: usize, pass: bool, q: u32) {
        let c = action * self.geo.size + self.geo.cell_of_example[l] as usize;
        self.fails[c] = u16::from(!pass);
        self.sf[c] = q;
    }

    /// The tables' cells, to compare two constructions in tests.
    #[cfg(test)]
    pub(super) fn cells(&self) -> (&[u16], &[u32]) {
        (&self.fails, &self.sf)
    }

    /// Turns the cells into summed-area tables (for a reference
    /// construction in tests).
    #[cfg(test)]
    pub(super) fn finish(&mut self) {
        let size = self.geo.size;
        let geo = &self.geo;
        self.fails
            .par_chunks_mut(size)
            .zip(self.sf.par_chunks_mut(size))
            .for_each(|(f, s)| {
                geo.prefix(f);
                geo.prefix(s);
            });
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
        let fails = &self.fails[action * size..(action + 1) * size];
        let mut buf = [0u32; 1 << MAX_INPUTS];
        let (n, free) = self.geo.corners(genes, &mut buf);
        let corners = &buf[..n];
        if Geometry::box_sum(fails, corners, free) != 0 {
            return Fitness {
                valid: false,
                ff: 0,
            };
        }
        let ff = uncovered.map_or(0, |u| Geometry::box_sum(u, corners, free));
        Fitness {
            valid: true,
            ff: u32::from(ff),
        }
    }

    pub(super) fn sf_sum(&self, genes: &[u16], action: usize) -> (u64, u64) {
        let size = self.geo.size;
        let sf = &self.sf[action * size..(action + 1) * size];
        let mut buf = [0u32; 1 << MAX_INPUTS];
        let (n, free) = self.geo.corners(genes, &mut buf);
        let sum = Geometry::box_sum(sf, &buf[..n], free);
        let count = (0..self.geo.strides.len())
            .map(|j| u64::from(genes[2 * j + 1] - genes[2 * j]) + 1)
            .product();
        (u64::from(sum), count)
    }
}
