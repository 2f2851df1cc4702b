//! From a refine genome to a rule base: which IRL rules are kept, how far
//! their feet are widened, and the repair that leaves no example of the
//! grid without a firing rule.
//!
//! Gene `i` is 0 when IRL rule `i` is dropped, and `1 + w` when it is kept
//! with its feet moved `w` grid steps outwards on every input (the core
//! `[b, c]` stays). With output tuning (`shift_steps = s > 0`) the genome
//! goes on with one gene per rule and output, `0 ..= 2s`: the rule's crisp
//! value on that output moves `gene − s` steps of its grid (clamped to the
//! universe; lateral tuning of the consequent). On the example grid a rule with feet `w` steps out
//! fires on the index box `b − w ..= c + w` (its feet themselves have
//! membership 0). After decoding, the repair walks the grid in row-major
//! order; an example where no kept rule fires widens, input by input, the
//! kept rule that needs the fewest extra steps to reach it (ties: the
//! larger FF, then the earlier rule). So every clamped input fires at
//! least one rule and the controller never falls back to a zero command
//! on the grid.
//!
//! Widening counts from the input's own feet: a rule of `learn` has its
//! feet one step out (widening 0), a rule of an earlier `refine` may have
//! them further out (its widening then is where gene 1 starts), so
//! refining a refined rule base starts from that rule base as it drives.

use crate::fuzzy::{FuzzyRule, Trapezoid};
use crate::problem::{Role, Variable, next_grid_point};
use crate::rules_file::{InputTerm, RuleRecord, RulesFile};

/// The term on `v` with core `(b, c)` (grid indices) and feet `w` steps
/// out: for `w = 0` the IRL term (eqs. 4-5); else `a = b − (1 + w)·p` and
/// `d = c + (1 + w)·p`, which may lie beyond the universe (inputs are
/// clamped to it, so the edge grid point still fires).
fn widened(v: &Variable, (b, c): (u16, u16), w: u16) -> Trapezoid {
    if w == 0 {
        return Trapezoid::from_grid(v, b, c);
    }
    let reach = f64::from(1 + w) * v.precision;
    let round = |x: f64| (x * 1e9).round() / 1e9;
    Trapezoid {
        a: round(v.value(b) - reach),
        b: v.value(b),
        c: v.value(c),
        d: round(v.value(c) + reach),
    }
}

/// One refine genome: a gene per IRL rule.
pub type RefineGenome = Vec<u8>;

/// The IRL rule base in grid indices, ready to decode genomes against.
#[derive(Debug, Clone)]
pub struct BaseRules {
    /// The input variables.
    pub inputs: Vec<Variable>,
    /// Per rule, per input: the core `(b, c)` as grid indices.
    pub cores: Vec<Vec<(u16, u16)>>,
    /// Per rule, per input: how many steps beyond `learn`'s the file's
    /// feet already are (0 for a rule of `learn`).
    pub base_widen: Vec<Vec<u16>>,
    /// Per rule: its FF when committed.
    pub ff: Vec<u32>,
    /// The rules as the file holds them.
    pub records: Vec<RuleRecord>,
    /// Grid steps per input.
    pub dims: Vec<usize>,
    /// The output variables.
    pub outputs: Vec<Variable>,
    /// Per rule, per output: the grid index of its crisp value.
    pub out_index: Vec<Vec<u16>>,
    /// Largest shift of an output value, grid steps (0: outputs stay).
    pub shift_steps: u8,
}

/// A decoded genome.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    /// Indices of the kept IRL rules, ascending.
    pub kept: Vec<usize>,
    /// Per kept rule, per input: how many steps its feet moved out (the
    /// genome's widening plus the repair's).
    pub widen: Vec<Vec<u16>>,
    /// Per kept rule, per output: the grid index of its crisp value.
    pub outputs: Vec<Vec<u16>>,
}

/// Why a rules file cannot be refined.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "rules[{rule}].inputs[{input}]: expected shoulders on the grid of `{variable}` (lower + k x precision) and feet a whole number of its steps out, the same on both sides (as `learn` and `refine` write them), got a = {a}, b = {b}, c = {c}, d = {d}"
)]
pub struct OffGrid {
    /// Rule index.
    pub rule: usize,
    /// Input index.
    pub input: usize,
    /// Variable name.
    pub variable: String,
    /// The term found.
    pub a: f64,
    /// See `a`.
    pub b: f64,
    /// See `a`.
    pub c: f64,
    /// See `a`.
    pub d: f64,
}

impl BaseRules {
    /// Reads the cores of every rule of `file` (already validated);
    /// `shift_steps` is the output tuning's range (0: none).
    pub fn new(file: &RulesFile, shift_steps: u8) -> Result<Self, OffGrid> {
        let inputs = Variable::of_role(&file.variables, Role::Input);
        let outputs = Variable::of_role(&file.variables, Role::Output);
        let mut cores = Vec::with_capacity(file.rules.len());
        let mut base_widen = Vec::with_capacity(file.rules.len());
        for (r, rule) in file.rules.iter().enumerate() {
            let mut core = Vec::with_capacity(inputs.len());
            let mut widen = Vec::with_capacity(inputs.len());
            for (j, (t, v)) in rule.inputs.iter().zip(&inputs).enumerate() {
                let (b, c) = (v.nearest_index(t.b), v.nearest_index(t.c));
                let off = || OffGrid {
                    rule: r,
                    input: j,
                    variable: v.name.clone(),
                    a: t.a,
                    b: t.b,
                    c: t.c,
                    d: t.d,
                };
                let tol = 1e-6 * v.precision;
                if (v.value(b) - t.b).abs() > tol || (v.value(c) - t.c).abs() > tol {
                    return Err(off());
                }
                // The widening whose term is the file's (either foot
                // may sit on the universe's edge as `learn` clamps it).
                let steps =
                    |x: f64| ((x / v.precision).round().max(1.0) - 1.0).min(f64::from(u16::MAX));
                let w = steps(t.b - t.a).max(steps(t.d - t.c)) as u16;
                let term = widened(v, (b, c), w);
                let same = [(term.a, t.a), (term.d, t.d)]
                    .iter()
                    .all(|(x, y)| (x - y).abs() <= tol);
                if !same {
                    return Err(off());
                }
                core.push((b, c));
                widen.push(w);
            }
            cores.push(core);
            base_widen.push(widen);
        }
        let out_index = file
            .rules
            .iter()
            .map(|r| {
                r.outputs
                    .iter()
                    .zip(&outputs)
                    .map(|(o, v)| v.nearest_index(o.value))
                    .collect()
            })
            .collect();
        Ok(Self {
            dims: inputs.iter().map(Variable::steps).collect(),
            inputs,
            cores,
            base_widen,
            ff: file.rules.iter().map(|r| r.ff).collect(),
            records: file.rules.clone(),
            outputs,
            out_index,
            shift_steps,
        })
    }

    /// Number of IRL rules (the selection genes).
    pub fn len(&self) -> usize {
        self.cores.len()
    }

    /// Genes of a genome: the selection genes, then (with output tuning)
    /// one per rule and output.
    pub fn genome_len(&self) -> usize {
        if self.shift_steps == 0 {
            self.len()
        } else {
            self.len() * (1 + self.outputs.len())
        }
    }

    /// The genome that keeps `selection` (one gene per rule) with every
    /// output where it was.
    pub fn genome(&self, selection: &[u8]) -> RefineGenome {
        let mut g = selection.to_vec();
        g.resize(self.genome_len(), self.shift_steps);
        g
    }

    /// Whether there are no rules.
    pub fn is_empty(&self) -> bool {
        self.cores.is_empty()
    }

    /// Caps the kept rules at `max_rules`, dropping the kept rules with
    /// the smallest FF (the later one first on ties). Changes `genome`.
    pub fn cap(&self, genome: &mut [u8], max_rules: usize) {
        let n = self.len().min(genome.len());
        let mut kept: Vec<usize> = (0..n).filter(|&i| genome[i] > 0).collect();
        if kept.len() <= max_rules {
            return;
        }
        kept.sort_by(|&a, &b| self.ff[b].cmp(&self.ff[a]).then(a.cmp(&b)));
        for &i in &kept[max_rules..] {
            genome[i] = 0;
        }
    }

    /// Decodes a genome (already capped) and repairs its coverage of the
    /// example grid.
    pub fn decode(&self, genome: &[u8]) -> Decoded {
        let n = self.len().min(genome.len());
        let kept: Vec<usize> = (0..n).filter(|&i| genome[i] > 0).collect();
        let n_in = self.inputs.len();
        let n_out = self.outputs.len();
        let mut widen: Vec<Vec<u16>> = kept
            .iter()
            .map(|&i| {
                self.base_widen[i]
                    .iter()
                    .map(|&w| w + u16::from(genome[i] - 1))
                    .collect()
            })
            .collect();
        let s = i32::from(self.shift_steps);
        let outputs: Vec<Vec<u16>> = kept
            .iter()
            .map(|&i| {
                (0..n_out)
                    .map(|k| {
                        let base = i32::from(self.out_index[i][k]);
                        let gene = genome.get(n + i * n_out + k).map_or(s, |&g| i32::from(g));
                        let last = self.outputs[k].steps() as i32 - 1;
                        if s == 0 {
                            base as u16
                        } else {
                            (base + gene - s).clamp(0, last) as u16
                        }
                    })
                    .collect()
            })
            .collect();
        if kept.is_empty() {
            return Decoded {
                kept,
                widen,
                outputs,
            };
        }
        // Per kept rule, per input: the box it fires on, [lo, hi].
        let fires_on = |i: usize, j: usize, w: u16| {
            let (b, c) = self.cores[i][j];
            (i32::from(b) - i32::from(w), i32::from(c) + i32::from(w))
        };
        let mut boxes: Vec<Vec<(i32, i32)>> = kept
            .iter()
            .zip(&widen)
            .map(|(&i, w)| (0..n_in).map(|j| fires_on(i, j, w[j])).collect())
            .collect();
        // Grid steps from `x` into the interval `[lo, hi]` (0 inside).
        let gap = |(lo, hi): (i32, i32), x: i32| (lo - x).max(x - hi).max(0);
        let mut cursor = vec![0u16; n_in];
        loop {
            let e: Vec<i32> = cursor.iter().map(|&x| i32::from(x)).collect();
            let extra = |k: usize| -> i32 { (0..n_in).map(|j| gap(boxes[k][j], e[j])).sum() };
            if (0..kept.len()).all(|k| extra(k) > 0) {
                // The kept rule needing the fewest extra steps; its feet
                // move out symmetrically, as far as the example needs.
                let best = (0..kept.len())
                    .min_by(|&a, &b| {
                        extra(a)
                            .cmp(&extra(b))
                            .then(self.ff[kept[b]].cmp(&self.ff[kept[a]]))
                            .then(a.cmp(&b))
                    })
                    .unwrap_or(0);
                for j in 0..n_in {
                    widen[best][j] += gap(boxes[best][j], e[j]) as u16;
                    boxes[best][j] = fires_on(kept[best], j, widen[best][j]);
                }
            }
            if !next_grid_point(&mut cursor, &self.dims) {
                break;
            }
        }
        Decoded {
            kept,
            widen,
            outputs,
        }
    }

    /// The trapezoid of rule `i`'s term on input `j` with feet `w` steps
    /// out: for `w = 0` the IRL term (eqs. 4-5); else `a = b − (1 + w)·p`
    /// and `d = c + (1 + w)·p`, which may lie beyond the universe (inputs
    /// are clamped to it, so the edge grid point still fires).
    pub fn term(&self, i: usize, j: usize, w: u16) -> Trapezoid {
        widened(&self.inputs[j], self.cores[i][j], w)
    }

    /// The rules of the input file as it drives: every rule, with the
    /// file's own feet and crisp values.
    pub fn input_rules(&self) -> Vec<FuzzyRule> {
        (0..self.len())
            .map(|i| FuzzyRule {
                antecedent: (0..self.inputs.len())
                    .map(|j| self.term(i, j, self.base_widen[i][j]))
                    .collect(),
                consequent: self.records[i].outputs.iter().map(|o| o.value).collect(),
            })
            .collect()
    }

    /// The rules of a decoded genome, as inference rules.
    pub fn fuzzy_rules(&self, d: &Decoded) -> Vec<FuzzyRule> {
        d.kept
            .iter()
            .zip(&d.widen)
            .zip(&d.outputs)
            .map(|((&i, w), out)| FuzzyRule {
                antecedent: (0..self.inputs.len())
                    .map(|j| self.term(i, j, w[j]))
                    .collect(),
                consequent: out
                    .iter()
                    .zip(&self.outputs)
                    .map(|(&x, v)| v.value(x))
                    .collect(),
            })
            .collect()
    }

    /// The rules of a decoded genome, as `rules.json` records (the IRL
    /// record with its feet moved and, with output tuning, its crisp values
    /// moved; the output genes then name the new grid index as `b = c`).
    pub fn records(&self, d: &Decoded) -> Vec<RuleRecord> {
        let n_in = self.inputs.len();
        d.kept
            .iter()
            .zip(&d.widen)
            .zip(&d.outputs)
            .map(|((&i, w), out)| {
                let mut r = self.records[i].clone();
                r.inputs = (0..n_in)
                    .map(|j| InputTerm::new(&self.inputs[j].name, self.term(i, j, w[j])))
                    .collect();
                for (k, (&x, v)) in out.iter().zip(&self.outputs).enumerate() {
                    if x != self.out_index[i][k] {
                        r.outputs[k].value = v.value(x);
                        for g in [2 * (n_in + k), 2 * (n_in + k) + 1] {
                            if let Some(gene) = r.genes.get_mut(g) {
                                *gene = x;
                            }
                        }
                    }
                }
                r
            })
            .collect()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::Config;

    /// A hand-made rules file of `n_rules` rules on the default variables.
    pub(crate) fn irl_like(n_rules: usize) -> RulesFile {
        // A small hand-made rules file on the default variables: rules
        // with one-example cores spread over the grid.
        let cfg = Config::embedded_default().unwrap();
        let inputs = Variable::of_role(&cfg.variables, Role::Input);
        let outputs = Variable::of_role(&cfg.variables, Role::Output);
        let rules = (0..n_rules)
            .map(|k| RuleRecord {
                inputs: inputs
                    .iter()
                    .enumerate()
                    .map(|(j, v)| {
                        let idx = ((k * (j + 3)) % v.steps()) as u16;
                        InputTerm::new(&v.name, Trapezoid::from_grid(v, idx, idx))
                    })
                    .collect(),
                outputs: outputs
                    .iter()
                    .map(|v| crate::rules_file::OutputValue {
                        variable: v.name.clone(),
                        value: v.lower,
                    })
                    .collect(),
                ff: (n_rules - k) as u32,
                asf: 0.0,
                genes: Vec::new(),
            })
            .collect();
        RulesFile {
            format: crate::rules_file::RULES_FORMAT.into(),
            problem: "wall-following".into(),
            seed: 1,
            delta: cfg.delta,
            islands: 1,
            complete: false,
            examples_total: 0,
            examples_covered: 0,
            variables: cfg.variables.clone(),
            rules,
            config: cfg,
        }
    }

    fn fires_everywhere(base: &BaseRules, d: &Decoded) -> bool {
        let rules = base.fuzzy_rules(d);
        let mut cursor = vec![0u16; base.inputs.len()];
        loop {
            let x: Vec<f64> = cursor
                .iter()
                .zip(&base.inputs)
                .map(|(&i, v)| v.value(i))
                .collect();
            let fires = rules.iter().any(|r| {
                r.antecedent
                    .iter()
                    .zip(&x)
                    .all(|(t, &xi)| t.membership(xi) > 0.0)
            });
            if !fires {
                return false;
            }
            if !next_grid_point(&mut cursor, &base.dims) {
                return true;
            }
        }
    }

    #[test]
    fn unwidened_terms_are_the_irl_terms() {
        let file = irl_like(5);
        let base = BaseRules::new(&file, 0).unwrap();
        for i in 0..5 {
            for j in 0..4 {
                let t = &file.rules[i].inputs[j];
                assert_eq!(
                    base.term(i, j, 0),
                    Trapezoid {
                        a: t.a,
                        b: t.b,
                        c: t.c,
                        d: t.d
                    }
                );
            }
        }
    }

    #[test]
    fn a_refined_file_is_read_back_with_its_own_feet() {
        let file = irl_like(12);
        let base = BaseRules::new(&file, 2).unwrap();
        assert!(base.base_widen.iter().flatten().all(|&w| w == 0));
        // Three rules kept, one widened by the genome, the repair widening
        // the rest; two outputs moved.
        let mut g = base.genome(&{
            let mut sel = vec![0u8; 12];
            (sel[2], sel[5], sel[9]) = (3, 1, 1);
            sel
        });
        g[12 + 5 * 2] = 4;
        g[12 + 9 * 2 + 1] = 0;
        let d = base.decode(&g);
        let mut refined = file.clone();
        refined.rules = base.records(&d);
        let again = BaseRules::new(&refined, 2).unwrap();
        // Widening counts from the refined feet: keeping every rule with
        // gene 1 is the refined base as it drives, and its input rules
        // are those the refinement drove.
        assert_eq!(again.base_widen, d.widen);
        assert_eq!(again.input_rules(), base.fuzzy_rules(&d));
        let all = again.decode(&again.genome(&[1, 1, 1]));
        assert_eq!(all.widen, d.widen);
        assert_eq!(again.fuzzy_rules(&all), base.fuzzy_rules(&d));
        // A foot moved off the steps (or one side only) is refused.
        let mut odd = refined.clone();
        odd.rules[0].inputs[1].a -= 0.5 * base.inputs[1].precision;
        assert_eq!(BaseRules::new(&odd, 2).unwrap_err().input, 1);
    }

    #[test]
    fn the_repair_leaves_no_grid_example_without_a_firing_rule() {
        let file = irl_like(12);
        let base = BaseRules::new(&file, 0).unwrap();
        for genome in [vec![1u8; 12], {
            let mut g = vec![0u8; 12];
            g[3] = 2;
            g[7] = 1;
            g
        }] {
            let d = base.decode(&genome);
            assert!(fires_everywhere(&base, &d));
            // The repair only widens.
            for (k, &i) in d.kept.iter().enumerate() {
                assert!(d.widen[k].iter().all(|&w| w >= u16::from(genome[i] - 1)));
            }
        }
    }

    #[test]
    fn the_cap_drops_the_smallest_ff_first() {
        let file = irl_like(6);
        let base = BaseRules::new(&file, 0).unwrap();
        let mut g = vec![1u8, 0, 3, 1, 1, 2];
        base.cap(&mut g, 3);
        // FF falls with the index: rules 0, 2 and 3 stay.
        assert_eq!(g, vec![1, 0, 3, 1, 0, 0]);
        let d = base.decode(&g);
        assert_eq!(d.kept, vec![0, 2, 3]);
        assert_eq!(base.records(&d).len(), 3);
    }

    #[test]
    fn output_genes_move_the_crisp_values_within_their_grid() {
        let file = irl_like(3);
        let base = BaseRules::new(&file, 2).unwrap();
        assert_eq!(base.genome_len(), 3 * 3);
        // Rules keep their outputs (every value is the lower end, index 0)
        // at the centre gene 2; gene 4 moves 2 steps up, gene 0 would move
        // below the universe and stays at its lower end.
        let mut g = base.genome(&[1, 1, 0]);
        assert_eq!(&g[3..], &[2, 2, 2, 2, 2, 2]);
        g[3] = 4;
        g[5] = 0;
        let d = base.decode(&g);
        assert_eq!(d.outputs, vec![vec![2, 0], vec![0, 0]]);
        let recs = base.records(&d);
        let v = &base.outputs[0];
        assert_eq!(recs[0].outputs[0].value, v.value(2));
        assert_eq!(recs[1].outputs, file.rules[1].outputs);
        assert_eq!(base.fuzzy_rules(&d)[0].consequent[0], v.value(2));
    }

    #[test]
    fn shoulders_off_the_grid_are_refused() {
        let mut file = irl_like(2);
        file.rules[1].inputs[2].b += 1.0;
        let err = BaseRules::new(&file, 0).unwrap_err();
        assert_eq!((err.rule, err.input), (1, 2));
    }
}
