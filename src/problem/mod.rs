//! Learnable problems (paper, section 3): variables on precision grids, the
//! example set, and the score SF of an action on an example.
//!
//! The learner is generic over [`Problem`]; [`wall_following`] is the
//! paper's application (section 4).

pub mod toy;
pub mod wall_following;
pub mod world_table;

use serde::{Deserialize, Serialize};

/// Whether a variable is read by a rule's antecedent or set by its consequent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// An antecedent variable (`X_j` in eq. 1).
    Input,
    /// A consequent variable (`Y_k` in eq. 1).
    Output,
}

/// One linguistic variable: its universe `[lower, upper]` and precision `p`
/// (Table 1). The universe is discretised into `steps()` grid points
/// `lower + i·p`, `i = 0..steps()`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variable {
    /// Name, unique within a problem.
    pub name: String,
    /// Input or output.
    pub role: Role,
    /// Lower end of the universe of discourse.
    pub lower: f64,
    /// Upper end of the universe of discourse.
    pub upper: f64,
    /// Precision `p_n`: the grid step, and the step of a mutation.
    pub precision: f64,
    /// Unit of the values, for humans (e.g. `m`, `tenths_deg`).
    #[serde(default)]
    pub unit: String,
}

impl Variable {
    /// A variable of `role` over `[lower, upper]` with `precision`, in `unit`.
    pub fn new(name: &str, role: Role, lower: f64, upper: f64, precision: f64, unit: &str) -> Self {
        Self {
            name: name.into(),
            role,
            lower,
            upper,
            precision,
            unit: unit.into(),
        }
    }

    /// The variables of `vars` that have `role`, in order.
    pub fn of_role(vars: &[Variable], role: Role) -> Vec<Variable> {
        vars.iter().filter(|v| v.role == role).cloned().collect()
    }

    /// Number of grid points in the universe (`(upper - lower)/p + 1`).
    /// Assumes a validated variable (whole number of steps).
    pub fn steps(&self) -> usize {
        ((self.upper - self.lower) / self.precision).round() as usize + 1
    }

    /// The value of grid point `index`, rounded to 1e-9 so that grid
    /// values print as written (`0.6`, not `0.6000000000000001`).
    pub fn value(&self, index: u16) -> f64 {
        if usize::from(index) + 1 >= self.steps() {
            // Exactly the upper bound.
            self.upper
        } else {
            let v = self.lower + f64::from(index) * self.precision;
            (v * 1e9).round() / 1e9
        }
    }

    /// The grid index nearest to `value`, clamped to the universe.
    pub fn nearest_index(&self, value: f64) -> u16 {
        let last = self.steps() - 1;
        let i = ((value - self.lower) / self.precision).round();
        if i.is_nan() || i <= 0.0 {
            0
        } else {
            (i as usize).min(last) as u16
        }
    }

    /// Checks the variable's own invariants; returns the offending field and
    /// what was expected.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if self.name.trim().is_empty() {
            return Err(("name", "a non-empty name".into()));
        }
        for (field, v) in [
            ("lower", self.lower),
            ("upper", self.upper),
            ("precision", self.precision),
        ] {
            if !v.is_finite() {
                return Err((field, format!("a finite number, got {v}")));
            }
        }
        if self.lower >= self.upper {
            return Err((
                "upper",
                format!(
                    "upper > lower, got lower = {} and upper = {}",
                    self.lower, self.upper
                ),
            ));
        }
        if self.precision <= 0.0 {
            return Err((
                "precision",
                format!("precision > 0, got {}", self.precision),
            ));
        }
        let steps = (self.upper - self.lower) / self.precision;
        if (steps - steps.round()).abs() > 1e-6 * steps.max(1.0) {
            return Err((
                "precision",
                format!(
                    "a precision that divides the universe [{}, {}] into a whole number of steps, got {} ({steps:.4} steps)",
                    self.lower, self.upper, self.precision
                ),
            ));
        }
        if steps.round() + 1.0 > f64::from(u16::MAX) {
            return Err((
                "precision",
                format!(
                    "at most {} grid points per variable, got {}",
                    u16::MAX,
                    steps.round() + 1.0
                ),
            ));
        }
        Ok(())
    }
}

/// The training examples: points of the input grid, stored as grid indices.
///
/// A full grid (`is_full_grid`) lists every combination of input grid points
/// in row-major order (last input fastest); the `grid` evaluator relies on
/// that. Any other list (e.g. examples loaded from a file) works with the
/// `scan` evaluator.
#[derive(Debug, Clone)]
pub struct ExampleSet {
    /// Number of input variables.
    n_inputs: usize,
    /// Flat `len × n_inputs` grid indices.
    indices: Vec<u16>,
    /// Grid extents of the inputs.
    dims: Vec<usize>,
    /// True when `indices` is the full row-major grid.
    full_grid: bool,
}

/// Steps `cursor` to the next point of the row-major grid of extents
/// `dims` (the last index fastest); after the last point it wraps to all
/// zeros and returns false.
pub fn next_grid_point(cursor: &mut [u16], dims: &[usize]) -> bool {
    for j in (0..dims.len()).rev() {
        cursor[j] += 1;
        if usize::from(cursor[j]) < dims[j] {
            return true;
        }
        cursor[j] = 0;
    }
    false
}

/// The values of grid points `indices`, one per variable of `vars`.
pub fn grid_values(vars: &[Variable], indices: &[u16]) -> Vec<f64> {
    indices.iter().zip(vars).map(|(&i, v)| v.value(i)).collect()
}

impl ExampleSet {
    /// Every point of the inputs' grids, in row-major order.
    pub fn full_grid(inputs: &[Variable]) -> Self {
        let dims: Vec<usize> = inputs.iter().map(Variable::steps).collect();
        let total: usize = dims.iter().product();
        let mut indices = Vec::with_capacity(total * dims.len());
        let mut cursor = vec![0u16; dims.len()];
        for _ in 0..total {
            indices.extend_from_slice(&cursor);
            next_grid_point(&mut cursor, &dims);
        }
        Self {
            n_inputs: dims.len(),
            indices,
            dims,
            full_grid: true,
        }
    }

    /// An arbitrary list of grid points (rows of input grid indices).
    /// Fails with the first row whose length or index is out of range.
    pub fn from_rows(inputs: &[Variable], rows: &[Vec<u16>]) -> Result<Self, String> {
        let dims: Vec<usize> = inputs.iter().map(Variable::steps).collect();
        let mut indices = Vec::with_capacity(rows.len() * dims.len());
        for (r, row) in rows.iter().enumerate() {
            if row.len() != dims.len() {
                return Err(format!(
                    "example {r}: expected {} input indices, got {}",
                    dims.len(),
                    row.len()
                ));
            }
            for (j, &i) in row.iter().enumerate() {
                if usize::from(i) >= dims[j] {
                    return Err(format!(
                        "example {r}: index {i} of input `{}` is outside its grid 0..{}",
                        inputs[j].name, dims[j]
                    ));
                }
            }
            indices.extend_from_slice(row);
        }
        Ok(Self {
            n_inputs: dims.len(),
            indices,
            dims,
            full_grid: false,
        })
    }

    /// Number of examples.
    pub fn len(&self) -> usize {
        self.indices.len().checked_div(self.n_inputs).unwrap_or(0)
    }

    /// True when there are no examples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Grid indices of example `l`.
    pub fn example(&self, l: usize) -> &[u16] {
        &self.indices[l * self.n_inputs..(l + 1) * self.n_inputs]
    }

    /// Grid extents of the inputs.
    pub fn dims(&self) -> &[usize] {
        &self.dims
    }

    /// Whether this is the full row-major grid.
    pub fn is_full_grid(&self) -> bool {
        self.full_grid
    }
}

/// Grid extents and values of the output variables: the set of actions.
/// Action `a` is the row-major index over the outputs' grid points.
#[derive(Debug, Clone)]
pub struct ActionGrid {
    dims: Vec<usize>,
}

impl ActionGrid {
    /// The action grid of `outputs`.
    pub fn new(outputs: &[Variable]) -> Self {
        Self {
            dims: outputs.iter().map(Variable::steps).collect(),
        }
    }

    /// Number of actions.
    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    /// True when there are no outputs.
    pub fn is_empty(&self) -> bool {
        self.dims.is_empty()
    }

    /// Grid steps of each output.
    pub fn dims(&self) -> &[usize] {
        &self.dims
    }

    /// Row-major action index of per-output grid indices.
    pub fn index(&self, per_output: impl IntoIterator<Item = u16>) -> usize {
        per_output
            .into_iter()
            .zip(&self.dims)
            .fold(0, |acc, (i, &d)| acc * d + usize::from(i))
    }

    /// Per-output grid indices of action `a`, written into `out`.
    pub fn decode(&self, mut a: usize, out: &mut [u16]) {
        for (k, &d) in self.dims.iter().enumerate().rev() {
            out[k] = (a % d) as u16;
            a /= d;
        }
    }
}

/// A problem the IRL learner can learn a rule base for.
///
/// `score` is the paper's SF: the score in `[0, 1]` of the state the system
/// reaches after applying the action with output values `outputs` in the
/// situation with input values `inputs` (higher is better). It must be
/// finite and deterministic.
pub trait Problem: Sync {
    /// A short identifier written into outputs (e.g. `wall_following`).
    fn name(&self) -> &str;
    /// The antecedent variables, in the order of the genome and the grid.
    fn inputs(&self) -> &[Variable];
    /// The consequent variables, in genome order.
    fn outputs(&self) -> &[Variable];
    /// The training examples.
    fn examples(&self) -> &ExampleSet;
    /// SF of the action `outputs` on the example `inputs` (values, not indices).
    fn score(&self, inputs: &[f64], outputs: &[f64]) -> f64;

    /// SF on grid points given as indices (input indices of an example,
    /// output indices of an action). The default converts to values and
    /// calls [`Problem::score`]; a problem may answer faster from tables,
    /// but must return the same value.
    fn score_grid(&self, example: &[u16], action: &[u16]) -> f64 {
        self.score(
            &grid_values(self.inputs(), example),
            &grid_values(self.outputs(), action),
        )
    }

    /// Builds whatever caches scoring relies on, using every core. Called
    /// before scoring in parallel (a cache built lazily inside a rayon
    /// task could be asked for again by a task stolen while it is being
    /// built); scoring without it must still work. The default does
    /// nothing.
    fn prepare_scoring(&self) {}

    /// SF of every example, in [`ExampleSet`] order, against one action
    /// (output grid indices), into `out`. The default calls
    /// [`Problem::score_grid`] per example; a problem may order its work
    /// as its caches like, but must return the same values.
    fn score_examples(&self, action: &[u16], out: &mut [f64]) {
        let ex = self.examples();
        for (l, o) in out.iter_mut().enumerate() {
            *o = self.score_grid(ex.example(l), action);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn var(lower: f64, upper: f64, precision: f64) -> Variable {
        Variable {
            name: "x".into(),
            role: Role::Input,
            lower,
            upper,
            precision,
            unit: String::new(),
        }
    }

    #[test]
    fn table1_grid_sizes() {
        let steps: Vec<usize> = [
            var(0.0, 3.0, 0.2),
            var(0.0, 2.7, 0.3),
            var(-450.0, 450.0, 50.0),
            var(0.0, 1.0, 0.125),
            var(-1.0, 1.0, 0.125),
            var(-1.0, 1.0, 0.05),
        ]
        .iter()
        .map(Variable::steps)
        .collect();
        assert_eq!(steps, vec![16, 10, 19, 9, 17, 41]);
        assert_eq!(steps[..4].iter().product::<usize>(), 27_360);
        assert_eq!(steps[4] * steps[5], 697);
    }

    #[test]
    fn check_rejects_bad_universes() {
        assert_eq!(var(1.0, 1.0, 0.1).check().unwrap_err().0, "upper");
        assert_eq!(var(0.0, 1.0, 0.0).check().unwrap_err().0, "precision");
        assert_eq!(var(0.0, 1.0, 0.3).check().unwrap_err().0, "precision");
        assert_eq!(var(0.0, f64::NAN, 0.3).check().unwrap_err().0, "upper");
        assert!(var(0.0, 2.7, 0.3).check().is_ok());
    }

    #[test]
    fn values_and_nearest_index_round_trip() {
        let v = var(-1.0, 1.0, 0.05);
        for i in 0..v.steps() as u16 {
            assert_eq!(v.nearest_index(v.value(i)), i);
        }
        assert_eq!(v.value(40), 1.0);
        assert_eq!(v.nearest_index(-7.0), 0);
        assert_eq!(v.nearest_index(7.0), 40);
    }

    #[test]
    fn full_grid_is_row_major() {
        let vars = [var(0.0, 1.0, 0.5), var(0.0, 2.0, 1.0)];
        let ex = ExampleSet::full_grid(&vars);
        assert_eq!(ex.len(), 9);
        assert_eq!(ex.example(0), &[0, 0]);
        assert_eq!(ex.example(1), &[0, 1]);
        assert_eq!(ex.example(3), &[1, 0]);
        assert_eq!(ex.example(8), &[2, 2]);
        assert!(ExampleSet::from_rows(&vars, &[vec![3, 0]]).is_err());
        assert!(ExampleSet::from_rows(&vars, &[vec![0]]).is_err());
    }

    #[test]
    fn action_index_round_trips() {
        let g = ActionGrid::new(&[var(-1.0, 1.0, 0.125), var(-1.0, 1.0, 0.05)]);
        assert_eq!(g.len(), 697);
        let mut out = [0u16; 2];
        for a in [0, 1, 40, 41, 696] {
            g.decode(a, &mut out);
            assert_eq!(g.index(out), a);
        }
    }
}
