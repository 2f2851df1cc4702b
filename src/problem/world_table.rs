//! A wall-following problem whose examples' scores come from a table
//! measured in the world ([`crate::survey`] builds it): a visited cell
//! of the example grid scores each action by the table, an unvisited one
//! by the forward model, or is not an example.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::problem::wall_following::WallFollowing;
use crate::problem::{ActionGrid, ExampleSet, Problem, Variable};

/// What a cell of the example grid that no visit reached scores.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unvisited {
    /// The forward model's SF, as without a measured table: every cell of
    /// the grid stays an example.
    #[default]
    ForwardModel,
    /// Left out of the example set: only visited cells are examples (the
    /// `scan` evaluator).
    Omit,
}

/// The measured score table: for every visited cell of the example grid,
/// the mean SF of every action over the cell's visits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasuredTable {
    /// Cells of the full example grid (row-major), ascending.
    pub cells: Vec<u32>,
    /// Visits scored per cell.
    pub visits: Vec<u32>,
    /// Number of actions (a row's length).
    pub actions: u32,
    /// `cells.len() × actions` mean SF, row per cell.
    pub scores: Vec<f64>,
    /// Visits recorded in all (before the per-cell limit).
    pub visits_recorded: u64,
    /// Visits scored by a look-ahead (each drives every action).
    pub lookaheads: u64,
}

impl MeasuredTable {
    /// The scores of the `row`-th visited cell, in action order.
    pub fn row(&self, row: usize) -> &[f64] {
        let n = self.actions as usize;
        &self.scores[row * n..(row + 1) * n]
    }
}

/// The wall-following problem with its examples' scores taken from a
/// [`MeasuredTable`]: a visited cell's SF is the table's, an unvisited
/// one's the forward model's (or it is not an example).
#[derive(Debug, Clone)]
pub struct MeasuredProblem {
    base: WallFollowing,
    table: Arc<MeasuredTable>,
    /// Full-grid cell → row of the table (`u32::MAX`: unvisited).
    row_of: Vec<u32>,
    examples: ExampleSet,
    omit: bool,
    /// Row-major strides of the inputs' full grid.
    strides: Vec<usize>,
    actions: ActionGrid,
}

impl MeasuredProblem {
    /// The problem of `base` with the scores of `table`; `unvisited` says
    /// what becomes of cells no visit reached. Fails if the table does not
    /// fit the problem's grids.
    pub fn new(
        base: WallFollowing,
        table: Arc<MeasuredTable>,
        unvisited: Unvisited,
    ) -> Result<Self, String> {
        let inputs = base.inputs().to_vec();
        let dims: Vec<usize> = inputs.iter().map(Variable::steps).collect();
        let total: usize = dims.iter().product();
        let actions = ActionGrid::new(base.outputs());
        if table.actions as usize != actions.len()
            || table.scores.len() != table.cells.len() * actions.len()
            || table.visits.len() != table.cells.len()
        {
            return Err(format!(
                "a table of {} actions for a problem of {}",
                table.actions,
                actions.len()
            ));
        }
        let mut row_of = vec![u32::MAX; total];
        for (r, &c) in table.cells.iter().enumerate() {
            match row_of.get_mut(c as usize) {
                Some(slot) if *slot == u32::MAX => *slot = r as u32,
                _ => return Err(format!("cell {c} is outside the grid or listed twice")),
            }
        }
        let mut strides = vec![1usize; dims.len()];
        for j in (0..dims.len().saturating_sub(1)).rev() {
            strides[j] = strides[j + 1] * dims[j + 1];
        }
        let omit = unvisited == Unvisited::Omit;
        let examples = if omit {
            let rows: Vec<Vec<u16>> = table
                .cells
                .iter()
                .map(|&c| cell_indices(&strides, c))
                .collect();
            ExampleSet::from_rows(&inputs, &rows)?
        } else {
            base.examples().clone()
        };
        Ok(Self {
            base,
            table,
            row_of,
            examples,
            omit,
            strides,
            actions,
        })
    }

    /// The table.
    pub fn table(&self) -> &MeasuredTable {
        &self.table
    }

    /// The visited cells where some action's table score differs from the
    /// forward model's.
    pub fn cells_changed(&self) -> usize {
        let outputs = self.base.outputs();
        let mut action = vec![0u16; outputs.len()];
        let n = self.actions.len();
        self.table
            .cells
            .iter()
            .enumerate()
            .filter(|&(r, &c)| {
                let example = cell_indices(&self.strides, c);
                (0..n).any(|a| {
                    self.actions.decode(a, &mut action);
                    self.table.row(r)[a] != self.base.score_grid(&example, &action)
                })
            })
            .count()
    }

    fn row(&self, example: &[u16]) -> Option<usize> {
        let cell: usize = example
            .iter()
            .zip(&self.strides)
            .map(|(&i, &s)| usize::from(i) * s)
            .sum();
        match self.row_of.get(cell) {
            Some(&r) if r != u32::MAX => Some(r as usize),
            _ => None,
        }
    }
}

/// The grid indices of full-grid `cell`, for row-major `strides`.
fn cell_indices(strides: &[usize], cell: u32) -> Vec<u16> {
    let mut rest = cell as usize;
    strides
        .iter()
        .map(|&s| {
            let i = rest / s;
            rest %= s;
            i as u16
        })
        .collect()
}

impl Problem for MeasuredProblem {
    fn name(&self) -> &str {
        self.base.name()
    }

    fn inputs(&self) -> &[Variable] {
        self.base.inputs()
    }

    fn outputs(&self) -> &[Variable] {
        self.base.outputs()
    }

    fn examples(&self) -> &ExampleSet {
        &self.examples
    }

    /// The table's score where `inputs` and `outputs` lie on their grids
    /// in a visited cell; the forward model's elsewhere.
    fn score(&self, inputs: &[f64], outputs: &[f64]) -> f64 {
        let on_grid = |vars: &[Variable], xs: &[f64]| -> Option<Vec<u16>> {
            vars.iter()
                .zip(xs)
                .map(|(v, &x)| {
                    let i = v.nearest_index(x);
                    (v.value(i) == x).then_some(i)
                })
                .collect()
        };
        match (
            on_grid(self.inputs(), inputs),
            on_grid(self.outputs(), outputs),
        ) {
            (Some(e), Some(a)) => self.score_grid(&e, &a),
            _ => self.base.score(inputs, outputs),
        }
    }

    fn score_grid(&self, example: &[u16], action: &[u16]) -> f64 {
        match self.row(example) {
            Some(r) => self.table.row(r)[self.actions.index(action.iter().copied())],
            None => self.base.score_grid(example, action),
        }
    }

    fn prepare_scoring(&self) {
        if !self.omit {
            self.base.prepare_scoring();
        }
    }

    fn score_examples(&self, action: &[u16], out: &mut [f64]) {
        let a = self.actions.index(action.iter().copied());
        if self.omit {
            for (r, o) in out.iter_mut().enumerate() {
                *o = self.table.row(r)[a];
            }
            return;
        }
        self.base.score_examples(action, out);
        for (r, &c) in self.table.cells.iter().enumerate() {
            if let Some(o) = out.get_mut(c as usize) {
                *o = self.table.row(r)[a];
            }
        }
    }
}
