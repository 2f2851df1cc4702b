//! `fuzzy-irl study`: a batch δ sweep (Fig. 3).
//!
//! In-process (the default), the points run in parallel on one rayon pool
//! of `--threads` threads (default: one per core): as many points run at
//! once as the pool has threads, and each point's islands and simulated
//! runs share that same pool, so the study never starts more threads than
//! the budget. With `--workers N`, whole points are farmed over N worker
//! processes (`points::on_workers`): each learns and drives one point at a
//! time, the coordinator records them as they come. A point has the same
//! bytes either way.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::Context;

use fuzzy_irl::sim::Environment;
use fuzzy_irl::study::{PointKey, StudyFile, StudyJob, StudyPoint, StudySpec, is_study_toml};
use fuzzy_irl::{Config, EvaluatorKind, WallFollowing};

use super::{Failure, progress_bar, usage, usage_msg};

mod points;
/// Seed of the sonar-noise streams of every point's runs: the same for all
/// points (common random numbers), so points differ only by their rules.
const SIM_SEED: u64 = 1;

/// `fuzzy-irl study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// Learner configuration (TOML); a study file given here (one with
    /// `deltas`) is taken as --study [default: the study file's `config`,
    /// else the embedded configs/wall_following.toml]
    #[arg(long, value_name = "PATH")]
    config: Option<PathBuf>,
    /// Study file (TOML: deltas, seeds, runs_per_env, optional config and envs)
    /// [default: the embedded configs/delta_study.toml]
    #[arg(long, value_name = "PATH")]
    study: Option<PathBuf>,
    /// δ values, comma-separated [default: the study file's; embedded:
    /// 0.06, 0.1, 0.15, 0.2, 0.3, …, 0.9]
    #[arg(long, value_name = "D,D,...", value_delimiter = ',')]
    deltas: Option<Vec<f64>>,
    /// Seeds per δ: the config's seed, seed + 1, … [default: the study
    /// file's; embedded: 3]
    #[arg(long, value_name = "N")]
    seeds: Option<u32>,
    /// Simulated runs per environment and point [default: the study file's;
    /// embedded: 10]
    #[arg(long, value_name = "N")]
    runs: Option<usize>,
    /// Drive each point on a suite (training, evaluation, validation,
    /// NAME:N for the first N maps of one's seed, or a folder of maps)
    /// instead of the shipped environments a, b, c.
    #[arg(long, value_name = "NAME|DIR")]
    suite: Option<String>,
    /// Drive each point in these shipped environments only, comma-separated
    /// (`--envs b`: Fig. 3 as the paper measured it, in environment (b))
    /// [default: the study file's `envs`, else a, b, c].
    #[arg(long, value_name = "a,b,c", value_delimiter = ',')]
    envs: Option<Vec<String>>,
    /// Drive each point in this environment file (TOML); repeat for several.
    /// Combines with --envs and --suite.
    #[arg(long = "env", value_name = "PATH")]
    env_files: Vec<PathBuf>,
    /// Worker processes: `--workers N` farms whole points over N
    /// `fuzzy-irl worker`s (each learns and drives one point at a time,
    /// its islands on its own threads), over `--transport`; the points'
    /// bytes do not depend on it.
    #[command(flatten)]
    procs: super::procs::WorkerArgs,
    /// Learn every point from a score table measured in this suite's maps
    /// (as `learn --examples-from`): each point's own table, since its
    /// later rounds drive the controller learned at the point's δ and
    /// seed; each cached [default: the configuration's `[examples]`; none
    /// in the embedded one].
    #[arg(long, value_name = "SUITE")]
    examples_from: Option<String>,
    /// Where measured tables are cached [default: $FUZZY_IRL_CACHE, else
    /// $XDG_CACHE_HOME/fuzzy-irl, else ~/.cache/fuzzy-irl].
    #[arg(long, value_name = "DIR")]
    table_cache: Option<PathBuf>,
    /// How rules are evaluated.
    #[arg(long, value_name = "grid|scan", default_value = "grid")]
    evaluator: EvaluatorKind,
    /// Where it writes (study.json, study.csv, fig3.svg, points/), its
    /// threads, how much it says.
    #[command(flatten)]
    run: super::RunFlags,
}

impl StudyArgs {
    /// The study `coordinator --study FILE` runs: the file's points, the
    /// learning flags that apply to every point (`--config`,
    /// `--evaluator`, `--threads`, `--examples-from`, `--table-cache`,
    /// `--quiet` and the worker flags), into `out`.
    pub fn coordinated(study: PathBuf, out: PathBuf, learn: super::learn::LearnArgs) -> Self {
        Self {
            config: learn.config,
            study: Some(study),
            deltas: None,
            seeds: None,
            runs: None,
            suite: None,
            envs: None,
            env_files: Vec::new(),
            procs: learn.procs,
            examples_from: learn.examples_from,
            table_cache: learn.table_cache,
            evaluator: learn.evaluator,
            run: super::RunFlags {
                out,
                threads: learn.run.threads,
                quiet: learn.run.quiet,
            },
        }
    }
}

/// The study's spec (the file's, with the flags on top) and the learner
/// config's path (`None`: the embedded one).
fn spec(args: &StudyArgs) -> Result<(StudySpec, Option<PathBuf>), Failure> {
    let config_is_study = args.study.is_none()
        && args
            .config
            .as_ref()
            .and_then(|p| std::fs::read_to_string(p).ok())
            .is_some_and(|t| is_study_toml(&t));
    let study_path = if config_is_study {
        args.config.as_ref()
    } else {
        args.study.as_ref()
    };
    let mut spec = match study_path {
        Some(p) => StudySpec::load(p).map_err(usage)?,
        None => StudySpec::embedded_default().map_err(usage)?,
    };
    let config = match (&args.config, &spec.config, study_path) {
        (Some(c), _, _) if !config_is_study => Some(c.clone()),
        (_, Some(c), Some(study)) => {
            Some(study.parent().map_or_else(|| c.clone(), |dir| dir.join(c)))
        }
        (_, Some(c), None) => Some(c.clone()),
        _ => None,
    };
    if let Some(d) = &args.deltas {
        spec.deltas = d.clone();
        spec.validate("--deltas").map_err(usage)?;
    }
    if let Some(s) = args.seeds {
        spec.seeds = s;
        spec.validate("--seeds").map_err(usage)?;
    }
    if let Some(r) = args.runs {
        spec.runs_per_env = r;
        spec.validate("--runs").map_err(usage)?;
    }
    // The file's environment files are relative to it.
    if let (Some(envs), Some(dir)) = (&mut spec.envs, study_path.and_then(|p| p.parent())) {
        for e in envs.iter_mut() {
            if shipped_index(e).is_none() {
                *e = dir.join(&*e).display().to_string();
            }
        }
    }
    Ok((spec, config))
}

/// The place of a shipped environment's name (`a`, `b`, `c`) among them.
fn shipped_index(name: &str) -> Option<usize> {
    ["a", "b", "c"].iter().position(|n| *n == name)
}

/// The environments the points are driven in: `--envs` (shipped names),
/// `--env` files and `--suite`, in that order, if any is given; else the
/// study file's `envs`; else the shipped a, b, c. Two of one name are a
/// usage error (they name a point's figures).
fn study_envs(
    args: &StudyArgs,
    spec: &StudySpec,
    radius_m: f64,
) -> Result<Vec<Environment>, Failure> {
    let shipped = Environment::shipped(radius_m).map_err(usage)?;
    let named = |flag: &str, name: &str| match shipped_index(name) {
        Some(i) => Ok(shipped[i].clone()),
        None => Err(usage_msg(format!(
            "{flag}: expected a shipped environment (a, b or c), got `{name}`"
        ))),
    };
    let from_flags = args.envs.is_some() || !args.env_files.is_empty() || args.suite.is_some();
    let mut envs = Vec::new();
    if from_flags {
        for name in args.envs.iter().flatten() {
            envs.push(named("--envs", name)?);
        }
        for p in &args.env_files {
            envs.push(Environment::load(p, radius_m).map_err(usage)?);
        }
        if let Some(suite) = &args.suite {
            envs.extend(fuzzy_irl::maps::load_suite(suite, radius_m).map_err(usage)?);
        }
    } else if let Some(list) = &spec.envs {
        for e in list {
            match shipped_index(e) {
                Some(i) => envs.push(shipped[i].clone()),
                None => envs.push(Environment::load(Path::new(e), radius_m).map_err(usage)?),
            }
        }
    } else {
        envs = shipped;
    }
    if envs.is_empty() {
        return Err(usage_msg(
            "--envs/--env/--suite: no environment to drive the points in".into(),
        ));
    }
    for (i, e) in envs.iter().enumerate() {
        if envs[..i].iter().any(|f| f.name == e.name) {
            return Err(usage_msg(format!(
                "--envs/--env/--suite: two environments are named `{}`; names must differ",
                e.name
            )));
        }
    }
    Ok(envs)
}

/// What every point of the study shares.
struct StudyContext<'a> {
    /// The job every point is learned and driven by.
    job: &'a StudyJob,
    /// The problem of a study without `[examples]` (one for all points).
    problem: &'a std::sync::Arc<WallFollowing>,
    out: &'a Path,
}

/// Runs the command, then writes its `report.html` (also when it failed
/// or was stopped, saying so).
pub fn run(args: StudyArgs) -> Result<(), Failure> {
    let dir = args.run.out.clone();
    let quiet = args.run.quiet;
    super::report::after(&dir, super::report::Kind::Study, quiet, || {
        let out = args.run.out.clone();
        let json = out.join("study.json");
        // What a new study begins with, unless it was there before.
        let made: Vec<PathBuf> = ["study.json", "study.csv", "fig3.svg", "points"]
            .iter()
            .map(|f| out.join(f))
            .filter(|p| !p.exists())
            .collect();
        let fresh = !json.exists();
        let result = run_inner(args);
        // A new study that failed before its first point (workers that
        // never start, say) removes the files it began with.
        if result.is_err() && fresh && StudyFile::load(&json).is_ok_and(|s| s.points.is_empty()) {
            super::undo_unstarted(&out, false, &made);
        }
        result
    })
}

/// Runs `fuzzy-irl study`.
fn run_inner(args: StudyArgs) -> Result<(), Failure> {
    super::check_out_dir("--out", &args.run.out)?;
    let (spec, config_path) = spec(&args)?;
    let workers = super::procs::WorkerFlags::check(&args.procs)?;
    // With workers, `--threads` is each worker's: this process only
    // records the points (and drives them if every worker dies).
    let pool = super::run_thread_pool(args.run.threads, workers.is_some())?;
    let (job, keys) = job_of(&args, &spec, config_path.as_deref())?;
    let (base, env_names) = (
        &job.config,
        job.envs.iter().map(|e| e.name.clone()).collect(),
    );

    let json = args.run.out.join("study.json");
    let mut study = open_study(&json, base, spec.runs_per_env, env_names)?;
    study.set_pending(&keys);
    let mut pending: Vec<PointKey> = keys.iter().filter(|k| !study.has(k)).copied().collect();
    // The longest points first (a point's rules, and its time, grow with
    // δ), so the last to finish is a short one and no worker or thread
    // idles long at the end. The files are in δ order whatever the order
    // the points finish in.
    pending.sort_by(|a, b| b.delta.total_cmp(&a.delta).then(a.seed.cmp(&b.seed)));
    std::fs::create_dir_all(args.run.out.join("points"))
        .with_context(|| format!("cannot create {}", args.run.out.join("points").display()))?;
    fuzzy_irl::files::remove_stale_temporaries(&args.run.out);
    if !args.run.quiet && pending.len() < keys.len() {
        fuzzy_irl::say!(
            "study: {} of {} point(s) already in {}, skipped",
            keys.len() - pending.len(),
            keys.len(),
            json.display()
        );
    }

    let bar = progress_bar(args.run.quiet, keys.len() as u64, "points")?;
    bar.set_position((keys.len() - pending.len()) as u64);
    bar.reset_eta();
    bar.set_message("starting".into());

    let problem = std::sync::Arc::new(base.problem());
    let context = StudyContext {
        job: &job,
        problem: &problem,
        out: &args.run.out,
    };
    let study = Mutex::new(study);
    // Save once at the start, so a new study's files exist from the first
    // moment (and an old one's are checked writable).
    save(&study, &args.run.out)?;
    let finished = |p: StudyPoint, running: usize| -> Result<(), Failure> {
        let others = match running {
            0 => String::new(),
            n => format!(" · {n} running"),
        };
        bar.set_message(format!(
            "δ {} seed {}: {} rules, {}/{} runs completed{others}",
            p.delta, p.seed, p.rules, p.completed_runs, p.total_runs
        ));
        study
            .lock()
            .map_err(|_| anyhow::anyhow!("a study thread panicked"))?
            .insert(p);
        save(&study, &args.run.out)?;
        bar.inc(1);
        Ok(())
    };

    let ran = match &workers {
        None => points::in_process(&pool, &pending, &context, &finished),
        Some(flags) => points::on_workers(flags, &pending, &context, &finished, (&pool, &args)),
    };
    if let Err(e) = ran {
        bar.abandon();
        return Err(e);
    }
    bar.finish_and_clear();
    let study = study
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a study thread panicked"))?;
    if !args.run.quiet {
        print_table(&study);
        println!(
            "wrote {}, {} and {}",
            json.display(),
            args.run.out.join("study.csv").display(),
            args.run.out.join("fig3.svg").display()
        );
    }
    Ok(())
}

/// The job every point of the study is learned and driven by (the
/// learner configuration with `--examples-from`, the environments and
/// their routes), and the points, each one's configuration checked.
fn job_of(
    args: &StudyArgs,
    spec: &StudySpec,
    config_path: Option<&Path>,
) -> Result<(StudyJob, Vec<PointKey>), Failure> {
    let mut base = match config_path {
        Some(p) => Config::load(p)?,
        None => Config::embedded_default()?,
    };
    if let Some(suite) = &args.examples_from {
        base = super::examples::examples_from(base, suite)?;
    }
    // A measured table depends on each point's δ and seed (its later
    // rounds drive the controller learned at them): each point builds its
    // own, or reads it from the cache. Its suite is checked before
    // anything is written, and its maps go to the workers.
    let examples_maps = match base.examples {
        Some(_) => super::examples::suite_maps(&base, args.examples_from.is_some())?.1,
        None => Vec::new(),
    };
    let envs = study_envs(args, spec, base.simulator.body_radius_m())?;
    let keys = spec.points(base.seed);
    let job = StudyJob {
        routes: super::routes(&envs, &base.simulator),
        envs,
        config: base,
        evaluator: args.evaluator,
        runs_per_env: spec.runs_per_env,
        sim_seed: SIM_SEED,
        examples_maps,
        table_cache: args.table_cache.clone(),
    };
    // Every point's configuration is checked before anything is written.
    for k in &keys {
        job.point_config(*k).map_err(usage)?;
    }
    Ok((job, keys))
}

/// The study in `json` to resume (checked to be made with the same learner
/// config, runs and environments), or a new one.
fn open_study(
    json: &Path,
    base: &Config,
    runs_per_env: usize,
    env_names: Vec<String>,
) -> Result<StudyFile, Failure> {
    if !json.exists() {
        return Ok(StudyFile::new(base.clone(), runs_per_env, env_names));
    }
    let f = StudyFile::load(json).map_err(usage)?;
    f.compatible(base, runs_per_env, &env_names)
        .map_err(|why| {
            usage(anyhow::anyhow!(
                "{}: {why}; use another --out or remove the file",
                json.display()
            ))
        })?;
    Ok(f)
}

/// Rewrites the study's files.
fn save(study: &Mutex<StudyFile>, out: &Path) -> Result<(), Failure> {
    let s = study
        .lock()
        .map_err(|_| anyhow::anyhow!("a study thread panicked"))?;
    s.save(out).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(())
}

/// Means over seeds per δ, on stdout.
fn print_table(s: &StudyFile) {
    println!(
        "{:>6} {:>6} {:>8} {:>12} {:>8} {:>10} {:>10} {:>10}",
        "delta", "seeds", "rules", "Δv cm/s", "RD cm", "v cm/s", "completed", "collisions"
    );
    let mut i = 0;
    while i < s.points.len() {
        let d = s.points[i].delta;
        let group: Vec<&StudyPoint> = s.points[i..]
            .iter()
            .take_while(|p| (p.delta - d).abs() < 1e-12)
            .collect();
        i += group.len();
        let n = group.len() as f64;
        let mean = |f: fn(&StudyPoint) -> f64| group.iter().map(|p| f(p)).sum::<f64>() / n;
        println!(
            "{:>6} {:>6} {:>8.1} {:>12.2} {:>8.1} {:>10.1} {:>6}/{:<3} {:>10}",
            d,
            group.len(),
            mean(|p| p.rules as f64),
            mean(|p| p.avg_velocity_change_cm_s),
            mean(|p| p.avg_rd_cm),
            mean(|p| p.avg_velocity_cm_s),
            group.iter().map(|p| p.completed_runs).sum::<usize>(),
            group.iter().map(|p| p.total_runs).sum::<usize>(),
            group.iter().map(|p| p.collisions).sum::<u32>()
        );
    }
}
