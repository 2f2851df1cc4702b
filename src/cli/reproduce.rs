//! `fuzzy-irl reproduce`: learn with the default config, drive the
//! learned controller and the baseline in the shipped environments, and
//! print a table shaped like the paper's Table 2.

use std::path::PathBuf;

use super::Failure;
use super::learn;
use super::simulate::{self, SimulateArgs};

#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {
    /// Output directory (learn/ and simulate/ inside).
    #[arg(long, value_name = "DIR", default_value = "out/reproduce")]
    out: PathBuf,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
}

const PAPER_TABLE2: [(&str, [f64; 4]); 3] = [
    ("a", [70.0, 57.0, 4.23, 62.0]),
    ("b", [65.0, 51.0, 4.59, 106.0]),
    ("c", [63.0, 48.0, 5.48, 87.0]),
];

pub fn run(args: ReproduceArgs) -> Result<(), Failure> {
    let learn_dir = args.out.join("learn");
    let learn_args = learn::default_args(learn_dir.clone(), args.threads);
    learn::run(learn_args)?;
    let sim = |baseline: bool, out: &str| SimulateArgs {
        rules: Some(learn_dir.join("rules.json")),
        envs: Vec::new(),
        suites: Vec::new(),
        runs: 10,
        seed: 1,
        out: args.out.join(out),
        baseline,
        conjunction: "product".into(),
        quiet: true,
    };
    let learned = simulate::run(sim(false, "simulate"))?;
    let baseline = simulate::run(sim(true, "baseline"))?;
    println!();
    println!(
        "Table 2 beside the paper: paper (δ = 0.06, 100 rules) | learned here ({} rules) | proportional baseline; 10 runs each",
        learned.rule_count
    );
    println!(
        "{:<4} {:^22} {:^24} {:^24} {:^22} {:^12}",
        "env", "RD cm", "velocity cm/s", "velocity change cm/s", "time s", "completed"
    );
    println!(
        "{:<4} {:^22} {:^24} {:^24} {:^22} {:^12}",
        "", "paper|ours|base", "paper|ours|base", "paper|ours|base", "paper|ours|base", "ours|base"
    );
    for (name, paper) in PAPER_TABLE2 {
        let ours = learned.environments.iter().find(|e| e.env == name);
        let base = baseline.environments.iter().find(|e| e.env == name);
        let (Some(o), Some(b)) = (ours, base) else {
            continue;
        };
        println!(
            "({name}) {:>6.0} | {:>5.1} | {:>5.1} {:>8.0} | {:>5.1} | {:>5.1} {:>8.2} | {:>5.2} | {:>5.2} {:>6.0} | {:>5.1} | {:>5.1} {:>5}/{} | {}/{}",
            paper[0],
            o.avg_rd_cm.mean,
            b.avg_rd_cm.mean,
            paper[1],
            o.avg_velocity_cm_s.mean,
            b.avg_velocity_cm_s.mean,
            paper[2],
            o.avg_velocity_change_cm_s.mean,
            b.avg_velocity_change_cm_s.mean,
            paper[3],
            o.time_s.mean,
            b.time_s.mean,
            o.completed_runs,
            o.runs,
            b.completed_runs,
            b.runs
        );
    }
    println!("outputs in {}", args.out.display());
    Ok(())
}
