//! A tiny problem with a known answer, to show the learner is not tied to
//! wall following (used by tests and benches).
//!
//! Inputs `x ∈ [0, 1]` (precision 0.1) and `y ∈ [0, 1]` (precision 0.25);
//! one output `u ∈ [−1, 1]` (precision 0.25). The ideal action is
//! `u* = 0.5` for `x < 0.5` and `u* = −0.5` otherwise, and
//! `SF = 1 / (1 + 10·|u − u*|)`. At δ = 1 the best rule base has exactly two
//! rules, `x ∈ [0, 0.4] → 0.5` and `x ∈ [0.5, 1] → −0.5`, both ignoring `y`.

use crate::problem::{ExampleSet, Problem, Role, Variable};

/// The two-region toy problem.
#[derive(Debug, Clone)]
pub struct Toy {
    inputs: Vec<Variable>,
    outputs: Vec<Variable>,
    examples: ExampleSet,
}

fn var(name: &str, role: Role, lower: f64, upper: f64, precision: f64) -> Variable {
    Variable::new(name, role, lower, upper, precision, "")
}

impl Toy {
    /// The toy problem over the full grid of its inputs.
    pub fn new() -> Self {
        let inputs = vec![
            var("x", Role::Input, 0.0, 1.0, 0.1),
            var("y", Role::Input, 0.0, 1.0, 0.25),
        ];
        let outputs = vec![var("u", Role::Output, -1.0, 1.0, 0.25)];
        let examples = ExampleSet::full_grid(&inputs);
        Self {
            inputs,
            outputs,
            examples,
        }
    }

    /// The toy problem over a chosen subset of grid points (scan only).
    pub fn with_examples(rows: &[Vec<u16>]) -> Result<Self, String> {
        let mut t = Self::new();
        t.examples = ExampleSet::from_rows(&t.inputs, rows)?;
        Ok(t)
    }

    /// The ideal action at `x`.
    pub fn ideal(x: f64) -> f64 {
        if x < 0.5 { 0.5 } else { -0.5 }
    }
}

impl Default for Toy {
    fn default() -> Self {
        Self::new()
    }
}

impl Problem for Toy {
    fn name(&self) -> &str {
        "toy"
    }
    fn inputs(&self) -> &[Variable] {
        &self.inputs
    }
    fn outputs(&self) -> &[Variable] {
        &self.outputs
    }
    fn examples(&self) -> &ExampleSet {
        &self.examples
    }
    fn score(&self, inputs: &[f64], outputs: &[f64]) -> f64 {
        1.0 / (1.0 + 10.0 * (outputs[0] - Self::ideal(inputs[0])).abs())
    }
}
