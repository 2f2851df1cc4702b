//! The chromosome of eq. (6): `(b₁, c₁, …, b_NV, c_NV)`, stored as grid
//! indices (genes start at example values and move by ±p, so they never
//! leave the precision grid).
//!
//! Inputs: the term's trapezoid is `Trapezoid::from_grid(var, b, c)`; on
//! the example grid its support is exactly the index box `b..=c`.
//! Outputs are crisp (section 4): the consequent value is the grid point at
//! index `⌊(b + c) / 2⌋`, the centre of `[b, c]` rounded down onto the grid,
//! so every rule's action is one of the precomputed actions.

use serde::{Deserialize, Serialize};

use crate::problem::{ActionGrid, Variable};

/// Genes per variable.
pub const GENES_PER_VARIABLE: usize = 2;

/// The shape of a genome: grid extents of the inputs, then the outputs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GenomeLayout {
    steps: Vec<u16>,
    n_inputs: usize,
}

impl GenomeLayout {
    /// The layout for these input and output variables.
    pub fn new(inputs: &[Variable], outputs: &[Variable]) -> Self {
        let steps = inputs
            .iter()
            .chain(outputs)
            .map(|v| v.steps().min(usize::from(u16::MAX)) as u16)
            .collect();
        Self {
            steps,
            n_inputs: inputs.len(),
        }
    }

    /// Number of genes, `2 · NV`.
    pub fn genes(&self) -> usize {
        GENES_PER_VARIABLE * self.steps.len()
    }

    /// Number of input variables `NA`.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// Number of variables `NV`.
    pub fn n_variables(&self) -> usize {
        self.steps.len()
    }

    /// Highest grid index of the variable that gene `g` belongs to.
    pub fn max_index(&self, g: usize) -> u16 {
        self.steps[g / GENES_PER_VARIABLE] - 1
    }

    /// The inclusive index box `(b, c)` of input `j`.
    pub fn input_range(&self, genes: &[u16], j: usize) -> (u16, u16) {
        (genes[2 * j], genes[2 * j + 1])
    }

    /// Grid index of output `k`'s crisp value: `⌊(b + c) / 2⌋`.
    pub fn output_index(&self, genes: &[u16], k: usize) -> u16 {
        let g = 2 * (self.n_inputs + k);
        ((u32::from(genes[g]) + u32::from(genes[g + 1])) / 2) as u16
    }

    /// The action index of a genome's consequent.
    pub fn action(&self, genes: &[u16], actions: &ActionGrid) -> usize {
        let n_out = self.steps.len() - self.n_inputs;
        actions.index((0..n_out).map(|k| self.output_index(genes, k)))
    }

    /// Repair after crossover and mutation: swap `b` and `c` wherever
    /// `b > c`, so every term is ordered.
    pub fn repair(&self, genes: &mut [u16]) {
        for pair in genes.chunks_exact_mut(GENES_PER_VARIABLE) {
            if pair[0] > pair[1] {
                pair.swap(0, 1);
            }
        }
    }

    /// Whether a genome is well formed: the right length, every gene on
    /// its variable's grid, and `b ≤ c` for every variable.
    pub fn is_valid(&self, genes: &[u16]) -> bool {
        genes.len() == self.genes()
            && genes
                .chunks_exact(GENES_PER_VARIABLE)
                .zip(&self.steps)
                .all(|(p, &s)| p[0] <= p[1] && p[1] < s)
    }

    /// Whether example `indices` lies in the genome's antecedent box,
    /// i.e. satisfies condition (2).
    pub fn fires_on(&self, genes: &[u16], indices: &[u16]) -> bool {
        indices
            .iter()
            .enumerate()
            .all(|(j, &x)| genes[2 * j] <= x && x <= genes[2 * j + 1])
    }

    /// A genome covering exactly one example with one action: `b = c` at
    /// the example's indices for inputs and the action's indices for outputs.
    pub fn point(&self, example: &[u16], action: &[u16]) -> Vec<u16> {
        example.iter().chain(action).flat_map(|&i| [i, i]).collect()
    }
}

/// A rule with its two fitness levels: an island's proposal for the
/// round, or a rule committed to the final rule base (then `ff` is the
/// number of examples it newly covered when committed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoredRule {
    /// Grid-index genome.
    pub genes: Vec<u16>,
    /// First-level fitness at the time it was found.
    pub ff: u32,
    /// Second-level fitness, eq. (7).
    pub asf: f64,
}

impl ScoredRule {
    /// Whether `self` beats `other`: higher FF, then higher ASF, then the
    /// lexicographically smaller genome (a fixed tie-break).
    pub fn beats(&self, other: &ScoredRule) -> bool {
        (self.ff, self.asf)
            .partial_cmp(&(other.ff, other.asf))
            .map(|o| match o {
                std::cmp::Ordering::Greater => true,
                std::cmp::Ordering::Less => false,
                std::cmp::Ordering::Equal => self.genes < other.genes,
            })
            .unwrap_or(false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Role;

    fn layout() -> (GenomeLayout, ActionGrid) {
        let v = |lower: f64, upper: f64, precision: f64, role| Variable {
            name: "v".into(),
            role,
            lower,
            upper,
            precision,
            unit: String::new(),
        };
        let inputs = [v(0.0, 3.0, 0.2, Role::Input), v(0.0, 2.7, 0.3, Role::Input)];
        let outputs = [
            v(-1.0, 1.0, 0.125, Role::Output),
            v(-1.0, 1.0, 0.05, Role::Output),
        ];
        (
            GenomeLayout::new(&inputs, &outputs),
            ActionGrid::new(&outputs),
        )
    }

    #[test]
    fn point_genome_fires_only_on_its_example_and_decodes_its_action() {
        let (l, actions) = layout();
        let g = l.point(&[3, 4], &[8, 20]);
        assert_eq!(g.len(), l.genes());
        assert!(l.is_valid(&g));
        assert!(l.fires_on(&g, &[3, 4]));
        assert!(!l.fires_on(&g, &[3, 5]));
        assert_eq!(l.action(&g, &actions), actions.index([8, 20]));
    }

    #[test]
    fn crisp_output_is_the_floor_midpoint() {
        let (l, _) = layout();
        let g = vec![0, 15, 0, 9, 3, 6, 10, 10];
        assert_eq!(l.output_index(&g, 0), 4);
        assert_eq!(l.output_index(&g, 1), 10);
    }

    #[test]
    fn repair_orders_every_pair() {
        let (l, _) = layout();
        let mut g = vec![5, 2, 1, 1, 16, 0, 40, 3];
        l.repair(&mut g);
        assert_eq!(g, vec![2, 5, 1, 1, 0, 16, 3, 40]);
        assert!(l.is_valid(&g));
        assert!(!l.is_valid(&[0, 16, 0, 0, 0, 0, 0, 0]));
    }
}
