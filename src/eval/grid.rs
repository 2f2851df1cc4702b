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
use crate::eval::Fitness;

/// Most input variables the corner arrays are sized for.
pub(super) const MAX_INPUTS: usize = 8;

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
    /// Corner `m` (bit j set: upper side of dimension j) is subtracted.
    negative: Vec<bool>,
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
        let mut cursor = vec![0usize; dims.len()];
        for _ in 0..total {
            let cell: usize = cursor.iter().zip(&strides).map(|(i, s)| (i + 1) * s).sum();
            cell_of_example.push(cell as u32);
            for j in (0..dims.len()).rev() {
                cursor[j] += 1;
                if cursor[j] < dims[j] {
                    break;
                }
                cursor[j] = 0;
            }
        }
        let n = dims.len() as u32;
        let negative = (0..1usize << dims.len())
            .map(|m| (n - m.count_ones()) % 2 == 1)
            .collect();
        Self {
            padded,
            strides,
            size,
            cell_of_example,
            negative,
        }
    }

    /// In-place inclusive prefix sums along every dimension.
    fn prefix<T: Cell>(&self, table: &mut [T]) {
        for (j, &s) in self.strides.iter().enumerate() {
            let block = s * self.padded[j];
            for base in (0..table.len()).step_by(block) {
                for r in 1..self.padded[j] {
                    let row = base + r * s;
                    for k in row..row + s {
                        table[k] = table[k].add(table[k - s]);
                    }
                }
            }
        }
    }

    /// The `2^NA` corner offsets of a genome's input box.
    fn corners(&self, genes: &[u16], out: &mut [u32; 1 << MAX_INPUTS]) -> usize {
        let n = self.strides.len();
        let mut low = 0usize;
        for j in 0..n {
            low += usize::from(genes[2 * j]) * self.strides[j];
        }
        out[0] = low as u32;
        for m in 1usize..1 << n {
            let j = m.trailing_zeros() as usize;
            let width = usize::from(genes[2 * j + 1]) + 1 - usize::from(genes[2 * j]);
            out[m] = out[m & (m - 1)] + (width * self.strides[j]) as u32;
        }
        1 << n
    }

    fn box_sum<T: Cell>(&self, table: &[T], corners: &[u32]) -> T {
        let mut plus = T::default();
        let mut minus = T::default();
        for (m, &c) in corners.iter().enumerate() {
            let v = table[c as usize];
            if self.negative[m] {
                minus = minus.add(v);
            } else {
                plus = plus.add(v);
            }
        }
        plus.sub(minus)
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
    /// Builds the tables; `column(a, pass, q)` fills, for action `a`, which
    /// examples accept it and their fixed-point SF.
    pub(super) fn build(
        dims: &[usize],
        n_actions: usize,
        column: impl Fn(usize, &mut [bool], &mut [u32]) + Sync,
    ) -> Self {
        let geo = Geometry::new(dims);
        let n_ex = geo.cell_of_example.len();
        let size = geo.size;
        let mut fails = vec![0u16; n_actions * size];
        let mut sf = vec![0u32; n_actions * size];
        fails
            .par_chunks_mut(size)
            .zip(sf.par_chunks_mut(size))
            .enumerate()
            .for_each_init(
                || (vec![false; n_ex], vec![0u32; n_ex]),
                |(pass, q), (a, (f, s))| {
                    column(a, pass, q);
                    for l in 0..n_ex {
                        let c = geo.cell_of_example[l] as usize;
                        f[c] = u16::from(!pass[l]);
                        s[c] = q[l];
                    }
                    geo.prefix(f);
                    geo.prefix(s);
                },
            );
        Self { geo, fails, sf }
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
        let mut corners = [0u32; 1 << MAX_INPUTS];
        let n = self.geo.corners(genes, &mut corners);
        let corners = &corners[..n];
        let size = self.geo.size;
        let fails = self
            .geo
            .box_sum(&self.fails[action * size..(action + 1) * size], corners);
        if fails != 0 {
            return Fitness {
                valid: false,
                ff: 0,
            };
        }
        let ff = uncovered.map_or(0, |u| self.geo.box_sum(u, corners));
        Fitness {
            valid: true,
            ff: u32::from(ff),
        }
    }

    pub(super) fn sf_sum(&self, genes: &[u16], action: usize) -> (u64, u64) {
        let mut corners = [0u32; 1 << MAX_INPUTS];
        let n = self.geo.corners(genes, &mut corners);
        let size = self.geo.size;
        let sum = self
            .geo
            .box_sum(&self.sf[action * size..(action + 1) * size], &corners[..n]);
        let count = (0..self.geo.strides.len())
            .map(|j| u64::from(genes[2 * j + 1] - genes[2 * j]) + 1)
            .product();
        (u64::from(sum), count)
    }
}
