//! `fuzzy-irl reproduce`: learn with the default config, learn again from
//! the score table measured in the training maps, refine the first rules
//! on the training suite (two passes), learn and refine the five-input
//! configuration (`configs/front.toml`, embedded), drive the learned ones,
//! the refined and the baseline controllers in the shipped environments
//! (Table 2) and on the evaluation suite (one robustness line per
//! controller). With `--config FILE`, that configuration's IRL and refined
//! controllers and the baseline. What it drives is written first, to
//! `reproduce.json`.

use std::path::PathBuf;

use fuzzy_irl::config::{Config, FRONT_CONFIG_NAME, FRONT_CONFIG_TOML};
use fuzzy_irl::sim::batch::EnvSummary;
use fuzzy_irl::sim::perception::PerceptionVariant;

use super::simulate::{self, MetricsFile, SimulateArgs};
use super::{Failure, PAPER_TABLE2, REPRODUCE_SIMULATIONS, learn, refine, usage, write_json};

#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {
    /// Output directory (learn/, refine/, one folder per simulation,
    /// reproduce.json and report.html inside).
    #[arg(long, value_name = "DIR", default_value = "out/reproduce")]
    out: PathBuf,
    /// Reproduce this configuration's controllers only (IRL, refined and
    /// the baseline) [default: the paper's four inputs (embedded
    /// configs/wall_following.toml, also from the measured table) and the
    /// five of the embedded configs/front.toml].
    #[arg(long, value_name = "PATH")]
    config: Option<PathBuf>,
    /// Worker threads [default: one per core].
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Runs per environment, for every controller (the paper's Table 2
    /// has 10; fewer for a quick look).
    #[arg(long, value_name = "N", default_value_t = 10)]
    runs: usize,
    /// Generations of each refine pass (fewer for a quick look; the
    /// refined controller is then not the reported one).
    #[arg(long, value_name = "G", default_value_t = fuzzy_irl::refine::RefineSettings::default().generations)]
    refine_generations: u32,
    /// Print only warnings and errors: no progress bar, summary, table or listing.
    #[arg(long)]
    quiet: bool,
}

/// The format of `reproduce.json`.
pub const REPRODUCE_FORMAT: &str = "fuzzy-irl/reproduce/1";

/// `reproduce.json`: what a `reproduce` folder holds, written before the
/// first step, so that its page says what ran (and what was to run, if
/// it stopped).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// [`REPRODUCE_FORMAT`].
    pub format: String,
    /// The controllers, in the order of the tables.
    pub controllers: Vec<Driven>,
    /// The readings of the perception each is also driven under on the
    /// evaluation suite, `standard` first (each in the folder
    /// `<evaluation>-<variant>`).
    #[serde(default)]
    pub perception_variants: Vec<String>,
}

/// One controller `reproduce` drives.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Driven {
    /// Its label in the tables (`IRL`, `refined +FD`, ...).
    pub label: String,
    /// The configuration it was learned with.
    pub config: String,
    /// Its input variables, in order.
    pub inputs: Vec<String>,
    /// Its rules file, relative to the folder (the baseline's is the
    /// one whose simulator settings it is driven with).
    pub rules: String,
    /// Whether it is the proportional baseline.
    pub baseline: bool,
    /// Its folder of (a), (b), (c).
    pub table2: String,
    /// Its folder of the evaluation suite.
    pub evaluation: String,
}

impl Manifest {
    /// What the four controllers of a folder without `reproduce.json`
    /// (written before there was one) were.
    pub fn legacy() -> Self {
        let inputs = ["RD", "DQ", "orientation", "LV"].map(String::from).to_vec();
        let controllers = REPRODUCE_SIMULATIONS
            .iter()
            .map(|(label, table2, evaluation)| Driven {
                label: (*label).into(),
                config: fuzzy_irl::config::DEFAULT_CONFIG_NAME.into(),
                inputs: inputs.clone(),
                rules: String::new(),
                baseline: *label == "baseline",
                table2: (*table2).into(),
                evaluation: (*evaluation).into(),
            })
            .collect();
        Self {
            format: REPRODUCE_FORMAT.into(),
            controllers,
            perception_variants: Vec::new(),
        }
    }
}

/// Runs the command, then writes its `report.html` (also when it failed
/// or was stopped, saying so).
pub fn run(args: ReproduceArgs) -> Result<(), Failure> {
    let dir = args.out.clone();
    let quiet = args.quiet;
    super::report::after(&dir, super::report::Kind::Reproduce, quiet, || {
        run_inner(args)
    })
}

fn run_inner(args: ReproduceArgs) -> Result<(), Failure> {
    super::check_out_dir("--out", &args.out)?;
    let plan = Plan::of(&args)?;
    std::fs::create_dir_all(&args.out).map_err(|e| {
        super::usage_msg(format!(
            "--out {}: cannot create it: {e}",
            args.out.display()
        ))
    })?;
    write_json(&args.out.join("reproduce.json"), &plan.manifest)?;
    for l in &plan.learned {
        learn_and_refine(&args, l)?;
    }
    let controllers = &plan.manifest.controllers;
    if !args.quiet {
        fuzzy_irl::say!(
            "driving the {} controllers {} in (a), (b), (c) and on the evaluation suite...",
            controllers.len(),
            super::count(args.runs as u64, "time")
        );
    }
    let table2 = drive(&args, controllers, None)?;
    let evaluation = drive(&args, controllers, Some("evaluation"))?;
    if !args.quiet {
        fuzzy_irl::say!(
            "driving them on the evaluation suite again under each other reading of the perception ({})...",
            plan.manifest
                .perception_variants
                .iter()
                .skip(1)
                .cloned()
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if !args.quiet {
        print_table2(controllers, &table2);
        print_robustness(controllers, &evaluation);
    }
    let mut variants = vec![(PerceptionVariant::Standard, evaluation)];
    for v in PerceptionVariant::ALL.into_iter().skip(1) {
        variants.push((v, drive_reading(&args, controllers, Some("evaluation"), v)?));
    }
    if !args.quiet {
        print_variants(controllers, &variants);
        println!("outputs in {}", args.out.display());
    }
    Ok(())
}

/// One configuration `reproduce` learns and refines.
struct Learned {
    /// The configuration file, or `None` for the embedded default.
    config: Option<PathBuf>,
    /// An embedded configuration instead: its name and text.
    preset: Option<(&'static str, &'static str)>,
    /// Also learn from the table measured in the training maps.
    measured: bool,
    /// The folders' suffix (`""`, `-front`) and the labels' (`""`, ` +FD`).
    suffix: &'static str,
    label: &'static str,
}

/// What a `reproduce` learns, refines and drives.
struct Plan {
    learned: Vec<Learned>,
    manifest: Manifest,
}

impl Plan {
    /// The default's (the paper's four inputs, from the forward model and
    /// the measured table, then the five of `configs/front.toml`), or
    /// `--config`'s alone; every configuration read and checked before
    /// anything is written.
    fn of(args: &ReproduceArgs) -> Result<Self, Failure> {
        let learned = match &args.config {
            Some(path) => vec![Learned {
                config: Some(path.clone()),
                preset: None,
                measured: false,
                suffix: "",
                label: "",
            }],
            None => vec![
                Learned {
                    config: None,
                    preset: None,
                    measured: true,
                    suffix: "",
                    label: "",
                },
                Learned {
                    config: None,
                    preset: Some((FRONT_CONFIG_NAME, FRONT_CONFIG_TOML)),
                    measured: false,
                    suffix: "-front",
                    label: " +FD",
                },
            ],
        };
        let mut controllers = Vec::new();
        for l in &learned {
            let (name, config) = match (&l.config, l.preset) {
                (Some(p), _) => (p.display().to_string(), Config::load(p).map_err(usage)?),
                (None, Some((name, text))) => (
                    name.to_string(),
                    Config::from_toml_str(text, name).map_err(usage)?,
                ),
                (None, None) => (
                    fuzzy_irl::config::DEFAULT_CONFIG_NAME.to_string(),
                    Config::embedded_default().map_err(usage)?,
                ),
            };
            let inputs: Vec<String> = config.inputs().iter().map(|v| v.name.clone()).collect();
            let s = l.suffix;
            let entry =
                |label: &str, rules: String, baseline: bool, table2: String, evaluation: String| {
                    Driven {
                        label: format!("{label}{}", l.label),
                        config: name.clone(),
                        inputs: inputs.clone(),
                        rules,
                        baseline,
                        table2,
                        evaluation,
                    }
                };
            controllers.push(entry(
                "IRL",
                format!("learn{s}/rules.json"),
                false,
                format!("simulate{s}"),
                format!("evaluation{s}"),
            ));
            if l.measured {
                controllers.push(entry(
                    "IRL meas.",
                    format!("learn-measured{s}/rules.json"),
                    false,
                    format!("simulate-measured{s}"),
                    format!("evaluation-measured{s}"),
                ));
            }
            controllers.push(entry(
                "refined",
                format!("refine{s}/rules.json"),
                false,
                format!("simulate-refined{s}"),
                format!("evaluation-refined{s}"),
            ));
            if s.is_empty() {
                controllers.push(entry(
                    "baseline",
                    format!("learn{s}/rules.json"),
                    true,
                    "baseline".into(),
                    "evaluation-baseline".into(),
                ));
            }
        }
        // The baseline after the paper's controllers, the five-input ones last.
        Ok(Self {
            learned,
            manifest: Manifest {
                format: REPRODUCE_FORMAT.into(),
                controllers,
                perception_variants: PerceptionVariant::ALL
                    .iter()
                    .map(|v| v.name().to_string())
                    .collect(),
            },
        })
    }
}

/// Learns one configuration (from the forward model, then, if asked, from
/// the table measured in the training maps) and refines the first.
fn learn_and_refine(args: &ReproduceArgs, l: &Learned) -> Result<(), Failure> {
    let quiet = args.quiet;
    let s = l.suffix;
    let learn_dir = args.out.join(format!("learn{s}"));
    let learn_args = |dir: PathBuf| {
        let mut a = learn::default_args(dir, args.threads);
        a.config.clone_from(&l.config);
        a.preset = l.preset;
        a.run.quiet = quiet;
        a
    };
    if !quiet && let Some((name, _)) = l.preset {
        fuzzy_irl::say!("learning with {name}...");
    }
    learn::run(learn_args(learn_dir.clone()))?;
    if l.measured {
        // The same learning from the table measured in the training maps
        // (built once, then read from the cache).
        let mut measured_args = learn_args(args.out.join(format!("learn-measured{s}")));
        measured_args.examples_from = Some("training".into());
        if !quiet {
            fuzzy_irl::say!("learning again from the score table measured in the training maps...");
        }
        learn::run(measured_args)?;
    }
    // `refine`'s defaults: up to two passes, the second refining the
    // first's rule base (docs/method.md, "Refine"); its own summary says
    // how many ran, and why no more.
    let mut refine_args = refine::default_args(
        learn_dir.join("rules.json"),
        args.out.join(format!("refine{s}")),
        args.threads,
    );
    refine_args.generations = args.refine_generations;
    refine_args.run.quiet = quiet;
    if !quiet {
        let default_budget =
            args.refine_generations == fuzzy_irl::refine::RefineSettings::default().generations;
        fuzzy_irl::say!(
            "refining {} on {} (up to {} of {} each{})...",
            learn_dir.join("rules.json").display(),
            refine_args.suite,
            super::count(refine_args.passes, "pass"),
            super::count(refine_args.generations, "generation"),
            if default_budget {
                ", one or two minutes on 2 cores"
            } else {
                ""
            }
        );
    }
    refine::run(refine_args)
}

/// Drives the controllers `args.runs` times in (a), (b), (c) (`suite`
/// `None`) or on `suite`, each into its folder.
fn drive(
    args: &ReproduceArgs,
    controllers: &[Driven],
    suite: Option<&str>,
) -> Result<Vec<MetricsFile>, Failure> {
    drive_reading(args, controllers, suite, PerceptionVariant::Standard)
}

/// The folder of a controller's evaluation under `variant`.
pub fn variant_folder(evaluation: &str, variant: PerceptionVariant) -> String {
    match variant {
        PerceptionVariant::Standard => evaluation.to_string(),
        v => format!("{evaluation}-{}", v.name()),
    }
}

/// [`drive`] with the sonar read as `perception` does (its folders
/// [`variant_folder`]).
fn drive_reading(
    args: &ReproduceArgs,
    controllers: &[Driven],
    suite: Option<&str>,
    perception: PerceptionVariant,
) -> Result<Vec<MetricsFile>, Failure> {
    controllers
        .iter()
        .map(|c| {
            simulate::run(SimulateArgs {
                rules: Some(args.out.join(&c.rules)),
                envs: Vec::new(),
                suites: suite.map(|s| vec![s.to_string()]).unwrap_or_default(),
                runs: args.runs,
                seed: 1,
                baseline: c.baseline,
                conjunction: "product".into(),
                perception,
                run: super::RunFlags {
                    out: args.out.join(if suite.is_some() {
                        variant_folder(&c.evaluation, perception)
                    } else {
                        c.table2.clone()
                    }),
                    threads: args.threads,
                    quiet: true,
                },
            })
        })
        .collect()
}

/// The width of the label column.
fn label_width(controllers: &[Driven]) -> usize {
    controllers
        .iter()
        .map(|c| c.label.chars().count())
        .max()
        .unwrap_or(0)
        .max(10)
}

/// What a table's heading says of the controllers: each label, its rule
/// count and, where they are not the paper's, its inputs.
fn listing(controllers: &[Driven], m: &[MetricsFile]) -> String {
    let parts: Vec<String> = controllers
        .iter()
        .zip(m)
        .map(|(c, m)| {
            if c.baseline {
                format!("{}: proportional", c.label)
            } else {
                format!(
                    "{} {} rules ({})",
                    c.label,
                    m.rule_count,
                    c.inputs.join(", ")
                )
            }
        })
        .collect();
    parts.join("; ")
}

/// Each controller's evaluation laps (and collisions) under each reading
/// of the perception.
fn print_variants(controllers: &[Driven], variants: &[(PerceptionVariant, Vec<MetricsFile>)]) {
    let w = label_width(controllers);
    println!();
    println!(
        "Evaluation laps (collisions) under each reading of the perception (simulate --perception; docs/method.md, \"The perception, exactly\"):"
    );
    let mut head = format!("{:<w$}", "");
    for (v, _) in variants {
        head.push_str(&format!(" {:>18}", v.name()));
    }
    println!("{head}");
    for (i, c) in controllers.iter().enumerate() {
        let mut line = format!("{:<w$}", c.label);
        for (_, m) in variants {
            let envs = &m[i].environments;
            let done: usize = envs.iter().map(|e| e.completed_runs).sum();
            let runs: usize = envs.iter().map(|e| e.runs).sum();
            let hits: u32 = envs.iter().map(|e| e.collisions).sum();
            line.push_str(&format!(" {:>18}", format!("{done}/{runs} ({hits})")));
        }
        println!("{line}");
    }
}

/// Table 2: the paper's row and each controller's, per environment.
fn print_table2(controllers: &[Driven], m: &[MetricsFile]) {
    let w = label_width(controllers);
    println!();
    println!(
        "Table 2 beside the paper (δ = 0.06, 100 rules; the refined ones refined on training-side maps): {}; {} each",
        listing(controllers, m),
        super::count(m.first().map_or(0, |m| m.runs_per_env) as u64, "run")
    );
    println!(
        "{:<4} {:<w$} {:>7} {:>14} {:>15} {:>22} {:>8} {:>10}",
        "env",
        "",
        "RD cm",
        "|RD - ref| cm",
        "velocity cm/s",
        "velocity change cm/s",
        "time s",
        "completed"
    );
    for (name, paper) in PAPER_TABLE2 {
        println!(
            "{:<4} {:<w$} {:>7.0} {:>14} {:>15.0} {:>22.2} {:>8.0} {:>10}",
            format!("({name})"),
            "paper",
            paper[0],
            "-",
            paper[1],
            paper[2],
            paper[3],
            "-"
        );
        for (c, m) in controllers.iter().zip(m) {
            if let Some(e) = m.environments.iter().find(|e| e.env == name) {
                println!(
                    "{:<4} {:<w$} {:>7.1} {:>14.1} {:>15.1} {:>22.2} {:>8.1} {:>7}/{}",
                    "",
                    c.label,
                    e.avg_rd_cm.mean,
                    e.rd_error_cm.mean,
                    e.avg_velocity_cm_s.mean,
                    e.avg_velocity_change_cm_s.mean,
                    e.time_s.mean,
                    e.completed_runs,
                    e.runs
                );
            }
        }
    }
}

/// One robustness line per controller over the evaluation suite.
fn print_robustness(controllers: &[Driven], m: &[MetricsFile]) {
    let w = label_width(controllers);
    println!();
    println!(
        "Robustness on the evaluation suite ({} never used to choose anything, {} each; |RD - ref| per step, ref = min(51 cm, half the passage), averaged over every map):",
        super::count(m.first().map_or(0, |m| m.environments.len()) as u64, "map"),
        super::count(m.first().map_or(0, |m| m.runs_per_env) as u64, "run"),
    );
    println!(
        "{:<w$} {:>6} {:>10} {:>11} {:>16} {:>22} {:>28}",
        "",
        "rules",
        "completed",
        "collisions",
        "mean |RD-ref| cm",
        "slowest map cm/s",
        "worst map velocity change"
    );
    for (c, m) in controllers.iter().zip(m) {
        robustness_line(c, w, m);
    }
}

fn robustness_line(c: &Driven, w: usize, m: &MetricsFile) {
    let label = &c.label;
    let envs: &[EnvSummary] = &m.environments;
    let completed: usize = envs.iter().map(|e| e.completed_runs).sum();
    let runs: usize = envs.iter().map(|e| e.runs).sum();
    let collisions: u32 = envs.iter().map(|e| e.collisions).sum();
    let rd = envs.iter().map(|e| e.rd_error_cm.mean).sum::<f64>() / envs.len().max(1) as f64;
    let slowest = envs.iter().min_by(|a, b| {
        a.avg_velocity_cm_s
            .mean
            .total_cmp(&b.avg_velocity_cm_s.mean)
    });
    let worst_dv = envs.iter().max_by(|a, b| {
        a.avg_velocity_change_cm_s
            .mean
            .total_cmp(&b.avg_velocity_change_cm_s.mean)
    });
    let rules = if c.baseline {
        "-".to_string()
    } else {
        m.rule_count.to_string()
    };
    println!(
        "{label:<w$} {rules:>6} {:>6}/{:<3} {collisions:>11} {rd:>16.1} {:>22} {:>28}",
        completed,
        runs,
        slowest.map_or("-".into(), |e| format!(
            "{:.1} ({})",
            e.avg_velocity_cm_s.mean, e.env
        )),
        worst_dv.map_or("-".into(), |e| format!(
            "{:.2} ({})",
            e.avg_velocity_change_cm_s.mean, e.env
        )),
    );
}
