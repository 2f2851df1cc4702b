//! The `fuzzy-irl` command line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use fuzzy_irl::config::DEFAULT_CONFIG_NAME;
use fuzzy_irl::irl::checkpoint::{CHECKPOINT_FILE, CHECKPOINT_VERSION, Checkpoint};
use fuzzy_irl::output::{LearnReport, RulesFile, peak_rss_bytes, write_atomic};
use fuzzy_irl::{
    Config, ConfigError, Evaluator, EvaluatorKind, InProcess, LearnState, Learner, Problem, Stop,
    WallFollowing,
};

/// Learns fuzzy controllers with the Iterative Rule Learning genetic
/// algorithm of Mucientes et al.
#[derive(Debug, Parser)]
#[command(name = "fuzzy-irl", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Learn a rule base (writes DIR/rules.json, DIR/learn.json, DIR/checkpoint.bin).
    Learn(LearnArgs),
}

#[derive(Debug, clap::Args)]
struct LearnArgs {
    /// Configuration file (TOML); default: the embedded configs/wall_following.toml.
    #[arg(long, value_name = "PATH", conflicts_with = "resume")]
    config: Option<PathBuf>,
    /// Override δ of condition (3), in (0, 1].
    #[arg(long, value_name = "D", conflicts_with = "resume")]
    delta: Option<f64>,
    /// Override the seed every random stream derives from.
    #[arg(long, value_name = "N", conflicts_with = "resume")]
    seed: Option<u64>,
    /// Override the number of islands K.
    #[arg(long, value_name = "K", conflicts_with = "resume")]
    islands: Option<usize>,
    /// Rule evaluator: `grid` (summed-area tables) or `scan` (example by example).
    /// Both give the same rule base.
    #[arg(long, value_name = "grid|scan", default_value = "grid")]
    evaluator: EvaluatorKind,
    /// Stop after N committed rules (the run is then reported incomplete).
    #[arg(long, value_name = "N")]
    max_rules: Option<usize>,
    /// Output directory.
    #[arg(
        long,
        value_name = "DIR",
        default_value = "out/learn",
        conflicts_with = "resume"
    )]
    out: PathBuf,
    /// Continue the run whose checkpoint is in DIR (its configuration, seed
    /// and islands are used; outputs go to DIR).
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// Worker threads (default: one per core). The result does not depend on it.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// No progress bar or summary.
    #[arg(long)]
    quiet: bool,
}

/// An error with the exit code it maps to.
#[derive(Debug)]
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Self {
        Self { code: 1, error }
    }
}

impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Self {
        usage(e)
    }
}

fn usage(e: impl Into<anyhow::Error>) -> Failure {
    Failure {
        code: 2,
        error: e.into(),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Learn(args) => learn(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}

/// Loads the configuration and applies command-line overrides; each
/// override is validated under its flag's name.
fn load_config(args: &LearnArgs) -> Result<Config, ConfigError> {
    let mut config = match &args.config {
        Some(p) => Config::load(p)?,
        None => Config::embedded_default()?,
    };
    if let Some(d) = args.delta {
        config.delta = d;
        config.validate("--delta")?;
    }
    if let Some(s) = args.seed {
        config.seed = s;
    }
    if let Some(k) = args.islands {
        config.islands.count = k;
        config.validate("--islands")?;
    }
    Ok(config)
}

fn learn(args: LearnArgs) -> Result<(), Failure> {
    let (config, state, prior_wall_s, out) = match &args.resume {
        Some(dir) => {
            let cp = Checkpoint::load(&dir.join(CHECKPOINT_FILE)).map_err(usage)?;
            (cp.config, Some(cp.state), cp.learn_wall_s, dir.clone())
        }
        None => (load_config(&args)?, None, 0.0, args.out.clone()),
    };
    if let Some(0) = args.threads {
        return Err(usage(anyhow::anyhow!(
            "--threads: expected at least 1 thread, got 0"
        )));
    }
    if let Some(0) = args.max_rules {
        return Err(usage(anyhow::anyhow!(
            "--max-rules: expected at least 1 rule, got 0"
        )));
    }
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = args.threads {
        pool = pool.num_threads(n);
    }
    let pool = pool.build().context("cannot start the thread pool")?;
    pool.install(|| run_learn(&args, config, state, prior_wall_s, &out))
}

fn run_learn(
    args: &LearnArgs,
    config: Config,
    state: Option<LearnState>,
    prior_wall_s: f64,
    out: &Path,
) -> Result<(), Failure> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    let problem = WallFollowing::new(&config);
    let t0 = Instant::now();
    let eval = Evaluator::build(&problem, config.delta, args.evaluator).map_err(usage)?;
    let precompute_s = t0.elapsed().as_secs_f64();

    let resumed = state.is_some();
    let transport = InProcess::new(&eval, &config);
    let learner = match state {
        Some(s) => Learner::resume(&eval, transport, s).map_err(usage)?,
        None => Learner::new(&eval, transport),
    };
    let mut learner = learner.max_rules(args.max_rules);

    let total = eval.examples().len() as u64;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} examples covered · {msg}",
        )
        .map_err(|e| anyhow::anyhow!("progress template: {e}"))?
        .progress_chars("=> "),
    );
    bar.set_position(learner.state().covered.covered() as u64);

    let checkpoint_path = out.join(CHECKPOINT_FILE);
    let t1 = Instant::now();
    let stop = learner
        .run(|s| {
            bar.set_position(s.covered.covered() as u64);
            bar.set_message(format!("round {} · {} rules", s.round, s.rules.len()));
            Checkpoint {
                version: CHECKPOINT_VERSION,
                config: config.clone(),
                state: s.clone(),
                learn_wall_s: prior_wall_s + t1.elapsed().as_secs_f64(),
            }
            .save(&checkpoint_path)
            .map_err(|e| e.to_string())
        })
        .context("learning failed")?;
    let wall_s = prior_wall_s + t1.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let state = learner.into_state();

    let rules = RulesFile::new(
        problem.name(),
        &config,
        &eval,
        problem.inputs(),
        problem.outputs(),
        &state.rules,
        state.covered.covered(),
    );
    let report = LearnReport {
        rules: state.rules.len(),
        examples_total: eval.examples().len(),
        examples_covered: state.covered.covered(),
        complete: stop == Stop::Complete,
        delta: config.delta,
        seed: config.seed,
        islands: config.islands.count,
        evaluator: args.evaluator.to_string(),
        rule_evaluations: state.rule_evaluations,
        wall_s,
        precompute_s,
        peak_rss_bytes: peak_rss_bytes(),
        threads: rayon::current_num_threads(),
        resumed,
    };
    write_json(&out.join("rules.json"), &rules)?;
    write_json(&out.join("learn.json"), &report)?;
    if !args.quiet {
        let source = args
            .config
            .as_ref()
            .map_or(DEFAULT_CONFIG_NAME.to_string(), |p| p.display().to_string());
        eprintln!(
            "{} rules, {}/{} examples covered{} (δ = {}, seed {}, {} island(s), {} evaluator, config {}): learning {:.3} s, precompute {:.3} s",
            report.rules,
            report.examples_covered,
            report.examples_total,
            if report.complete {
                ""
            } else {
                " (stopped by --max-rules)"
            },
            report.delta,
            report.seed,
            report.islands,
            report.evaluator,
            if resumed {
                "from checkpoint".into()
            } else {
                source
            },
            report.wall_s,
            report.precompute_s,
        );
        eprintln!("wrote {}", out.join("rules.json").display());
    }
    Ok(())
}

fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), Failure> {
    let mut bytes = serde_json::to_vec_pretty(value).context("cannot encode JSON")?;
    bytes.push(b'\n');
    write_atomic(path, &bytes).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}
