//! The `fuzzy-irl` command line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

mod commands;

use anyhow::Context;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use fuzzy_irl::config::DEFAULT_CONFIG_NAME;
use fuzzy_irl::controller::FuzzyController;
use fuzzy_irl::ipc::IceoryxTransport;
use fuzzy_irl::irl::checkpoint::{CHECKPOINT_FILE, CHECKPOINT_VERSION, Checkpoint};
use fuzzy_irl::output::{LearnReport, RulesFile, peak_rss_bytes, write_atomic};
use fuzzy_irl::sim::batch::{EnvSummary, run_batch, summarize};
use fuzzy_irl::sim::svg::path_svg;
use fuzzy_irl::sim::{Environment, RunMetrics};
use fuzzy_irl::transport::Fallback;
use fuzzy_irl::{
    Config, ConfigError, Evaluator, EvaluatorKind, InProcess, LearnState, Learner, Problem, Stop,
    Transport, WallFollowing,
};
use std::time::Duration;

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
    /// Drive a learned controller in simulated environments (writes DIR/metrics.json, DIR/<env>.svg).
    Simulate(SimulateArgs),
    /// Coordinate workers started by hand: like `learn --workers N --run-id ID`,
    /// but waits for N `fuzzy-irl-worker --run-id ID` to join instead of starting them.
    Coordinator(LearnArgs),
    /// Learn with the default config, simulate 10 runs per shipped environment,
    /// and print a table shaped like the paper's Table 2.
    Reproduce(ReproduceArgs),
    /// Learn and simulate for many δ and seeds (Fig. 3); writes DIR/study.json,
    /// DIR/study.csv, DIR/fig3.svg and DIR/points/; resumes where it stopped.
    Study(commands::study::StudyArgs),
    /// Write a rule base as fuzzylite FLL, IEC 61131-7 FCL or readable text.
    Export(commands::interop::ExportArgs),
    /// Run a rule base on input rows (CSV on stdin or a file); write the outputs as CSV.
    Eval(commands::interop::EvalArgs),
}

#[derive(Debug, clap::Args)]
struct SimulateArgs {
    /// The rule base (rules.json from `learn`); its config gives the robot,
    /// reference distance and velocity. Not needed with --baseline.
    #[arg(long, value_name = "PATH", required_unless_present = "baseline")]
    rules: Option<PathBuf>,
    /// An environment file (TOML); repeat for several. Default: the three shipped ones.
    #[arg(long = "env", value_name = "PATH")]
    envs: Vec<PathBuf>,
    /// Runs per environment (different sonar-noise seeds).
    #[arg(long, value_name = "N", default_value_t = 10)]
    runs: usize,
    /// Seed of the sonar-noise streams.
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out/simulate")]
    out: PathBuf,
    /// Drive the hand-written proportional baseline instead of the rules.
    #[arg(long)]
    baseline: bool,
    /// Conjunction of the fuzzy inference.
    #[arg(long, value_name = "product|min", default_value = "product")]
    conjunction: String,
    /// No table on stdout.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, clap::Args)]
struct ReproduceArgs {
    /// Output directory (learn/ and simulate/ inside).
    #[arg(long, value_name = "DIR", default_value = "out/reproduce")]
    out: PathBuf,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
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
    /// Threads (default: one per core; with --workers, each worker gets
    /// cores / N). The result does not depend on it.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Worker processes (`fuzzy-irl-worker`) sharing the islands over
    /// iceoryx2; 0 (default) runs the islands in this process. The result
    /// does not depend on it.
    #[arg(long, value_name = "N", default_value_t = 0)]
    workers: u32,
    /// The worker executable (default: `fuzzy-irl-worker` beside this one).
    #[arg(long, value_name = "PATH")]
    worker_bin: Option<PathBuf>,
    /// Run id naming the iceoryx2 services (default: made from the process id and time).
    #[arg(long, value_name = "ID")]
    run_id: Option<String>,
    /// How long to wait for the workers to connect, s.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    connect_timeout_s: f64,
    /// Set by `fuzzy-irl coordinator`: wait for workers started by hand.
    #[arg(skip)]
    manual: bool,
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
        Command::Coordinator(mut args) => {
            args.manual = true;
            if args.run_id.is_none() || args.workers == 0 {
                Err(usage(anyhow::anyhow!(
                    "coordinator: expected --run-id ID and --workers N (N >= 1)"
                )))
            } else {
                if args.connect_timeout_s == 30.0 {
                    // People start workers by hand: give them time.
                    args.connect_timeout_s = 600.0;
                }
                learn(args)
            }
        }
        Command::Simulate(args) => simulate(args).map(|_| ()),
        Command::Reproduce(args) => reproduce(args),
        Command::Study(args) => commands::study::run_study(args),
        Command::Export(args) => commands::interop::run_export(args),
        Command::Eval(args) => commands::interop::run_eval(args),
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
    // Check the process flags before anything is written.
    let worker = if args.workers > 0 {
        Some(worker_setup(&args)?)
    } else {
        None
    };
    if args.workers > 0 && !(args.connect_timeout_s.is_finite() && args.connect_timeout_s > 0.0) {
        return Err(usage(anyhow::anyhow!(
            "--connect-timeout-s: expected a time > 0, got {}",
            args.connect_timeout_s
        )));
    }
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = args.threads {
        pool = pool.num_threads(n);
    }
    let pool = pool.build().context("cannot start the thread pool")?;
    pool.install(|| run_learn(&args, config, state, prior_wall_s, &out, worker))
}

fn run_learn(
    args: &LearnArgs,
    config: Config,
    state: Option<LearnState>,
    prior_wall_s: f64,
    out: &Path,
    worker: Option<(String, PathBuf)>,
) -> Result<(), Failure> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    let problem = config.problem();
    let t0 = Instant::now();
    let eval = Evaluator::build(&problem, config.delta, args.evaluator).map_err(usage)?;
    let precompute_s = t0.elapsed().as_secs_f64();

    let prepared = Prepared {
        args,
        config: &config,
        problem: &problem,
        eval: &eval,
        state,
        prior_wall_s,
        precompute_s,
        out,
    };
    let Some((run_id, worker_bin)) = worker else {
        return drive(prepared, InProcess::new(&eval, &config));
    };
    let secret = run_secret(&run_id);
    let mut transport = IceoryxTransport::new(
        &run_id,
        args.workers,
        config.clone(),
        args.evaluator,
        secret,
    )
    .context("cannot open the iceoryx2 services")?;
    let stale = transport.stale_cleanup();
    if !args.quiet && stale.removed + stale.failed > 0 {
        eprintln!(
            "coordinator: removed the resources of {} dead iceoryx2 node(s) of crashed runs ({} could not be removed)",
            stale.removed, stale.failed
        );
    }
    let mut children = Children(Vec::new());
    if args.manual {
        eprintln!(
            "coordinator: run {run_id} waiting for {} worker(s): start each with `fuzzy-irl-worker --run-id {run_id}`",
            args.workers
        );
        transport
            .admit_workers(Duration::from_secs_f64(args.connect_timeout_s))
            .context("the workers did not join")?;
    } else if !args.quiet {
        eprintln!(
            "coordinator: run {run_id}, starting {} worker(s) from {}",
            args.workers,
            worker_bin.display()
        );
    }
    // Share the cores between the workers unless told otherwise.
    let worker_threads = args.threads.unwrap_or_else(|| {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        (cores / args.workers as usize).max(1)
    });
    let spawned = if args.manual { 0 } else { args.workers };
    for i in 0..spawned {
        let child = std::process::Command::new(&worker_bin)
            .args([
                "--run-id",
                &run_id,
                "--index",
                &i.to_string(),
                "--workers",
                &args.workers.to_string(),
                "--threads",
                &worker_threads.to_string(),
            ])
            .args(if args.quiet {
                &["--quiet"][..]
            } else {
                &[][..]
            })
            .env(fuzzy_irl::ipc::SECRET_ENV, secret.to_string())
            .spawn()
            .with_context(|| format!("cannot start {}", worker_bin.display()))?;
        if !args.quiet {
            eprintln!("coordinator: worker {i} is pid {}", child.id());
        }
        children.0.push(child);
    }
    if !args.manual {
        transport.set_worker_pids(children.0.iter().map(std::process::Child::id).collect());
        wait_for_workers(&transport, &mut children, args.connect_timeout_s)?;
    }
    transport
        .prepare_workers(Duration::from_secs(600))
        .context("the workers could not get ready")?;
    let quiet = args.quiet;
    let transport = Fallback::new(
        transport,
        InProcess::new(&eval, &config),
        move |why: &str| {
            if !quiet {
                eprintln!("coordinator: {why}; the islands now run in the coordinator");
            }
        },
    );
    let result = drive(prepared, transport);
    children.finish();
    result
}

/// The run id (given or made from the process id and time) and the worker
/// executable (given or beside this one), checked.
fn worker_setup(args: &LearnArgs) -> Result<(String, PathBuf), Failure> {
    let run_id = match &args.run_id {
        Some(id) => {
            fuzzy_irl::ipc::check_run_id(id)
                .map_err(|e| usage(anyhow::anyhow!("--run-id: {e}")))?;
            id.clone()
        }
        None => format!(
            "{}-{}",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos())
        ),
    };
    let worker_bin = match &args.worker_bin {
        Some(p) => p.clone(),
        None => std::env::current_exe()
            .context("cannot locate this executable")?
            .with_file_name("fuzzy-irl-worker"),
    };
    if args.workers > fuzzy_irl::ipc::MAX_WORKERS {
        return Err(usage(anyhow::anyhow!(
            "--workers: expected at most {} workers, got {}",
            fuzzy_irl::ipc::MAX_WORKERS,
            args.workers
        )));
    }
    if !args.manual && !worker_bin.is_file() {
        return Err(usage(anyhow::anyhow!(
            "--worker-bin: no worker executable at {} (build it with `cargo build --release --workspace`)",
            worker_bin.display()
        )));
    }
    Ok((run_id, worker_bin))
}

/// A per-run secret from the run id, the time and the process id.
fn run_secret(run_id: &str) -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write(run_id.as_bytes());
    h.write_u32(std::process::id());
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    h.finish()
}

/// Waits until every worker listens, failing if one exits first or the
/// time runs out.
fn wait_for_workers(
    transport: &IceoryxTransport,
    children: &mut Children,
    timeout_s: f64,
) -> Result<(), Failure> {
    let start = Instant::now();
    let want = children.0.len();
    loop {
        let n = transport.connected_workers();
        if n >= want {
            return Ok(());
        }
        for (i, c) in children.0.iter_mut().enumerate() {
            if let Ok(Some(status)) = c.try_wait() {
                return Err(anyhow::anyhow!(
                    "worker {i} (pid {}) exited with {status} before connecting",
                    c.id()
                )
                .into());
            }
        }
        if start.elapsed().as_secs_f64() > timeout_s {
            return Err(anyhow::anyhow!(
                "only {n} of {want} worker(s) connected within {timeout_s} s (--connect-timeout-s)"
            )
            .into());
        }
        // Waiting for other processes to start: outside any round.
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Worker processes, killed if still running when dropped.
#[derive(Debug)]
struct Children(Vec<std::process::Child>);

impl Children {
    /// Waits up to 5 s for the workers to exit (after `Stop`), then kills the rest.
    fn finish(&mut self) {
        let deadline = Instant::now() + Duration::from_secs(5);
        for c in &mut self.0 {
            while Instant::now() < deadline {
                if let Ok(Some(_)) = c.try_wait() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        for c in &mut self.0 {
            if let Ok(None) = c.try_wait() {
                let _ = c.kill();
            }
            let _ = c.wait();
        }
    }
}

/// Stops the workers when the coordinator's transport is done with, and
/// reports its messaging cost.
trait Finish {
    fn finish(&self) {}
    fn messaging_s_per_round(&self) -> Option<f64> {
        None
    }
}

impl Finish for InProcess<'_> {}

impl Finish for Fallback<'_, IceoryxTransport, InProcess<'_>> {
    fn finish(&self) {
        if let Err(e) = self.primary().stop() {
            eprintln!("warning: could not tell the workers to stop: {e}");
        }
    }
    fn messaging_s_per_round(&self) -> Option<f64> {
        Some(self.primary().messaging_per_round_s())
    }
}

#[allow(clippy::too_many_arguments)]
/// What a learning run has ready before its first round, whatever the transport.
struct Prepared<'a> {
    args: &'a LearnArgs,
    config: &'a Config,
    problem: &'a WallFollowing,
    eval: &'a Evaluator,
    state: Option<LearnState>,
    prior_wall_s: f64,
    precompute_s: f64,
    out: &'a Path,
}

/// Runs the rounds through `transport` and writes the outputs.
fn drive<T: Transport + Finish>(run: Prepared<'_>, transport: T) -> Result<(), Failure> {
    let Prepared {
        args,
        config,
        problem,
        eval,
        state,
        prior_wall_s,
        precompute_s,
        out,
    } = run;
    let config = config.clone();
    let resumed = state.is_some();
    let learner = match state {
        Some(s) => Learner::resume(eval, transport, s).map_err(usage)?,
        None => Learner::new(eval, transport),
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
        .context("learning failed");
    let wall_s = prior_wall_s + t1.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let (state, transport) = learner.into_parts();
    transport.finish();
    let messaging_s_per_round = transport.messaging_s_per_round();
    let stop = stop?;

    let rules = RulesFile::new(
        problem.name(),
        &config,
        eval,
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
        workers: args.workers,
        messaging_s_per_round,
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

/// The content of `metrics.json`.
#[derive(Debug, serde::Serialize)]
struct MetricsFile {
    /// `fuzzy` or `baseline`.
    controller: String,
    /// The rules file driven, if any.
    rules: Option<String>,
    /// Number of rules driven (0 for the baseline).
    rule_count: usize,
    /// Runs per environment.
    runs_per_env: usize,
    /// Seed of the noise streams.
    seed: u64,
    /// Per environment: mean and standard deviation over its runs.
    environments: Vec<EnvSummary>,
    /// Every run.
    runs: Vec<RunMetrics>,
}

fn simulate(args: SimulateArgs) -> Result<MetricsFile, Failure> {
    let conjunction = commands::interop::conjunction(&args.conjunction)?;
    if args.runs == 0 {
        return Err(usage(anyhow::anyhow!(
            "--runs: expected at least 1 run, got 0"
        )));
    }
    let rules = match &args.rules {
        Some(p) => Some(RulesFile::load(p).map_err(usage)?),
        None => None,
    };
    let config = match &rules {
        Some(r) => r.config.clone(),
        None => Config::embedded_default()?,
    };
    let radius = config.simulator.body_radius_m();
    let envs = if args.envs.is_empty() {
        Environment::shipped(radius).map_err(usage)?
    } else {
        args.envs
            .iter()
            .map(|p| Environment::load(p, radius))
            .collect::<Result<Vec<_>, _>>()
            .map_err(usage)?
    };
    for (i, e) in envs.iter().enumerate() {
        if envs[..i].iter().any(|f| f.name == e.name) {
            return Err(usage(anyhow::anyhow!(
                "--env: two environments are named `{}`; names must differ (they name the output files)",
                e.name
            )));
        }
    }
    let fuzzy = match (&rules, args.baseline) {
        (Some(r), false) => Some(
            FuzzyController::new(r.rule_base(conjunction)).ok_or_else(|| {
                usage(anyhow::anyhow!(
                    "{}: the rules do not use the wall-following variables RD, DQ, orientation, LV, linear_acceleration, angular_velocity",
                    args.rules.as_ref().map_or(String::new(), |p| p.display().to_string())
                ))
            })?,
        ),
        _ => None,
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output directory {}", args.out.display()))?;
    let setup = config.batch_setup();
    let episodes = match &fuzzy {
        Some(f) => run_batch(&envs, setup, args.runs, args.seed, || f.clone()),
        None => run_batch(&envs, setup, args.runs, args.seed, || config.baseline()),
    };
    let label = if fuzzy.is_some() { "fuzzy" } else { "baseline" };
    let rule_count = fuzzy.as_ref().map_or(0, |f| f.rule_base().rules.len());
    let mut summaries = Vec::new();
    let mut all = Vec::new();
    for (env, eps) in envs.iter().zip(&episodes) {
        let runs: Vec<RunMetrics> = eps.iter().map(|e| e.metrics.clone()).collect();
        summaries.push(summarize(&env.name, &runs));
        all.extend(runs);
        if let Some(first) = eps.first() {
            let m = &first.metrics;
            let title = format!(
                "{} · {label} controller{} · run 0: {} · {:.1} s · RD {:.0} cm · v {:.0} cm/s",
                env.name,
                if rule_count > 0 {
                    format!(" ({rule_count} rules)")
                } else {
                    String::new()
                },
                if m.completed {
                    "completed"
                } else if m.collisions > 0 {
                    "collision"
                } else {
                    "not completed"
                },
                m.time_s,
                m.avg_rd_cm,
                m.avg_velocity_cm_s
            );
            let svg = path_svg(env, &first.path, &title);
            let path = args.out.join(format!("{}.svg", env.name));
            write_atomic(&path, svg.as_bytes())
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
    }
    let file = MetricsFile {
        controller: label.into(),
        rules: args.rules.as_ref().map(|p| p.display().to_string()),
        rule_count,
        runs_per_env: args.runs,
        seed: args.seed,
        environments: summaries,
        runs: all,
    };
    write_json(&args.out.join("metrics.json"), &file)?;
    if !args.quiet {
        print_summary(&file);
        println!("wrote {}", args.out.join("metrics.json").display());
    }
    Ok(file)
}

fn print_summary(m: &MetricsFile) {
    println!(
        "{} controller{}, {} runs per environment:",
        m.controller,
        if m.rule_count > 0 {
            format!(" ({} rules)", m.rule_count)
        } else {
            String::new()
        },
        m.runs_per_env
    );
    println!(
        "{:<6} {:>9} {:>10} {:>14} {:>16} {:>22} {:>12} {:>9}",
        "env", "completed", "collisions", "time s", "RD cm", "velocity cm/s", "Δv cm/s", "no-rule"
    );
    for e in &m.environments {
        println!(
            "{:<6} {:>6}/{:<2} {:>10} {:>7.1} ± {:<4.1} {:>8.1} ± {:<4.1} {:>14.1} ± {:<4.1} {:>6.2} ± {:<4.2} {:>7}",
            e.env,
            e.completed_runs,
            e.runs,
            e.collisions,
            e.time_s.mean,
            e.time_s.std,
            e.avg_rd_cm.mean,
            e.avg_rd_cm.std,
            e.avg_velocity_cm_s.mean,
            e.avg_velocity_cm_s.std,
            e.avg_velocity_change_cm_s.mean,
            e.avg_velocity_change_cm_s.std,
            e.no_rule_steps
        );
    }
}

/// The paper's Table 2: RD cm, velocity cm/s, velocity change cm/s, time s.
const PAPER_TABLE2: [(&str, [f64; 4]); 3] = [
    ("a", [70.0, 57.0, 4.23, 62.0]),
    ("b", [65.0, 51.0, 4.59, 106.0]),
    ("c", [63.0, 48.0, 5.48, 87.0]),
];

fn reproduce(args: ReproduceArgs) -> Result<(), Failure> {
    let learn_dir = args.out.join("learn");
    let learn_args = LearnArgs {
        config: None,
        delta: None,
        seed: None,
        islands: None,
        evaluator: EvaluatorKind::Grid,
        max_rules: None,
        out: learn_dir.clone(),
        resume: None,
        threads: args.threads,
        workers: 0,
        worker_bin: None,
        run_id: None,
        connect_timeout_s: 30.0,
        manual: false,
        quiet: false,
    };
    learn(learn_args)?;
    let sim = |baseline: bool, out: &str| SimulateArgs {
        rules: Some(learn_dir.join("rules.json")),
        envs: Vec::new(),
        runs: 10,
        seed: 1,
        out: args.out.join(out),
        baseline,
        conjunction: "product".into(),
        quiet: true,
    };
    let learned = simulate(sim(false, "simulate"))?;
    let baseline = simulate(sim(true, "baseline"))?;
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
