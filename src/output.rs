//! Output files of a learning run: `rules.json` (the rule base, with the
//! configuration and seed that made it) and `learn.json` (the run's
//! figures). Files are written to a temporary name and renamed, so a reader
//! never sees half a file.

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::fitness::Evaluator;
use crate::fuzzy::{Conjunction, FuzzyRule, RuleBase, Trapezoid};
use crate::genome::ScoredRule;
use crate::input::{InputError, read_input};
use crate::problem::{Role, Variable};

/// The most rules a `rules.json` may hold (the default grid has 27,360
/// examples, and every learned rule covers at least one).
pub const MAX_RULES: usize = 100_000;

/// Format tag of `rules.json`.
pub const RULES_FORMAT: &str = "fuzzy-irl/rules/1";

/// Writes `bytes` to `path` atomically: a temporary file in the same
/// directory, flushed to disk, then renamed over `path` (and the
/// directory flushed): a reader, or a run killed at any instant, sees the
/// old file or the new one, never part of one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        let (first, rest) = bytes.split_at(bytes.len() / 2);
        f.write_all(first)?;
        crate::fault::stall_if_writing(&name);
        f.write_all(rest)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        // The rename itself reaches the disk with the directory.
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Removes the temporary files [`write_atomic`] left in `dir` when its
/// process was killed before the rename (`.NAME.tmp.PID` where no process
/// PID runs any more), so a killed run leaves nothing half-written behind
/// once the next run starts there. Errors are ignored: a file that cannot
/// be removed is harmless, never read.
pub fn remove_stale_temporaries(dir: &Path) {
    remove_files_of_dead_processes(dir, |name| {
        name.strip_prefix('.')
            .and_then(|n| n.rsplit_once(".tmp."))
            .and_then(|(_, pid)| pid.parse().ok())
    });
}

/// Removes the files in `dir` whose owner, the process id `owner` reads
/// from a file's name (`None`: not such a file), no longer runs on this
/// host. Does nothing where that cannot be told (no `/proc`); errors are
/// ignored.
pub fn remove_files_of_dead_processes(dir: &Path, owner: impl Fn(&str) -> Option<u32>) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let pid = owner(&entry.file_name().to_string_lossy());
        if pid.is_some_and(|p| !Path::new("/proc").join(p.to_string()).exists()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// One input term of a rule: the trapezoid of Fig. 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputTerm {
    /// Variable name.
    pub variable: String,
    /// Left foot (eq. 4).
    pub a: f64,
    /// Left shoulder.
    pub b: f64,
    /// Right shoulder.
    pub c: f64,
    /// Right foot (eq. 5).
    pub d: f64,
}

impl InputTerm {
    /// The term of `variable` with the points of `t`.
    pub fn new(variable: &str, t: Trapezoid) -> Self {
        Self {
            variable: variable.to_string(),
            a: t.a,
            b: t.b,
            c: t.c,
            d: t.d,
        }
    }
}

/// One crisp consequent of a rule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutputValue {
    /// Variable name.
    pub variable: String,
    /// The crisp value.
    pub value: f64,
}

/// One rule as written to `rules.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RuleRecord {
    /// One term per input variable, in variable order; a term spanning the
    /// whole universe means the rule ignores that variable.
    pub inputs: Vec<InputTerm>,
    /// One crisp value per output variable.
    pub outputs: Vec<OutputValue>,
    /// Examples this rule newly covered when committed.
    pub ff: u32,
    /// ASF, eq. (7).
    pub asf: f64,
    /// The grid-index genome (b, c per variable).
    pub genes: Vec<u16>,
}

/// The content of `rules.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RulesFile {
    /// [`RULES_FORMAT`].
    pub format: String,
    /// The problem learned.
    pub problem: String,
    /// The seed of the run.
    pub seed: u64,
    /// δ of the run.
    pub delta: f64,
    /// Number of islands K.
    pub islands: usize,
    /// Whether every example is covered.
    pub complete: bool,
    /// Number of examples.
    pub examples_total: usize,
    /// Number covered by the rules.
    pub examples_covered: usize,
    /// The variables (inputs, then outputs).
    pub variables: Vec<Variable>,
    /// The rules, in the order they were committed.
    pub rules: Vec<RuleRecord>,
    /// The configuration that made them.
    pub config: Config,
}

impl RulesFile {
    /// Decodes committed genomes into the file's records.
    pub fn new(
        problem: &str,
        config: &Config,
        eval: &Evaluator,
        inputs: &[Variable],
        outputs: &[Variable],
        rules: &[ScoredRule],
        examples_covered: usize,
    ) -> Self {
        let layout = eval.layout();
        let records = rules
            .iter()
            .map(|r| RuleRecord {
                inputs: inputs
                    .iter()
                    .enumerate()
                    .map(|(j, v)| {
                        let (b, c) = layout.input_range(&r.genes, j);
                        InputTerm::new(&v.name, Trapezoid::from_grid(v, b, c))
                    })
                    .collect(),
                outputs: outputs
                    .iter()
                    .enumerate()
                    .map(|(k, v)| OutputValue {
                        variable: v.name.clone(),
                        value: v.value(layout.output_index(&r.genes, k)),
                    })
                    .collect(),
                ff: r.ff,
                asf: r.asf,
                genes: r.genes.clone(),
            })
            .collect();
        let examples_total = eval.examples().len();
        Self {
            format: RULES_FORMAT.into(),
            problem: problem.into(),
            seed: config.seed,
            delta: config.delta,
            islands: config.islands.count,
            complete: examples_covered == examples_total,
            examples_total,
            examples_covered,
            variables: inputs.iter().chain(outputs).cloned().collect(),
            rules: records,
            config: config.clone(),
        }
    }
}

/// An error in a `rules.json`: which file, which field, why.
pub type RulesError = InputError;

impl RulesFile {
    /// Reads and checks a `rules.json`.
    pub fn load(path: &Path) -> Result<Self, RulesError> {
        let (file, text) = read_input(path, crate::input::Limit::JSON)?;
        Self::from_json_str(&text, &file)
    }

    /// Parses and checks the text of a `rules.json` read from `file`.
    pub fn from_json_str(text: &str, file: &str) -> Result<Self, RulesError> {
        let rules: RulesFile = serde_json::from_str(text).map_err(|e| RulesError::Parse {
            file: file.into(),
            message: format!("not a fuzzy-irl rules file: {e}"),
        })?;
        rules.validate(file)?;
        Ok(rules)
    }

    /// Checks the format tag, the variables and every rule's terms.
    pub fn validate(&self, file: &str) -> Result<(), RulesError> {
        let bad = |field: String, reason: String| RulesError::Invalid {
            file: file.into(),
            field,
            reason,
        };
        if self.format != RULES_FORMAT {
            return Err(bad(
                "format".into(),
                format!("expected {RULES_FORMAT:?}, got {:?}", self.format),
            ));
        }
        self.config
            .validate(&format!("{file} (field `config`)"))
            .map_err(|e| bad("config".into(), e.to_string()))?;
        for (i, v) in self.variables.iter().enumerate() {
            v.check()
                .map_err(|(f, e)| bad(format!("variables[{i}].{f}"), format!("expected {e}")))?;
        }
        let inputs = Variable::of_role(&self.variables, Role::Input);
        let outputs = Variable::of_role(&self.variables, Role::Output);
        if inputs.is_empty() || outputs.is_empty() {
            return Err(bad(
                "variables".into(),
                "expected at least one input and one output".into(),
            ));
        }
        if self.rules.len() > MAX_RULES {
            return Err(bad(
                "rules".into(),
                format!(
                    "expected at most {MAX_RULES} rules, got {}",
                    self.rules.len()
                ),
            ));
        }
        for (r, rule) in self.rules.iter().enumerate() {
            if rule.inputs.len() != inputs.len() {
                return Err(bad(
                    format!("rules[{r}].inputs"),
                    format!("expected {} terms, got {}", inputs.len(), rule.inputs.len()),
                ));
            }
            for (j, (t, v)) in rule.inputs.iter().zip(&inputs).enumerate() {
                let field = format!("rules[{r}].inputs[{j}]");
                if t.variable != v.name {
                    return Err(bad(
                        field,
                        format!("expected variable `{}`, got `{}`", v.name, t.variable),
                    ));
                }
                // The feet may lie beyond the universe (a refined rule's
                // widened term); the shoulders may not.
                let ordered = [t.a, t.b, t.c, t.d].iter().all(|x| x.is_finite())
                    && t.a <= t.b
                    && v.lower <= t.b
                    && t.b <= t.c
                    && t.c <= v.upper
                    && t.c <= t.d;
                if !ordered {
                    return Err(bad(
                        field,
                        format!(
                            "expected a <= b <= c <= d with lower <= b and c <= upper in [{}, {}], got a={} b={} c={} d={}",
                            v.lower, v.upper, t.a, t.b, t.c, t.d
                        ),
                    ));
                }
            }
            if rule.outputs.len() != outputs.len() {
                return Err(bad(
                    format!("rules[{r}].outputs"),
                    format!(
                        "expected {} values, got {}",
                        outputs.len(),
                        rule.outputs.len()
                    ),
                ));
            }
            for (k, (o, v)) in rule.outputs.iter().zip(&outputs).enumerate() {
                let field = format!("rules[{r}].outputs[{k}]");
                if o.variable != v.name {
                    return Err(bad(
                        field,
                        format!("expected variable `{}`, got `{}`", v.name, o.variable),
                    ));
                }
                if !(o.value.is_finite() && v.lower <= o.value && o.value <= v.upper) {
                    return Err(bad(
                        field,
                        format!(
                            "expected a value in [{}, {}], got {}",
                            v.lower, v.upper, o.value
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The rule base for inference.
    pub fn rule_base(&self, conjunction: Conjunction) -> RuleBase {
        RuleBase {
            inputs: Variable::of_role(&self.variables, Role::Input),
            outputs: Variable::of_role(&self.variables, Role::Output),
            rules: self
                .rules
                .iter()
                .map(|r| FuzzyRule {
                    antecedent: r
                        .inputs
                        .iter()
                        .map(|t| Trapezoid {
                            a: t.a,
                            b: t.b,
                            c: t.c,
                            d: t.d,
                        })
                        .collect(),
                    consequent: r.outputs.iter().map(|o| o.value).collect(),
                })
                .collect(),
            conjunction,
        }
    }
}

/// The content of `learn.json`: the run's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnReport {
    /// Number of committed rules.
    pub rules: usize,
    /// Number of examples.
    pub examples_total: usize,
    /// Examples covered by the rules.
    pub examples_covered: usize,
    /// Whether every example is covered (false after `--max-rules`).
    pub complete: bool,
    /// δ.
    pub delta: f64,
    /// Seed.
    pub seed: u64,
    /// Number of islands K.
    pub islands: usize,
    /// `grid` or `scan`.
    pub evaluator: String,
    /// Rule evaluations spent over all islands and rounds.
    pub rule_evaluations: u64,
    /// Wall time of the learning rounds, s (including time before a resume).
    pub wall_s: f64,
    /// Wall time of the score-table precomputation of this process, s.
    pub precompute_s: f64,
    /// Peak resident memory of this process, bytes (0 if unknown).
    pub peak_rss_bytes: u64,
    /// Rayon threads of the learning: this process's, or with workers each
    /// worker's.
    pub threads: usize,
    /// Threads the score tables were built on (with workers too: this
    /// process builds them on every core while the workers wait).
    pub precompute_threads: usize,
    /// Whether this run continued from a checkpoint.
    pub resumed: bool,
    /// Worker processes (0: islands in this process).
    pub workers: u32,
    /// With workers: mean time per round outside the workers' computation
    /// (messages and wake-ups), s.
    pub messaging_s_per_round: Option<f64>,
    /// With `[examples]`: the measured table the examples scored by.
    #[serde(default)]
    pub examples: Option<ExamplesReport>,
}

/// What `learn.json` says of a measured table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExamplesReport {
    /// The suite whose maps were visited.
    pub from: String,
    /// Cells of the example grid the visits reached.
    pub cells: usize,
    /// Of those, the cells where some action scores other than by the
    /// forward model.
    pub cells_changed: usize,
    /// Control steps recorded by the visits (before the per-cell limit).
    pub visits_recorded: u64,
    /// Visits scored by a look-ahead of every action.
    pub lookaheads: u64,
}

/// Peak resident set size of this process (`VmHWM`), or 0 where unknown.
pub fn peak_rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fitness::EvaluatorKind;
    use crate::problem::Problem;

    fn file() -> RulesFile {
        let config = crate::fitness::tests::small_config();
        let wf = config.problem();
        let eval = Evaluator::build(wf.clone(), config.delta, EvaluatorKind::Grid).unwrap();
        let rule = ScoredRule {
            genes: eval.seed_genome(123),
            ff: 1,
            asf: 0.5,
        };
        RulesFile::new(
            wf.name(),
            &config,
            &eval,
            wf.inputs(),
            wf.outputs(),
            &[rule],
            1,
        )
    }

    fn field(f: &RulesFile) -> String {
        match f.validate("r.json") {
            Err(RulesError::Invalid { field, .. }) => field,
            other => panic!("expected Invalid, got {other:?}"),
        }
    }

    #[test]
    fn a_written_file_validates_and_round_trips() {
        let f = file();
        f.validate("r.json").unwrap();
        let back: RulesFile = serde_json::from_str(&serde_json::to_string(&f).unwrap()).unwrap();
        assert_eq!(back, f);
        let rb = f.rule_base(Conjunction::Product);
        assert_eq!(rb.rules.len(), 1);
        assert_eq!(rb.inputs.len(), 4);
    }

    #[test]
    fn validation_names_the_bad_field() {
        let mut f = file();
        f.format = "other".into();
        assert_eq!(field(&f), "format");
        let mut f = file();
        f.rules[0].inputs[2].b = f.rules[0].inputs[2].d + 1.0;
        assert_eq!(field(&f), "rules[0].inputs[2]");
        let mut f = file();
        f.rules[0].outputs[1].value = 7.0;
        assert_eq!(field(&f), "rules[0].outputs[1]");
        let mut f = file();
        f.rules[0].inputs.pop();
        assert_eq!(field(&f), "rules[0].inputs");
        let mut f = file();
        f.rules[0].outputs[0].variable = "speed".into();
        assert_eq!(field(&f), "rules[0].outputs[0]");
    }
}
