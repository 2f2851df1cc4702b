//! Rule evaluation: the score table computed before learning, and the two
//! evaluators of FF, validity and ASF (paper, section 3).
//!
//! * Condition (2) on the example grid is the genome's index box.
//! * Condition (3): example `l` accepts action `a` when
//!   `SF(l, a) > δ · max SF(l)`, and the best action(s) of an example always
//!   pass, so every example can be covered (this also gives δ = 1 the
//!   meaning "best action only").
//! * A rule is *valid* when every example in its box accepts its action;
//!   invalid rules are deleted from the population.
//! * FF is the number of uncovered examples in the box of a valid rule
//!   (0 for an invalid rule).
//! * ASF, eq. (7), is the mean SF over the box. SF is summed as a
//!   fixed-point integer (`round(SF · 2^k)`, `k` chosen from the number of
//!   examples so sums fit 32 bits), which makes ASF exact and identical in
//!   both evaluators.
//!
//! `grid` answers FF and validity with 2·2^NA reads of summed-area tables,
//! whatever the number of examples; `scan` visits the examples one by one
//! and works for any example set.

mod build;
mod grid;
mod scan;
mod shared;

/// The most examples the `grid` evaluator's 16-bit count tables hold;
/// a larger grid is learned with `scan`.
pub const GRID_MAX_EXAMPLES: usize = u16::MAX as usize;

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::coverage::CoverageMask;
use crate::genome::GenomeLayout;
use crate::problem::{ActionGrid, ExampleSet, Problem, next_grid_point};

use build::{Judge, KeySlots};
use grid::GridTables;
use scan::ScanTables;

/// Errors while building an evaluator.
#[derive(Debug, thiserror::Error)]
pub enum FitnessError {
    /// The problem's SF returned a value outside `[0, 1]` or not finite.
    #[error("SF of example {example}, action {action} is {value}; SF must be finite and in [0, 1]")]
    BadScore {
        /// Example index.
        example: usize,
        /// Action index.
        action: usize,
        /// The returned value.
        value: f64,
    },
    /// The problem has no examples or no actions.
    #[error("the problem has no examples or no actions")]
    Empty,
    /// A tables file could not be read or does not hold this evaluator's
    /// tables.
    #[error("tables file {path}: {why}")]
    TablesFile {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// The `grid` evaluator needs the full row-major grid of examples.
    #[error("the grid evaluator needs the full grid of examples; use the scan evaluator")]
    NotAGrid,
    /// Too many examples for the `grid` evaluator's 16-bit tables.
    #[error("the grid evaluator supports at most 65535 examples, got {0}; use the scan evaluator")]
    TooManyExamples(usize),
    /// The input layout has more variables than the grid evaluator handles.
    #[error("the grid evaluator supports at most {max} input variables, got {got}")]
    TooManyInputs {
        /// Largest supported number.
        max: usize,
        /// Number given.
        got: usize,
    },
}

/// Which evaluator to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EvaluatorKind {
    /// Summed-area tables over the example grid.
    Grid,
    /// A scan over the examples.
    Scan,
}

impl fmt::Display for EvaluatorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Grid => "grid",
            Self::Scan => "scan",
        })
    }
}

impl FromStr for EvaluatorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "grid" => Ok(Self::Grid),
            "scan" => Ok(Self::Scan),
            other => Err(format!(
                "unknown evaluator `{other}`, expected grid or scan"
            )),
        }
    }
}

/// The error of the tables file at `path`, from why.
fn tables_file_error(path: &std::path::Path) -> impl Fn(String) -> FitnessError + Copy + '_ {
    move |why| FitnessError::TablesFile {
        path: path.display().to_string(),
        why,
    }
}

/// `path` with `.tmp` appended: where a file is written before it is
/// renamed into place.
fn beside_as_tmp(path: &std::path::Path) -> std::path::PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".tmp");
    std::path::PathBuf::from(name)
}

/// `x.round() as u32` for `0 ≤ x < 2^32`, without a libm call: the
/// truncation, plus one when the fraction (exact: `x − ⌊x⌋` is a double) is
/// at least a half, which is `round`'s half away from zero.
fn round_non_negative(x: f64) -> u32 {
    let t = x as u32;
    if x - f64::from(t) >= 0.5 { t + 1 } else { t }
}

/// First-level fitness and validity of a rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Fitness {
    /// Every example in the rule's box accepts its action (condition 3).
    pub valid: bool,
    /// FF: uncovered examples in the box of a valid rule; 0 if invalid.
    pub ff: u32,
}

impl Fitness {
    /// A rule some example in its box rejects.
    pub const INVALID: Fitness = Fitness {
        valid: false,
        ff: 0,
    };
}

/// Per-example facts computed before learning.
#[derive(Debug, Clone)]
pub struct ScoreTable {
    /// `max_a SF(l, a)` per example.
    pub max_sf: Vec<f64>,
    /// The first action reaching `max_sf`, per example.
    pub best_action: Vec<u32>,
    /// δ of condition (3).
    pub delta: f64,
    /// Fixed-point bits of the SF sums behind ASF.
    pub sf_bits: u32,
}

/// The uncovered examples of one round, in the form the evaluator reads.
#[derive(Debug, Clone)]
pub struct RoundView {
    covered: CoverageMask,
    uncovered: Vec<u32>,
    uncovered_sat: Option<Vec<u16>>,
}

impl RoundView {
    /// The mask this view was built from.
    pub fn covered(&self) -> &CoverageMask {
        &self.covered
    }

    /// Indices of the uncovered examples, increasing.
    pub fn uncovered(&self) -> &[u32] {
        &self.uncovered
    }
}

/// A rule evaluator over one problem's precomputed scores. It keeps the
/// problem: ASF is summed from SF when asked (a few rules a round), so no
/// table of SF per (example, action) is held.
pub struct Evaluator {
    problem: Arc<dyn Problem + Send + Sync>,
    /// Output grid indices of every action, action-major.
    action_indices: Vec<u16>,
    layout: GenomeLayout,
    actions: ActionGrid,
    /// Row-major strides of the action grid, per output.
    action_strides: Vec<usize>,
    examples: ExampleSet,
    table: ScoreTable,
    kind: EvaluatorKind,
    tables: Tables,
}

impl Tables {
    /// The evaluator's code in a tables file, its cells' count and bytes.
    fn file_shape(&self) -> (u64, usize, &[u8]) {
        match self {
            Tables::Grid(g) => (0, g.cells().len(), bytemuck::cast_slice(g.cells())),
            Tables::Scan(s) => (1, s.cells().len(), bytemuck::cast_slice(s.cells())),
        }
    }

    /// Reads the cells from `len` cells at byte `at` of `map` instead;
    /// `None` if the file is cut short there or misaligned.
    fn map_cells(&mut self, map: Arc<memmap2::Mmap>, at: usize, len: usize) -> Option<()> {
        match self {
            Tables::Grid(g) => g.use_cells(shared::Cells::mapped(map, at, len)?),
            Tables::Scan(s) => s.use_cells(shared::Cells::mapped(map, at, len)?),
        }
        Some(())
    }

    /// Moves the cells (still zero) to byte `at` of `map`, to be built
    /// there; `None` if the map is too short there or misaligned.
    fn build_in(&mut self, map: memmap2::MmapMut, at: usize) -> Option<()> {
        match self {
            Tables::Grid(g) => {
                let len = g.cells().len();
                g.use_cells(shared::Cells::writable(map, at, len)?);
            }
            Tables::Scan(s) => {
                let len = s.cells().len();
                s.use_cells(shared::Cells::writable(map, at, len)?);
            }
        }
        Some(())
    }

    /// The header bytes of the map the cells are built in, if they are.
    fn header_mut(&mut self) -> Option<&mut [u8]> {
        match self {
            Tables::Grid(g) => g.store().header_mut(),
            Tables::Scan(s) => s.store().header_mut(),
        }
    }

    /// Whether the cells are read from a mapped file.
    #[cfg(test)]
    fn mapped(&mut self) -> bool {
        match self {
            Tables::Grid(g) => g.store().is_mapped(),
            Tables::Scan(s) => s.store().is_mapped(),
        }
    }

    /// Cells built in a map are mapped read-only from now on.
    fn freeze(&mut self) -> std::io::Result<()> {
        fn frozen<T: bytemuck::Pod>(c: &mut shared::Cells<T>) -> std::io::Result<()> {
            let built = std::mem::replace(c, shared::Cells::Owned(Vec::new()));
            *c = built.freeze()?;
            Ok(())
        }
        match self {
            Tables::Grid(g) => frozen(g.store()),
            Tables::Scan(s) => frozen(s.store()),
        }
    }

    /// Copies the cells from `len` cells at byte `at` of `bytes` instead;
    /// `None` if they are cut short there.
    fn own_cells(&mut self, bytes: &[u8], at: usize, len: usize) -> Option<()> {
        match self {
            Tables::Grid(g) => g.use_cells(shared::Cells::copied(bytes, at, len)?),
            Tables::Scan(s) => s.use_cells(shared::Cells::copied(bytes, at, len)?),
        }
        Some(())
    }
}

impl fmt::Debug for Evaluator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Evaluator")
            .field("problem", &self.problem.name())
            .field("kind", &self.kind)
            .field("examples", &self.examples.len())
            .field("actions", &self.actions.len())
            .finish_non_exhaustive()
    }
}

#[derive(Debug)]
enum Tables {
    Grid(GridTables),
    Scan(ScanTables),
}

impl Evaluator {
    /// The problem the evaluator scores.
    pub fn problem(&self) -> &Arc<dyn Problem + Send + Sync> {
        &self.problem
    }

    /// Which evaluator this is.
    pub fn kind(&self) -> EvaluatorKind {
        self.kind
    }

    /// The genome layout of the problem.
    pub fn layout(&self) -> &GenomeLayout {
        &self.layout
    }

    /// The action grid of the problem.
    pub fn actions(&self) -> &ActionGrid {
        &self.actions
    }

    /// The examples.
    pub fn examples(&self) -> &ExampleSet {
        &self.examples
    }

    /// The per-example score facts.
    pub fn table(&self) -> &ScoreTable {
        &self.table
    }

    /// Prepares the uncovered examples of a round for fast counting.
    pub fn view(&self, covered: &CoverageMask) -> RoundView {
        let uncovered_sat = match &self.tables {
            Tables::Grid(g) => Some(g.uncovered_sat(covered)),
            Tables::Scan(_) => None,
        };
        RoundView {
            covered: covered.clone(),
            uncovered: covered.uncovered(),
            uncovered_sat,
        }
    }

    /// The action of a well-formed genome: [`GenomeLayout::action`],
    /// with the grid's strides at hand.
    fn action_of(&self, genes: &[u16]) -> usize {
        let outputs = &genes[2 * self.layout.n_inputs()..];
        outputs
            .chunks_exact(2)
            .zip(&self.action_strides)
            .map(|(p, s)| s * ((usize::from(p[0]) + usize::from(p[1])) / 2))
            .sum()
    }

    /// FF and validity of a well-formed genome against a round's view.
    pub fn fitness(&self, view: &RoundView, genes: &[u16]) -> Fitness {
        let action = self.action_of(genes);
        debug_assert_eq!(action, self.layout.action(genes, &self.actions));
        match &self.tables {
            Tables::Grid(g) => g.fitness(view.uncovered_sat.as_deref(), genes, action),
            Tables::Scan(s) => {
                s.fitness(&self.examples, &self.layout, &view.covered, genes, action)
            }
        }
    }

    /// ASF, eq. (7): the mean SF over the examples the rule fires on,
    /// each SF rounded to `sf_bits` fixed-point bits and summed as an
    /// integer (exact, whatever the order), SF asked of the problem.
    pub fn asf(&self, genes: &[u16]) -> f64 {
        let action = self.action_of(genes);
        let n_out = self.actions.dims().len();
        let act = &self.action_indices[action * n_out..(action + 1) * n_out];
        let scale = f64::from(1u32 << self.table.sf_bits);
        let fired = self.fired_examples(genes);
        let sum: u64 = fired
            .iter()
            .map(|&l| {
                let s = self.problem.score_grid(self.examples.example(l), act);
                u64::from(round_non_negative(s * scale))
            })
            .sum();
        if fired.is_empty() {
            0.0
        } else {
            sum as f64 / (fired.len() as f64 * scale)
        }
    }

    /// FF and validity of a well-formed genome against a coverage mask,
    /// without a [`RoundView`] (the same answer as [`Self::fitness`] on
    /// the mask's view; for the one rule a round commits).
    pub fn fitness_on(&self, covered: &CoverageMask, genes: &[u16]) -> Fitness {
        let action = self.layout.action(genes, &self.actions);
        match &self.tables {
            Tables::Grid(g) => {
                let valid = g.fitness(None, genes, action).valid;
                let ff = if valid {
                    self.fired_examples(genes)
                        .into_iter()
                        .filter(|&l| !covered.is_covered(l))
                        .count() as u32
                } else {
                    0
                };
                Fitness { valid, ff }
            }
            Tables::Scan(s) => s.fitness(&self.examples, &self.layout, covered, genes, action),
        }
    }

    /// The examples a genome fires on (condition 2), increasing. On a full
    /// grid they are the genome's index box, enumerated in row-major
    /// order; otherwise every example is tested.
    pub fn fired_examples(&self, genes: &[u16]) -> Vec<usize> {
        if !self.examples.is_full_grid() {
            return (0..self.examples.len())
                .filter(|&l| self.layout.fires_on(genes, self.examples.example(l)))
                .collect();
        }
        let dims = self.examples.dims();
        let n = dims.len();
        // The box's corner and extents, walked with the grid cursor.
        let mut lo = Vec::with_capacity(n);
        let mut extents = Vec::with_capacity(n);
        for (j, &d) in dims.iter().enumerate() {
            let (b, c) = self.layout.input_range(genes, j);
            let c = usize::from(c).min(d.saturating_sub(1));
            if usize::from(b) > c {
                return Vec::new();
            }
            lo.push(usize::from(b));
            extents.push(c + 1 - usize::from(b));
        }
        let mut strides = vec![1usize; n];
        for j in (0..n.saturating_sub(1)).rev() {
            strides[j] = strides[j + 1] * dims[j + 1];
        }
        let base: usize = lo.iter().zip(&strides).map(|(l, s)| l * s).sum();
        let mut offset = vec![0u16; n];
        let mut out = Vec::with_capacity(extents.iter().product());
        loop {
            let step: usize = offset
                .iter()
                .zip(&strides)
                .map(|(&o, s)| usize::from(o) * s)
                .sum();
            out.push(base + step);
            if !next_grid_point(&mut offset, &extents) {
                return out;
            }
        }
    }

    /// The genome of a rule covering only example `l` with its best action.
    pub fn seed_genome(&self, l: usize) -> Vec<u16> {
        let mut act = vec![0u16; self.layout.n_variables() - self.layout.n_inputs()];
        self.actions
            .decode(self.table.best_action[l] as usize, &mut act);
        self.layout.point(self.examples.example(l), &act)
    }
}

#[cfg(test)]
pub(crate) mod tests;

#[cfg(test)]
mod round_tests {
    use super::round_non_negative;
    use proptest::prelude::*;

    #[test]
    fn rounds_as_round_at_the_edges() {
        let below_half = 0.5f64.next_down();
        for x in [
            0.0,
            below_half,
            0.5,
            1.5,
            2.5,
            1.0f64.next_down(),
            4_194_304.5,
            16_777_215.5,
            16_777_216.0,
            f64::from(u32::MAX - 1) + 0.25,
        ] {
            assert_eq!(round_non_negative(x), x.round() as u32, "{x}");
        }
    }

    proptest! {
        #[test]
        fn rounds_as_round(x in 0.0f64..16_777_216.0) {
            prop_assert_eq!(round_non_negative(x), x.round() as u32);
        }

        #[test]
        fn rounds_fixed_point_sf_as_round(s in 0.0f64..=1.0, bits in 10u32..=24) {
            let x = s * f64::from(1u32 << bits);
            prop_assert_eq!(round_non_negative(x), x.round() as u32);
        }
    }
}
