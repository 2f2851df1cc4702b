//! `fuzzy-irl reproduce`: learn with the default config, learn again from
//! the score table measured in the training maps, refine the first rules
//! on the training suite (two passes), drive the learned ones, the refined
//! and the baseline controllers in the shipped environments (Table 2) and
//! on the evaluation suite (one robustness line per controller).

use std::path::PathBuf;

use fuzzy_irl::sim::batch::EnvSummary;

use super::simulate::{self, MetricsFile, SimulateArgs};
use super::{Failure, PAPER_TABLE2, REPRODUCE_SIMULATIONS, learn, refine};

#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {
    /// Output directory (learn/, refine/, one folder per simulation, and
    /// report.html inside).
    #[arg(long, value_name = "DIR", default_value = "out/reproduce")]
    out: PathBuf,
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
    let rules = learn_and_refine(&args)?;
    if !args.quiet {
        fuzzy_irl::say!(
            "driving the four controllers {} in (a), (b), (c) and on the evaluation suite...",
            super::count(args.runs as u64, "time")
        );
    }
    let table2 = drive(&args, &rules, None)?;
    let evaluation = drive(&args, &rules, Some("evaluation"))?;
    if !args.quiet {
        print_table2(&table2);
        print_robustness(&evaluation);
        println!("outputs in {}", args.out.display());
    }
    Ok(())
}

/// The rules files of the four controllers, in [`REPRODUCE_SIMULATIONS`]'
/// order (the baseline's is the IRL one's: it is driven for its
/// configuration only).
type Rules = [PathBuf; 4];

/// Learns (from the forward model, then from the table measured in the
/// training maps) and refines the first: the controllers' rules files.
fn learn_and_refine(args: &ReproduceArgs) -> Result<Rules, Failure> {
    let quiet = args.quiet;
    let learn_dir = args.out.join("learn");
    let mut learn_args = learn::default_args(learn_dir.clone(), args.threads);
    learn_args.run.quiet = quiet;
    learn::run(learn_args)?;
    // The same learning from the table measured in the training maps
    // (built once, then read from the cache).
    let measured_dir = args.out.join("learn-measured");
    let mut measured_args = learn::default_args(measured_dir.clone(), args.threads);
    measured_args.run.quiet = quiet;
    measured_args.examples_from = Some("training".into());
    if !quiet {
        fuzzy_irl::say!("learning again from the score table measured in the training maps...");
    }
    learn::run(measured_args)?;
    // `refine`'s defaults: up to two passes, the second refining the
    // first's rule base (docs/method.md, "Refine"); its own summary says
    // how many ran, and why no more.
    let refine_dir = args.out.join("refine");
    let mut refine_args = refine::default_args(
        learn_dir.join("rules.json"),
        refine_dir.clone(),
        args.threads,
    );
    refine_args.generations = args.refine_generations;
    refine_args.run.quiet = quiet;
    if !quiet {
        let default_budget =
            args.refine_generations == fuzzy_irl::refine::RefineSettings::default().generations;
        fuzzy_irl::say!(
            "refining on {} (up to {} of {} each{})...",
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
    refine::run(refine_args)?;
    let irl = learn_dir.join("rules.json");
    Ok([
        irl.clone(),
        measured_dir.join("rules.json"),
        refine_dir.join("rules.json"),
        irl,
    ])
}

/// Drives the four controllers `args.runs` times in (a), (b), (c)
/// (`suite` `None`) or on `suite`, each into its folder.
fn drive(
    args: &ReproduceArgs,
    rules: &Rules,
    suite: Option<&str>,
) -> Result<[MetricsFile; 4], Failure> {
    let run = |k: usize| {
        let (label, table2_dir, suite_dir) = REPRODUCE_SIMULATIONS[k];
        simulate::run(SimulateArgs {
            rules: Some(rules[k].clone()),
            envs: Vec::new(),
            suites: suite.map(|s| vec![s.to_string()]).unwrap_or_default(),
            runs: args.runs,
            seed: 1,
            baseline: label == "baseline",
            conjunction: "product".into(),
            run: super::RunFlags {
                out: args.out.join(if suite.is_some() {
                    suite_dir
                } else {
                    table2_dir
                }),
                threads: args.threads,
                quiet: true,
            },
        })
    };
    Ok([run(0)?, run(1)?, run(2)?, run(3)?])
}

/// Table 2: the paper's row and each controller's, per environment.
fn print_table2(m: &[MetricsFile; 4]) {
    println!();
    println!(
        "Table 2 beside the paper (δ = 0.06, 100 rules): IRL here ({} rules), IRL on the table measured in the training maps ({} rules), the first refined on training-side maps ({} rules), proportional baseline; {} each",
        m[0].rule_count,
        m[1].rule_count,
        m[2].rule_count,
        super::count(m[0].runs_per_env as u64, "run")
    );
    println!(
        "{:<4} {:<10} {:>7} {:>14} {:>15} {:>22} {:>8} {:>10}",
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
            "{:<4} {:<10} {:>7.0} {:>14} {:>15.0} {:>22.2} {:>8.0} {:>10}",
            format!("({name})"),
            "paper",
            paper[0],
            "-",
            paper[1],
            paper[2],
            paper[3],
            "-"
        );
        for ((label, _, _), m) in REPRODUCE_SIMULATIONS.iter().zip(m) {
            if let Some(e) = m.environments.iter().find(|e| e.env == name) {
                println!(
                    "{:<4} {label:<10} {:>7.1} {:>14.1} {:>15.1} {:>22.2} {:>8.1} {:>7}/{}",
                    "",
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
fn print_robustness(m: &[MetricsFile; 4]) {
    println!();
    println!(
        "Robustness on the evaluation suite ({} never used to choose anything, {} each; |RD - ref| per step, ref = min(51 cm, half the passage), averaged over every map):",
        super::count(m[0].environments.len() as u64, "map"),
        super::count(m[0].runs_per_env as u64, "run"),
    );
    println!(
        "{:<10} {:>6} {:>10} {:>11} {:>16} {:>22} {:>28}",
        "",
        "rules",
        "completed",
        "collisions",
        "mean |RD-ref| cm",
        "slowest map cm/s",
        "worst map velocity change"
    );
    for ((label, _, _), m) in REPRODUCE_SIMULATIONS.iter().zip(m) {
        robustness_line(label, m);
    }
}

fn robustness_line(label: &str, m: &MetricsFile) {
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
    let rules = if label == "baseline" {
        "-".to_string()
    } else {
        m.rule_count.to_string()
    };
    println!(
        "{label:<10} {rules:>6} {:>6}/{:<3} {collisions:>11} {rd:>16.1} {:>22} {:>28}",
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
