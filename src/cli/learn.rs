//! `fuzzy-irl learn` (and the body of `coordinator`): learn a rule base,
//! in this process or with worker processes, and write `rules.json`,
//! `learn.json` and `checkpoint.bin`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;

use fuzzy_irl::config::DEFAULT_CONFIG_NAME;
use fuzzy_irl::irl::checkpoint::{CHECKPOINT_FILE, CHECKPOINT_VERSION, Checkpoint};
use fuzzy_irl::irl::report::{ExamplesReport, LearnReport, peak_rss_bytes};
use fuzzy_irl::irl::run::CheckpointedRun;
use fuzzy_irl::rules_file::RulesFile;
use fuzzy_irl::survey::MeasuredProblem;
use fuzzy_irl::survey::MeasuredTable;
use fuzzy_irl::{
    Config, ConfigError, Evaluator, EvaluatorKind, InProcess, LearnState, Learner, Problem, Stop,
    Transport,
};

use super::crew::{Launched, TablesFile, learn_workload};
#[cfg(feature = "iceoryx2")]
use super::crew::{OfferedTables, finish_workers, on_transport};
use super::procs::WorkerFlags;
use super::{Failure, progress_bar, run_thread_pool, usage, usage_msg, write_json};

/// The flags of `learn` and `coordinator`.
#[derive(Debug, Clone, clap::Args)]
pub struct LearnArgs {
    /// Configuration file (TOML) [default: the embedded configs/wall_following.toml].
    #[arg(long, value_name = "PATH", conflicts_with = "resume")]
    pub config: Option<PathBuf>,
    /// An embedded configuration (its name and text) in place of
    /// `config` (set by `reproduce`, not a flag).
    #[arg(skip)]
    pub preset: Option<(&'static str, &'static str)>,
    /// δ of condition (3), in (0, 1] [default: the configuration's `delta`, 0.2 in the embedded one].
    #[arg(long, value_name = "D", conflicts_with = "resume")]
    pub delta: Option<f64>,
    /// The seed every random stream derives from [default: the configuration's `seed`, 1 in the embedded one].
    #[arg(long, value_name = "N", conflicts_with = "resume")]
    pub seed: Option<u64>,
    /// Islands K (at least --workers) [default: the configuration's `islands.count`, 1 in the embedded one].
    #[arg(long, value_name = "K", conflicts_with = "resume")]
    pub islands: Option<usize>,
    /// Rule evaluator: `grid` (summed-area tables) or `scan` (example by example).
    /// Both give the same rule base.
    #[arg(long, value_name = "grid|scan", default_value = "grid")]
    pub evaluator: EvaluatorKind,
    /// Stop after N committed rules (the run is then reported incomplete) [default: when every example is covered].
    #[arg(long, value_name = "N")]
    pub max_rules: Option<usize>,
    /// Continue the run whose checkpoint is in DIR (its configuration, seed
    /// and islands are used; outputs go to DIR).
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// Worker processes and how to reach them.
    #[command(flatten)]
    pub procs: super::procs::WorkerArgs,
    /// Write the checkpoint at most once per S seconds (and always after
    /// the last rule); 0 writes it after every committed rule. A killed
    /// run resumed loses at most S seconds of rounds, never bytes.
    #[arg(long, value_name = "S", default_value_t = DEFAULT_CHECKPOINT_INTERVAL_S)]
    pub checkpoint_interval_s: f64,
    /// Learn from a score table measured in this suite's maps (`training`,
    /// `validation`, `evaluation`, `NAME:N` for the first N maps of one's
    /// seed, a folder of maps or one map file)
    /// instead of the forward model's: sets `[examples] from` (docs/method.md,
    /// "Examples measured in the world") [default: the configuration's
    /// `[examples]`; none in the embedded one].
    #[arg(long, value_name = "SUITE", conflicts_with = "resume")]
    pub examples_from: Option<String>,
    /// Where measured tables are cached [default: $FUZZY_IRL_CACHE, else
    /// $XDG_CACHE_HOME/fuzzy-irl, else ~/.cache/fuzzy-irl].
    #[arg(long, value_name = "DIR")]
    pub table_cache: Option<PathBuf>,
    /// Where it writes, its threads, how much it says.
    #[command(flatten)]
    pub run: super::RunFlags,
}

/// The default of `--checkpoint-interval-s`. Each checkpoint is flushed
/// to disk before its rename (about 0.7 ms here); after every rule that
/// was 15–25 % of a default `learn` (534 rules in under 2 s).
pub const DEFAULT_CHECKPOINT_INTERVAL_S: f64 = 1.0;

/// What a learning run has ready before its first round, whatever the
/// transport: the flags, the problem and its evaluator, and the state to
/// start from.
pub(super) struct LearnSetup<'a> {
    pub(super) args: &'a LearnArgs,
    pub(super) config: &'a Config,
    pub(super) problem: &'a (dyn Problem + Send + Sync),
    /// The measured table the problem scores by, with `[examples]`.
    pub(super) measured: Option<&'a std::sync::Arc<MeasuredTable>>,
    pub(super) eval: &'a Evaluator,
    pub(super) state: Option<LearnState>,
    pub(super) prior_wall_s: f64,
    pub(super) precompute_s: f64,
    pub(super) out: &'a Path,
}

/// Loads the configuration and applies command-line overrides; each
/// override is validated under its flag's name.
fn load_config(args: &LearnArgs) -> Result<Config, ConfigError> {
    let mut config = match (&args.config, args.preset) {
        (Some(p), _) => Config::load(p)?,
        (None, Some((name, text))) => Config::from_toml_str(text, name)?,
        (None, None) => Config::embedded_default()?,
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
    if let Some(suite) = &args.examples_from {
        config = super::examples::examples_from(config, suite)?;
    }
    Ok(config)
}

/// The longest `--checkpoint-interval-s`, s (a day).
const MAX_CHECKPOINT_INTERVAL_S: f64 = 86_400.0;

/// Runs `fuzzy-irl learn`. A fresh run that fails before its first
/// committed rule (workers that never join, say) removes its empty
/// checkpoint, and its folder if it made it.
pub fn run(args: LearnArgs) -> Result<(), Failure> {
    let fresh = args.resume.is_none();
    let made_dir = fresh && !args.run.out.exists();
    let made_checkpoint = std::sync::atomic::AtomicBool::new(false);
    let out = args.run.out.clone();
    let result = run_inner(args, &made_checkpoint);
    if result.is_err() && made_checkpoint.load(std::sync::atomic::Ordering::Relaxed) {
        let path = out.join(CHECKPOINT_FILE);
        let empty = Checkpoint::load(&path).is_ok_and(|c| c.state.rules.is_empty());
        if empty {
            super::undo_unstarted(&out, made_dir, &[path]);
        }
    }
    result
}

fn run_inner(
    mut args: LearnArgs,
    made_checkpoint: &std::sync::atomic::AtomicBool,
) -> Result<(), Failure> {
    super::check_resume_or_out(args.resume.as_ref(), &args.run.out)?;
    let Start {
        config,
        state,
        prior_wall_s,
        out,
    } = Start::of(&args)?;
    // Check the process flags before anything is written.
    let workers = WorkerFlags::check(&args.procs)?;
    // Without the unvisited cells the examples are not the full grid.
    args.evaluator = fuzzy_irl::survey::evaluator_kind(&config, args.evaluator);
    if workers.is_some() {
        warn_idle_workers(&args, config.islands.count);
    }
    // With workers, `--threads` is each worker's: this process builds the
    // score tables on every core, since the workers can only wait for them
    // (on one thread, that wait was most of what two local workers lost
    // against the in-process run).
    let pool = run_thread_pool(args.run.threads, workers.is_some())?;
    pool.install(|| {
        // The problem first: a bad suite or cached table writes nothing.
        let (problem, measured, measured_with) = problem_for(&args, &config, workers.as_ref())?;
        std::fs::create_dir_all(&out)
            .with_context(|| format!("cannot create output directory {}", out.display()))?;
        fuzzy_irl::files::remove_stale_temporaries(&out);
        // A fresh run checkpoints its empty state before any worker starts
        // (after its measured table, when the workers helped build it):
        // `--resume` then works from the first moment, wherever a kill lands.
        if state.is_none() {
            Checkpoint {
                version: CHECKPOINT_VERSION,
                config: config.clone(),
                state: LearnState::new(problem.examples().len()),
                learn_wall_s: 0.0,
            }
            .save(&out.join(CHECKPOINT_FILE))
            .context("cannot write the first checkpoint")?;
            made_checkpoint.store(true, std::sync::atomic::Ordering::Relaxed);
        }
        // The workers start (and join) while the tables are built.
        let workload = learn_workload(&config, args.evaluator, measured.as_deref())?;
        let digest = workload.digest();
        let launched = match (&workers, measured_with) {
            (Some(_), Some(mut launched)) => {
                launched.set_workload(workload);
                Some(launched)
            }
            (Some(flags), None) => Some(super::crew::launch(
                flags,
                workload,
                args.run.threads,
                args.run.quiet,
            )?),
            (None, _) => None,
        };
        // With workers, the tables are built in a file they map, and this
        // process maps it too.
        let t0 = Instant::now();
        let (eval, tables) = super::crew::build_tables(
            problem.clone(),
            &config,
            args.evaluator,
            digest,
            workers.as_ref(),
            args.run.quiet,
        )
        .map_err(usage)?;
        let setup = LearnSetup {
            args: &args,
            config: &config,
            problem: &*problem,
            measured: measured.as_ref(),
            eval: &eval,
            state,
            prior_wall_s,
            precompute_s: t0.elapsed().as_secs_f64(),
            out: &out,
        };
        match (workers, launched) {
            (Some(flags), Some(launched)) => with_workers(setup, flags, launched, tables),
            _ => drive(setup, InProcess::new(&eval, &config)),
        }
    })
}

/// What a learning run starts from: its configuration, the state to go
/// on from (`None`: a fresh run), the learning time before, and its folder.
struct Start {
    config: Config,
    state: Option<LearnState>,
    prior_wall_s: f64,
    out: PathBuf,
}

impl Start {
    /// The checkpoint of `--resume`, or the configuration with the flags
    /// on top; the flags of the rounds checked.
    fn of(args: &LearnArgs) -> Result<Self, Failure> {
        let every = args.checkpoint_interval_s;
        if !(0.0..=MAX_CHECKPOINT_INTERVAL_S).contains(&every) {
            return Err(usage_msg(format!(
                "--checkpoint-interval-s: expected seconds from 0 to {MAX_CHECKPOINT_INTERVAL_S}, got {every}"
            )));
        }
        let start = match &args.resume {
            Some(dir) => {
                let cp = Checkpoint::load(&dir.join(CHECKPOINT_FILE)).map_err(usage)?;
                Self {
                    config: cp.config,
                    state: Some(cp.state),
                    prior_wall_s: cp.learn_wall_s,
                    out: dir.clone(),
                }
            }
            None => Self {
                config: load_config(args)?,
                state: None,
                prior_wall_s: 0.0,
                out: args.run.out.clone(),
            },
        };
        if let Some(0) = args.max_rules {
            return Err(usage_msg(
                "--max-rules: expected at least 1 rule, got 0".into(),
            ));
        }
        Ok(start)
    }
}

/// Island k runs on worker k mod N: with fewer islands than workers some
/// workers idle, which is said. The islands are not raised, since K is
/// part of what is learned (another K is another search, with other bytes).
fn warn_idle_workers(args: &LearnArgs, islands: usize) {
    let workers = args.procs.workers as usize;
    if workers > islands {
        fuzzy_irl::say!(
            "warning: --workers {workers} with {islands} island(s): island k runs on worker k mod N, so {} worker(s) will idle; give --islands {workers} (or more) to use them all",
            workers - islands,
        );
    }
}

/// The problem the run learns (with its measured table, if any) and,
/// with workers, those already started to help build a measured table
/// that was not in the cache (its look-aheads farmed).
fn problem_for(
    args: &LearnArgs,
    config: &Config,
    workers: Option<&WorkerFlags>,
) -> Result<ProblemAndCrew, Failure> {
    let (from_flag, cache_dir) = (args.examples_from.is_some(), args.table_cache.as_deref());
    let Some(flags) = workers else {
        let (p, m) = super::examples::problem(config, cache_dir, from_flag, args.run.quiet)?;
        return Ok((p, m, None));
    };
    match super::examples::problem_or_maps(config, cache_dir, from_flag, args.run.quiet)? {
        Ok((p, m)) => Ok((p, m, None)),
        Err(maps) => {
            let placeholder = learn_workload(config, args.evaluator, None)?;
            let mut launched =
                super::crew::launch(flags, placeholder, args.run.threads, args.run.quiet)?;
            let table = launched.measure(flags, config, &maps, cache_dir, args.run.quiet)?;
            let (p, m) = super::examples::problem_with(config, Some(std::sync::Arc::new(table)))?;
            Ok((p, m, Some(launched)))
        }
    }
}

/// A problem every thread of the run shares.
type SharedProblem = std::sync::Arc<dyn Problem + Send + Sync>;

/// The problem of a run, its measured table, and the workers started to
/// help measure it.
type ProblemAndCrew = (
    SharedProblem,
    Option<std::sync::Arc<MeasuredTable>>,
    Option<Launched>,
);

/// Runs the rounds through `transport`, checkpointing after each rule,
/// and writes the outputs.
pub(super) fn drive<T: Transport>(mut run: LearnSetup<'_>, transport: T) -> Result<(), Failure> {
    let resumed = run.state.is_some();
    let learner = match run.state.take() {
        Some(s) => Learner::resume(run.eval, transport, s).map_err(|e| {
            let file = run
                .args
                .resume
                .as_deref()
                .unwrap_or(Path::new("."))
                .join(CHECKPOINT_FILE);
            usage_msg(format!(
                "{}: {e}: a checkpoint of another configuration or problem",
                file.display()
            ))
        })?,
        None => Learner::new(run.eval, transport),
    };
    let learner = learner.max_rules(run.args.max_rules);
    let bar = progress_bar(
        run.args.run.quiet,
        run.eval.examples().len() as u64,
        "examples covered",
    )?;
    bar.set_position(learner.state().covered.covered() as u64);

    let checkpoint_path = run.out.join(CHECKPOINT_FILE);
    let learned = CheckpointedRun {
        config: run.config,
        path: &checkpoint_path,
        interval: std::time::Duration::from_secs_f64(run.args.checkpoint_interval_s),
        prior_wall_s: run.prior_wall_s,
    }
    .run(learner, |s| {
        bar.set_message(format!("round {} · {} rules", s.round, s.rules.len()));
        bar.set_position(s.covered.covered() as u64);
    });
    bar.finish_and_clear();
    let (state, transport, wall_s) = (learned.state, learned.transport, learned.wall_s);
    let stop = learned.stop.context("learning failed")?;
    let report = LearnReport {
        rules: state.rules.len(),
        examples_total: run.eval.examples().len(),
        examples_covered: state.covered.covered(),
        complete: stop == Stop::Complete,
        delta: run.config.delta,
        seed: run.config.seed,
        islands: run.config.islands.count,
        evaluator: run.args.evaluator.to_string(),
        rule_evaluations: state.rule_evaluations,
        wall_s,
        precompute_s: run.precompute_s,
        peak_rss_bytes: peak_rss_bytes(),
        threads: match run.args.procs.workers {
            0 => rayon::current_num_threads(),
            n => super::procs::worker_threads(run.args.run.threads, n),
        },
        precompute_threads: rayon::current_num_threads(),
        resumed,
        workers: run.args.procs.workers,
        messaging_s_per_round: transport.messaging_s_per_round(),
        examples: examples_report(run.config, run.measured),
    };
    write_outputs(&run, &state, &report)
}

/// What `learn.json` says of the measured table, with `[examples]`.
fn examples_report(
    config: &Config,
    table: Option<&std::sync::Arc<MeasuredTable>>,
) -> Option<ExamplesReport> {
    let (ex, t) = (config.examples.as_ref()?, table?);
    let changed = MeasuredProblem::new(config.problem(), t.clone(), ex.unvisited)
        .map_or(0, |p| p.cells_changed());
    Some(ExamplesReport {
        from: ex.from.clone(),
        cells: t.cells.len(),
        cells_changed: changed,
        visits_recorded: t.visits_recorded,
        lookaheads: t.lookaheads,
    })
}

/// Writes `rules.json` and `learn.json`, and the summary line.
fn write_outputs(
    run: &LearnSetup<'_>,
    state: &LearnState,
    report: &LearnReport,
) -> Result<(), Failure> {
    let rules = RulesFile::new(
        run.problem.name(),
        run.config,
        run.eval,
        run.problem.inputs(),
        run.problem.outputs(),
        &state.rules,
        state.covered.covered(),
    );
    write_json(&run.out.join("rules.json"), &rules)?;
    write_json(&run.out.join("learn.json"), report)?;
    if run.args.run.quiet {
        return Ok(());
    }
    let source = if report.resumed {
        "from checkpoint".to_string()
    } else {
        run.args
            .config
            .as_ref()
            .map_or(DEFAULT_CONFIG_NAME.to_string(), |p| p.display().to_string())
    };
    fuzzy_irl::say!(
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
        source,
        report.wall_s,
        report.precompute_s,
    );
    fuzzy_irl::say!("wrote {}", run.out.join("rules.json").display());
    Ok(())
}

/// The flags `reproduce` learns with: the embedded default into `out`.
pub(super) fn default_args(out: PathBuf, threads: Option<usize>) -> LearnArgs {
    LearnArgs {
        config: None,
        preset: None,
        delta: None,
        seed: None,
        islands: None,
        evaluator: EvaluatorKind::Grid,
        max_rules: None,
        resume: None,
        procs: super::procs::WorkerArgs::default(),
        checkpoint_interval_s: DEFAULT_CHECKPOINT_INTERVAL_S,
        examples_from: None,
        table_cache: None,
        run: super::RunFlags {
            out,
            threads,
            quiet: false,
        },
    }
}

/// Runs the learning rounds on worker processes.
#[cfg(not(feature = "iceoryx2"))]
pub(super) fn with_workers(
    _run: LearnSetup<'_>,
    _flags: WorkerFlags,
    _launched: Launched,
    _tables: Option<TablesFile>,
) -> Result<(), Failure> {
    Err(usage_msg(
        "--workers: this fuzzy-irl was built without a worker transport".into(),
    ))
}

/// Runs the learning rounds on worker processes over iceoryx2, with a
/// fallback to this process.
#[cfg(feature = "iceoryx2")]
pub(super) fn with_workers(
    run: LearnSetup<'_>,
    flags: WorkerFlags,
    launched: Launched,
    tables: Option<TablesFile>,
) -> Result<(), Failure> {
    use fuzzy_irl::InProcess;
    use fuzzy_irl::irl::rounds::Fallback;

    let args = run.args;
    let workload = learn_workload(run.config, args.evaluator, run.measured.map(|t| &**t))?;
    let offered = OfferedTables {
        file: tables.as_ref().map(|t| t.path.display().to_string()),
        bytes: &|| {
            let digest = workload.digest();
            run.eval
                .tables_bytes(digest, fuzzy_irl::transport::remote::MAX_TABLES_BYTES)
        },
    };
    let (opened, mut workers) = launched.ready(&flags, offered)?;
    // Every worker is ready, with the tables mapped: the name can go (the
    // maps stay valid), so a coordinator killed later leaves no file.
    drop(tables);
    let quiet = args.run.quiet;
    let result = on_transport!(opened, transport => {
        let transport = Fallback::new(
            transport,
            InProcess::new(run.eval, run.config),
            move |why: &str| {
                if !quiet {
                    fuzzy_irl::say!("coordinator: {why}; the islands now run in the coordinator");
                }
            },
        );
        drive(run, transport)
    });
    finish_workers(&mut workers);
    result
}
