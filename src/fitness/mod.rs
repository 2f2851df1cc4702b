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

mod grid;
mod scan;
mod shared;

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::coverage::CoverageMask;
use crate::genome::GenomeLayout;
use crate::problem::{ActionGrid, ExampleSet, Problem, next_grid_point};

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

/// Checks that the problem has examples and actions, and that the
/// `grid` evaluator can hold it.
fn check_shape(
    kind: EvaluatorKind,
    examples: &ExampleSet,
    n_inputs: usize,
    n_outputs: usize,
    n_actions: usize,
) -> Result<(), FitnessError> {
    let n_ex = examples.len();
    if n_ex == 0 || n_actions == 0 || n_outputs == 0 {
        return Err(FitnessError::Empty);
    }
    if kind == EvaluatorKind::Grid {
        if !examples.is_full_grid() {
            return Err(FitnessError::NotAGrid);
        }
        if n_ex > usize::from(u16::MAX) {
            return Err(FitnessError::TooManyExamples(n_ex));
        }
        if n_inputs > grid::MAX_INPUTS {
            return Err(FitnessError::TooManyInputs {
                max: grid::MAX_INPUTS,
                got: n_inputs,
            });
        }
    }
    Ok(())
}

/// 16 bits of an SF in `[0, 1]`, monotone (`s ≤ t` ⇒ `sf_key(s) ≤
/// sf_key(t)`): the first pass keeps every (action, example)'s key, and the
/// second decides condition (3) from it, computing SF again only where
/// the key ties the threshold's.
fn sf_key(s: f64) -> u16 {
    (s * f64::from(u16::MAX)) as u16
}

/// Where the first pass leaves each (action, example)'s [`sf_key`]: action
/// `a`'s keys are `keys[a * stride..(a + 1) * stride]`, example `l`'s at
/// `slots[l]` in it (the grid evaluator's own table cells, which the second
/// pass then overwrites in place).
struct KeySlots<'a> {
    keys: &'a mut [u16],
    stride: usize,
    slots: &'a [u32],
}

/// Max SF and the first action reaching it, per example, and every SF's
/// key into `keys`: a task per action (`column(a, out)` gives its SF on
/// every example), folded into per-task maxima and merged (larger SF, then
/// the smaller action: the answer of a scan in action order, whatever the
/// split). An SF outside `[0, 1]` is an error (the first by example, then
/// action).
fn best_actions(
    column: &(impl Fn(usize, &mut [f64]) + Sync),
    keys: KeySlots<'_>,
    max_sf: &mut [f64],
    best_action: &mut [u32],
) -> Result<(), FitnessError> {
    struct Best {
        max_sf: Vec<f64>,
        action: Vec<u32>,
        bad: Option<(usize, usize, f64)>,
        column: Vec<f64>,
    }
    let n_ex = max_sf.len();
    let fresh = || Best {
        max_sf: vec![f64::NEG_INFINITY; n_ex],
        action: vec![u32::MAX; n_ex],
        bad: None,
        column: vec![0.0; n_ex],
    };
    let first_bad = |x: Option<(usize, usize, f64)>, y: Option<(usize, usize, f64)>| match (x, y) {
        (Some(p), Some(q)) => Some(if (q.0, q.1) < (p.0, p.1) { q } else { p }),
        (p, q) => p.or(q),
    };
    let slots = keys.slots;
    // At most a few folds per thread: each holds the maxima of every
    // example, and the merge visits them all.
    let per_fold = keys.keys.len() / keys.stride.max(1) / (4 * rayon::current_num_threads());
    let best = keys
        .keys
        .par_chunks_mut(keys.stride)
        .enumerate()
        .with_min_len(per_fold.max(1))
        .fold(fresh, |mut acc, (a, dest)| {
            column(a, &mut acc.column);
            let a32 = a as u32;
            // One pass: range, max, keys. A fold sees its actions in
            // increasing order, so a tie keeps the earlier action: `>` alone
            // is the scan's rule (the merge below breaks ties between folds
            // by action). Values out of range make the whole build fail, so
            // what they leave in the maxima and keys is never read.
            let mut in_range = true;
            let maxima = acc.max_sf.iter_mut().zip(acc.action.iter_mut());
            for ((&s, (m, best)), &slot) in acc.column.iter().zip(maxima).zip(slots) {
                in_range &= (0.0..=1.0).contains(&s);
                let better = s > *m;
                *m = if better { s } else { *m };
                *best = if better { a32 } else { *best };
                dest[slot as usize] = sf_key(s);
            }
            if !in_range {
                let (l, &s) = acc
                    .column
                    .iter()
                    .enumerate()
                    .find(|(_, s)| !(0.0..=1.0).contains(*s))
                    .unwrap_or((0, &f64::NAN));
                acc.bad = first_bad(acc.bad, Some((l, a, s)));
            }
            acc
        })
        .reduce(fresh, |mut x, y| {
            for l in 0..n_ex {
                let (s, a) = (y.max_sf[l], y.action[l]);
                if s > x.max_sf[l] || (s == x.max_sf[l] && a < x.action[l]) {
                    x.max_sf[l] = s;
                    x.action[l] = a;
                }
            }
            x.bad = first_bad(x.bad, y.bad);
            x
        });
    if let Some((example, action, value)) = best.bad {
        return Err(FitnessError::BadScore {
            example,
            action,
            value,
        });
    }
    max_sf.copy_from_slice(&best.max_sf);
    for (b, &a) in best_action.iter_mut().zip(&best.action) {
        *b = if a == u32::MAX { 0 } else { a };
    }
    Ok(())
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

/// Condition (3) of every (example, action), `SF > δ·max ∨ SF = max`,
/// from the first pass's [`sf_key`]s: a key above the threshold's accepts,
/// one below rejects (below the max's too: not the max), and only a tie
/// computes SF again, exactly.
struct Judge<'a> {
    /// `exact(a, l)`: SF of example `l` against action `a`, the value the
    /// first pass saw.
    exact: &'a (dyn Fn(usize, usize) -> f64 + Sync),
    /// Max SF per example.
    max_sf: &'a [f64],
    delta: f64,
    /// `sf_key(δ·max)` and `sf_key(max)` per example.
    threshold_keys: Vec<u16>,
    max_keys: Vec<u16>,
}

impl<'a> Judge<'a> {
    fn new(exact: &'a (dyn Fn(usize, usize) -> f64 + Sync), max_sf: &'a [f64], delta: f64) -> Self {
        Self {
            exact,
            max_sf,
            delta,
            threshold_keys: max_sf.iter().map(|&m| sf_key(delta * m)).collect(),
            max_keys: max_sf.iter().map(|&m| sf_key(m)).collect(),
        }
    }

    /// Whether example `l` accepts action `a`, whose SF has key `key`.
    #[inline]
    fn accepts(&self, a: usize, l: usize, key: u16) -> bool {
        let t = self.threshold_keys[l];
        if key > t {
            // key(s) > key(δ·m) ⇒ s > δ·m.
            return true;
        }
        if key < t && key < self.max_keys[l] {
            // s < δ·m and s < m.
            return false;
        }
        let m = self.max_sf[l];
        if m == 0.0 {
            // Every SF of the example is 0 (in [0, m]): each is the max.
            return true;
        }
        let s = (self.exact)(a, l);
        s > self.delta * m || s == m
    }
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
    /// Computes the score table of `problem` and the tables of `kind`
    /// (in parallel on the current rayon pool); the evaluator keeps the
    /// problem for ASF.
    pub fn build<P: Problem + Send + Sync + 'static>(
        problem: P,
        delta: f64,
        kind: EvaluatorKind,
    ) -> Result<Self, FitnessError> {
        Self::build_shared(Arc::new(problem), delta, kind)
    }

    /// [`Self::build`] for a problem the caller shares.
    pub fn build_shared(
        problem: Arc<dyn Problem + Send + Sync>,
        delta: f64,
        kind: EvaluatorKind,
    ) -> Result<Self, FitnessError> {
        let mut eval = Self::skeleton(problem, delta, kind)?;
        eval.fill_tables()?;
        Ok(eval)
    }

    /// [`Self::build_shared`] with the tables built in place in a new
    /// tables file at `path` (the layout of [`Self::write_tables_file`],
    /// tagged with `digest`), which the evaluator then maps read-only: the
    /// host holds the tables once, with no copy made and no second
    /// buffer. The file is built under a temporary name beside `path` and
    /// renamed into place once whole, so no reader sees half a file.
    /// Errors: the build's own ([`FitnessError`] other than `TablesFile`),
    /// or the file's (`TablesFile`: the caller may build in memory
    /// instead); on any error no file is left.
    pub fn build_into_file(
        problem: Arc<dyn Problem + Send + Sync>,
        delta: f64,
        kind: EvaluatorKind,
        path: &std::path::Path,
        digest: u64,
    ) -> Result<Self, FitnessError> {
        let bad = tables_file_error(path);
        let mut eval = Self::skeleton(problem, delta, kind)?;
        let tmp = beside_as_tmp(path);
        let built = (|| {
            let at = eval.cells_offset();
            let (_, _, cells) = eval.tables.file_shape();
            let file = std::fs::File::options()
                .read(true)
                .write(true)
                .create(true)
                .truncate(true)
                .open(&tmp)
                .map_err(|e| bad(e.to_string()))?;
            let bytes = (at + cells.len()) as u64;
            file.set_len(bytes).map_err(|e| bad(e.to_string()))?;
            // The pages are taken now: a full file system says so here, not
            // with a SIGBUS on the first write through the map.
            #[cfg(target_os = "linux")]
            rustix::fs::fallocate(&file, rustix::fs::FallocateFlags::empty(), 0, bytes)
                .map_err(|e| bad(format!("cannot reserve {bytes} bytes: {e}")))?;
            let map = shared::map_file_mut(&file).map_err(|e| bad(e.to_string()))?;
            eval.tables
                .build_in(map, at)
                .ok_or_else(|| bad("the map is cut short or misaligned".into()))?;
            eval.fill_tables()?;
            let mut header = Vec::with_capacity(at);
            eval.write_header(&mut header, digest)
                .map_err(|e| bad(e.to_string()))?;
            eval.tables
                .header_mut()
                .filter(|h| h.len() == header.len())
                .ok_or_else(|| bad("the header does not fit".into()))?
                .copy_from_slice(&header);
            eval.tables.freeze().map_err(|e| bad(e.to_string()))?;
            std::fs::rename(&tmp, path).map_err(|e| bad(e.to_string()))
        })();
        match built {
            Ok(()) => Ok(eval),
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                Err(e)
            }
        }
    }

    /// Whether the tables' cells are read from a mapped file.
    #[cfg(test)]
    pub(super) fn tables_mapped(&mut self) -> bool {
        self.tables.mapped()
    }

    /// Computes the score table and fills the tables (see [`Self::build`]).
    fn fill_tables(&mut self) -> Result<(), FitnessError> {
        let eval = self;
        let delta = eval.table.delta;
        eval.problem.prepare_scoring();
        // One pass over SF (a few nanoseconds each from the problem's
        // caches): every example's max and every SF's 16-bit key; then the
        // tables action by action from the keys, each action's table
        // judged and summed while it is in cache.
        let n_out = eval.actions.dims().len();
        let n_act = eval.actions.len();
        let (problem, action_indices) = (&eval.problem, &eval.action_indices);
        let column = |a: usize, out: &mut [f64]| {
            problem.score_examples(&action_indices[a * n_out..(a + 1) * n_out], out);
        };
        let exact = |a: usize, l: usize| {
            problem.score_grid(
                eval.examples.example(l),
                &action_indices[a * n_out..(a + 1) * n_out],
            )
        };
        let table = &mut eval.table;
        // The grid evaluator's tables hold the keys until they are judged;
        // the scan evaluator's bits need room of their own meanwhile.
        let n_ex = table.max_sf.len();
        let mut scan_keys = Vec::new();
        let identity: Vec<u32>;
        let keys = match &mut eval.tables {
            Tables::Grid(g) => g.key_slots(),
            Tables::Scan(_) => {
                scan_keys = vec![0u16; n_act * n_ex];
                identity = (0..n_ex as u32).collect();
                Some(KeySlots {
                    keys: &mut scan_keys,
                    stride: n_ex,
                    slots: &identity,
                })
            }
        };
        let keys = keys.ok_or(FitnessError::Empty)?;
        best_actions(&column, keys, &mut table.max_sf, &mut table.best_action)?;
        let judge = Judge::new(&exact, &table.max_sf, delta);
        match &mut eval.tables {
            Tables::Grid(g) => g.fill(&judge),
            Tables::Scan(s) => s.fill(&judge, &scan_keys),
        }
        Ok(())
    }

    /// The evaluator of `problem` with its score table and tables still
    /// zero (filled by [`Self::build_shared`] or read by
    /// [`Self::from_tables_file`]).
    fn skeleton(
        problem: Arc<dyn Problem + Send + Sync>,
        delta: f64,
        kind: EvaluatorKind,
    ) -> Result<Self, FitnessError> {
        let inputs = problem.inputs();
        let outputs = problem.outputs();
        let examples = problem.examples().clone();
        let actions = ActionGrid::new(outputs);
        let layout = GenomeLayout::new(inputs, outputs);
        let n_ex = examples.len();
        let n_act = actions.len();
        check_shape(kind, &examples, inputs.len(), outputs.len(), n_act)?;

        let n_out = outputs.len();
        let mut action_indices = vec![0u16; n_act * n_out];
        for (a, idx) in action_indices.chunks_exact_mut(n_out).enumerate() {
            actions.decode(a, idx);
        }

        let sf_bits = if n_ex <= usize::from(u16::MAX) {
            (u32::MAX / n_ex as u32).ilog2().min(24)
        } else {
            24
        };
        let tables = match kind {
            EvaluatorKind::Grid => Tables::Grid(GridTables::new(examples.dims(), n_act)),
            EvaluatorKind::Scan => Tables::Scan(ScanTables::new(n_ex, n_act)),
        };
        let table = ScoreTable {
            max_sf: vec![0.0f64; n_ex],
            best_action: vec![0u32; n_ex],
            delta,
            sf_bits,
        };
        let mut action_strides = vec![1usize; n_out];
        for k in (0..n_out.saturating_sub(1)).rev() {
            action_strides[k] = action_strides[k + 1] * outputs[k + 1].steps();
        }
        Ok(Self {
            problem,
            action_indices,
            layout,
            actions,
            action_strides,
            examples,
            table,
            kind,
            tables,
        })
    }

    /// Writes the score table and the tables into `path` (a temporary
    /// file beside it, then a rename, so no reader sees half a file),
    /// tagged with `digest` (the workload's) for
    /// [`Self::from_tables_file`].
    pub fn write_tables_file(&self, path: &std::path::Path, digest: u64) -> std::io::Result<()> {
        let tmp = beside_as_tmp(path);
        let written = (|| {
            let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
            self.write_tables(&mut w, digest)?;
            w.into_inner()
                .map_err(std::io::IntoInnerError::into_error)?
                .sync_all()
        })();
        match written {
            Ok(()) => std::fs::rename(&tmp, path),
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                Err(e)
            }
        }
    }

    /// The bytes of a tables file ([`Self::write_tables_file`]) for a
    /// worker on another host ([`Self::from_tables_bytes`]), if they are
    /// at most `max_bytes` and this host is little-endian (the cells are
    /// in native order); `None` otherwise (such a worker builds its own).
    pub fn tables_bytes(&self, digest: u64, max_bytes: usize) -> Option<Vec<u8>> {
        let (_, _, cells) = self.tables.file_shape();
        let len = self.cells_offset() + cells.len();
        if !cfg!(target_endian = "little") || len > max_bytes {
            return None;
        }
        let mut bytes = Vec::with_capacity(len);
        self.write_tables(&mut bytes, digest).ok()?;
        Some(bytes)
    }

    /// Writes the layout of a tables file ([`shared`]) into `w`.
    fn write_tables(&self, w: &mut impl std::io::Write, digest: u64) -> std::io::Result<()> {
        self.write_header(w, digest)?;
        w.write_all(self.tables.file_shape().2)
    }

    /// Byte offset of the cells in a tables file: the header and the
    /// score table (12 bytes per example), padded to 8.
    fn cells_offset(&self) -> usize {
        shared::align8(shared::HEADER_BYTES + 12 * self.examples.len())
    }

    /// Writes a tables file's bytes before its cells into `w`: the
    /// header, the score table, the padding.
    fn write_header(&self, w: &mut impl std::io::Write, digest: u64) -> std::io::Result<()> {
        let (n_ex, n_act) = (self.examples.len(), self.actions.len());
        let (kind, cells_len, _) = self.tables.file_shape();
        let header = [
            shared::MAGIC,
            digest,
            kind,
            n_ex as u64,
            n_act as u64,
            cells_len as u64,
            u64::from(self.table.sf_bits),
            self.table.delta.to_bits(),
        ];
        for h in header {
            w.write_all(&h.to_le_bytes())?;
        }
        w.write_all(bytemuck::cast_slice(&self.table.max_sf))?;
        w.write_all(bytemuck::cast_slice(&self.table.best_action))?;
        let at = shared::HEADER_BYTES + 12 * n_ex;
        w.write_all(&vec![0u8; self.cells_offset() - at])
    }

    /// The evaluator of `problem` with the tables of a file written by
    /// [`Self::write_tables_file`] for the same workload (`digest`),
    /// mapped read-only rather than built: a worker's prepare step. The
    /// file must match in every size, δ and the digest; a mismatch is an
    /// error (the caller builds its own tables instead).
    pub fn from_tables_file(
        problem: Arc<dyn Problem + Send + Sync>,
        delta: f64,
        kind: EvaluatorKind,
        path: &std::path::Path,
        digest: u64,
    ) -> Result<Self, FitnessError> {
        let bad = tables_file_error(path);
        let mut eval = Self::skeleton(problem, delta, kind)?;
        let file = std::fs::File::open(path).map_err(|e| bad(e.to_string()))?;
        let map = Arc::new(shared::map_file(&file).map_err(|e| bad(e.to_string()))?);
        let (at, len) = eval.read_score_table(&map, digest).map_err(bad)?;
        eval.tables
            .map_cells(map, at, len)
            .ok_or_else(|| bad("the table is cut short or misaligned".into()))?;
        Ok(eval)
    }

    /// [`Self::from_tables_file`] for the bytes of such a file, received
    /// from the coordinator ([`Self::tables_bytes`]): the evaluator owns a
    /// copy of the cells. Refused on a big-endian host.
    pub fn from_tables_bytes(
        problem: Arc<dyn Problem + Send + Sync>,
        delta: f64,
        kind: EvaluatorKind,
        bytes: &[u8],
        digest: u64,
    ) -> Result<Self, FitnessError> {
        let bad = |why: String| FitnessError::TablesFile {
            path: "<the coordinator's tables>".into(),
            why,
        };
        if !cfg!(target_endian = "little") {
            return Err(bad("this host is big-endian".into()));
        }
        let mut eval = Self::skeleton(problem, delta, kind)?;
        let (at, len) = eval.read_score_table(bytes, digest).map_err(bad)?;
        eval.tables
            .own_cells(bytes, at, len)
            .ok_or_else(|| bad("the table is cut short".into()))?;
        Ok(eval)
    }

    /// Checks the header of tables-file `bytes` against this evaluator
    /// and `digest`, and reads the score table; where the cells start and
    /// how many they are.
    fn read_score_table(&mut self, bytes: &[u8], digest: u64) -> Result<(usize, usize), String> {
        let word = |i: usize| -> Option<u64> {
            let b = bytes.get(8 * i..8 * i + 8)?;
            Some(u64::from_le_bytes(b.try_into().ok()?))
        };
        let header: Vec<u64> = (0..8).map_while(word).collect();
        if header.len() != 8 || header[0] != shared::MAGIC {
            return Err("not a fuzzy-irl tables file".into());
        }
        let (n_ex, n_act) = (self.examples.len(), self.actions.len());
        let (kind_code, cells_len, _) = self.tables.file_shape();
        let expected = [
            ("workload digest", digest),
            ("evaluator", kind_code),
            ("examples", n_ex as u64),
            ("actions", n_act as u64),
            ("table cells", cells_len as u64),
            ("SF bits", u64::from(self.table.sf_bits)),
            ("delta", self.table.delta.to_bits()),
        ];
        for (i, (what, want)) in expected.iter().enumerate() {
            if header[i + 1] != *want {
                return Err(format!("{what} is {}, this run's is {want}", header[i + 1]));
            }
        }
        let max_at = shared::HEADER_BYTES;
        let best_at = max_at + 8 * n_ex;
        let cells_at = self.cells_offset();
        let read = |at: usize, len: usize| {
            bytes
                .get(at..at + len)
                .ok_or_else(|| format!("shorter than its {cells_at}-byte score table"))
        };
        // Copied (not cast): received bytes need not be aligned.
        self.table.max_sf = bytemuck::pod_collect_to_vec(read(max_at, 8 * n_ex)?);
        self.table.best_action = bytemuck::pod_collect_to_vec(read(best_at, 4 * n_ex)?);
        if self.table.best_action.iter().any(|&a| a as usize >= n_act) {
            return Err("a best action beyond the action grid".into());
        }
        Ok((cells_at, cells_len))
    }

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
