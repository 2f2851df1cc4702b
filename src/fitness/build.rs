//! Building an evaluator: SF of every (example, action) computed once, a
//! task per action, into each example's max and best action and a 16-bit
//! key per SF; then condition (3) judged from the keys (SF again only
//! where a key ties the threshold's) and each `grid` table prefix-summed
//! while in cache (`Evaluator::build`, `build_shared`, `build_into_file`).

use std::sync::Arc;

use rayon::prelude::*;

use super::*;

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
        if n_ex > GRID_MAX_EXAMPLES {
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
pub(super) struct KeySlots<'a> {
    pub(super) keys: &'a mut [u16],
    pub(super) stride: usize,
    pub(super) slots: &'a [u32],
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

/// Condition (3) of every (example, action), `SF > δ·max ∨ SF = max`,
/// from the first pass's [`sf_key`]s: a key above the threshold's accepts,
/// one below rejects (below the max's too: not the max), and only a tie
/// computes SF again, exactly.
pub(super) struct Judge<'a> {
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
    pub(super) fn accepts(&self, a: usize, l: usize, key: u16) -> bool {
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
    pub(super) fn skeleton(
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
}
