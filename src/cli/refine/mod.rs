//! `fuzzy-irl refine`: the rule-cooperation stage. Selects rules of a
//! learned rule base and widens their feet, judged in closed loop on a
//! suite (the training suite by default); writes `rules.json` (same
//! format as `learn`), `refine.json` and `checkpoint.bin`.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::Context;

use fuzzy_irl::farm::Farm;
use fuzzy_irl::maps::{SOLVABLE_MARGIN_M, check_solvable, load_suite};
use fuzzy_irl::refine::objectives::SuiteMap;
use fuzzy_irl::refine::{
    PassProgress, PassSummary, REFINE_CHECKPOINT_FORMAT, RefineCheckpoint, RefineJob,
    RefineSettings, RefineState, Refiner,
};
use fuzzy_irl::rules_file::RulesFile;

use super::{Failure, progress_bar, run_thread_pool, usage, usage_msg};

mod outputs;
pub(crate) use outputs::RefineReport;

/// File name of the refine checkpoint inside its output folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// The flags of `refine`.
#[derive(Debug, Clone, clap::Args)]
pub struct RefineArgs {
    /// The rule base to refine (rules.json from `learn`).
    #[arg(
        long,
        value_name = "PATH",
        required_unless_present = "resume",
        conflicts_with = "resume"
    )]
    pub rules: Option<PathBuf>,
    /// The suite whose runs judge a rule base: training, NAME:N (the first
    /// N maps of a named suite's seed: training:36 is training's 12 maps
    /// and the next 24), or a folder of maps. Never the evaluation suite
    /// for a result you report.
    #[arg(
        long,
        value_name = "NAME|DIR",
        default_value = DEFAULT_SUITE,
        conflicts_with = "resume"
    )]
    pub suite: String,
    /// Islands K.
    #[arg(long, value_name = "K", conflicts_with = "resume", default_value_t = RefineSettings::default().islands)]
    pub islands: u32,
    /// Independent searches R of K islands each, from seeds S, S+1, …,
    /// driven together (over the same pool or workers) on the same runs;
    /// each pass writes the best over them all, and refine.json's
    /// `passes[i].restarts` holds each one's best.
    #[arg(long, value_name = "R", conflicts_with = "resume", default_value_t = RefineSettings::default().restarts)]
    pub restarts: u32,
    /// Seed of the search and of the sonar noise [default: the rules file's seed].
    #[arg(long, value_name = "S", conflicts_with = "resume")]
    pub seed: Option<u64>,
    /// Most rules the result may keep (beyond, those of smallest FF go).
    #[arg(long, value_name = "N", conflicts_with = "resume", default_value_t = RefineSettings::default().search.max_rules)]
    pub max_rules: usize,
    /// Generations after the initial one, per pass.
    #[arg(long, value_name = "G", conflicts_with = "resume", default_value_t = RefineSettings::default().generations)]
    pub generations: u32,
    /// Individuals per island.
    #[arg(long, value_name = "P", conflicts_with = "resume", default_value_t = RefineSettings::default().search.population)]
    pub population: usize,
    /// Runs per map (different sonar-noise seeds, the same for every individual).
    #[arg(long, value_name = "R", conflicts_with = "resume", default_value_t = RefineSettings::default().runs_per_map)]
    pub runs: usize,
    /// Output tuning: each kept rule's crisp outputs may move up to this
    /// many grid steps either way (0: the consequents stay as learned).
    #[arg(long, value_name = "STEPS", conflicts_with = "resume", default_value_t = RefineSettings::default().search.output_shift_steps)]
    pub tune_outputs: u8,
    /// A budget of rule bases driven, over all passes, counted in runs (a
    /// child stopped by racing counts by the runs it drove): a pass stops
    /// before the generation that would start past it, and no pass starts
    /// after (a generation is not cut short) [default: no budget, the
    /// generations decide].
    #[arg(long, value_name = "N", conflicts_with = "resume")]
    pub evaluations: Option<u64>,
    /// How the GA selects: `pareto` (NSGA-II on failed runs, collisions,
    /// RD error, velocity, velocity change and rules; the pick is the
    /// front's best on the validation suite) or `ranked` (one order:
    /// completed runs, collisions, cost, rules; the pick is the best on
    /// the suite).
    #[arg(long, value_enum, value_name = "pareto|ranked", conflicts_with = "resume", default_value_t = RefineSettings::default().selection)]
    pub selection: fuzzy_irl::refine::Selection,
    /// Racing: a child stops being driven once it has failed more runs
    /// than its island's best (`ranked`) or than any parent by two
    /// (`pareto`, where it changes nothing but the runs driven); its runs
    /// not driven count as failed.
    #[arg(long, value_enum, value_name = "on|off", conflicts_with = "resume", default_value_t = RefineSettings::default().racing)]
    pub racing: fuzzy_irl::refine::Racing,
    /// Passes: each pass after the first refines the rule base the one
    /// before wrote, with the same settings and seed (earlier passes'
    /// outputs go to DIR/pass-K/).
    #[arg(long, value_name = "N", conflicts_with = "resume", default_value_t = DEFAULT_PASSES)]
    pub passes: u32,
    /// Continue the refinement checkpointed in DIR (its input, suite,
    /// settings and seed are used; outputs go to DIR).
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// Worker processes that drive the rule bases, and how to reach them.
    #[command(flatten)]
    pub procs: super::procs::WorkerArgs,
    /// Stop after this many generations of this invocation (the checkpoint
    /// stays; `--resume` goes on). For tests of the resume.
    #[arg(long, value_name = "G", hide = true)]
    pub stop_after: Option<u32>,
    /// Where it writes, its threads, how much it says.
    #[command(flatten)]
    pub run: super::RunFlags,
}

/// The suite a refinement is judged on when `--suite` is not given: the
/// 12 training maps and the next 24 of the training seed, one run each
/// (`RefineSettings::runs_per_map`): the same 36 runs a rule base as 3
/// runs on each of the 12, and more validation laps over 8 seeds
/// (docs/experiments/refine.md, "More maps, one run each").
pub const DEFAULT_SUITE: &str = "training:36";

/// Passes of a refinement when `--passes` is not given.
pub const DEFAULT_PASSES: u32 = 2;

/// The suite's maps with the routes of their solvability check.
fn suite_maps(
    name: &str,
    radius_m: f64,
    sim: &fuzzy_irl::sim::SimulatorConfig,
) -> Result<Vec<SuiteMap>, Failure> {
    let envs = load_suite(name, radius_m).map_err(usage)?;
    if envs.is_empty() {
        return Err(usage_msg(format!("--suite {name}: the suite has no map")));
    }
    envs.into_iter()
        .map(|env| match check_solvable(&env, sim, SOLVABLE_MARGIN_M) {
            Ok(c) => Ok(SuiteMap {
                route: c.route(),
                env,
            }),
            Err(e) => Err(usage_msg(format!(
                "--suite {name}: map `{}` is not solvable: {e}",
                env.name
            ))),
        })
        .collect()
}

/// What a refinement runs on: fresh from the flags, or from a checkpoint.
#[derive(Clone)]
struct Job {
    input: RulesFile,
    /// Names the rules in errors.
    rules_name: String,
    suite: String,
    settings: RefineSettings,
    seed: u64,
    out: PathBuf,
    /// A resumed run's state and the map names it was made with.
    resumed: Option<(RefineState, Vec<String>)>,
    prior_wall_s: f64,
    /// Which pass this is.
    progress: PassProgress,
}

impl Job {
    fn resume(dir: &Path) -> Result<Self, Failure> {
        let file = dir.join(CHECKPOINT_FILE);
        let c = RefineCheckpoint::load(&file).map_err(usage)?;
        Ok(Self {
            input: c.input,
            rules_name: format!("{} (checkpointed input)", file.display()),
            suite: c.suite,
            settings: c.settings,
            seed: c.seed,
            out: dir.to_path_buf(),
            resumed: Some((c.state, c.maps)),
            prior_wall_s: c.wall_s,
            progress: c.passes,
        })
    }

    fn fresh(args: &RefineArgs) -> Result<Self, Failure> {
        let path = args
            .rules
            .clone()
            .ok_or_else(|| usage_msg("--rules: expected a rules.json".into()))?;
        let input = RulesFile::load(&path).map_err(usage)?;
        let d = RefineSettings::default();
        let s = RefineSettings {
            islands: args.islands,
            restarts: args.restarts,
            generations: args.generations,
            runs_per_map: args.runs,
            search: fuzzy_irl::refine::search::SearchParams {
                max_rules: args.max_rules,
                population: args.population,
                output_shift_steps: args.tune_outputs,
                ..d.search
            },
            max_evaluations: args.evaluations,
            selection: args.selection,
            racing: args.racing,
            ..d
        };
        let passes = args.passes;
        if passes == 0 {
            return Err(usage_msg("--passes: expected at least 1, got 0".into()));
        }
        Ok(Self {
            seed: args.seed.unwrap_or(input.seed),
            progress: PassProgress::first(passes, input.rules.len()),
            input,
            rules_name: path.display().to_string(),
            suite: args.suite.clone(),
            settings: s,
            out: args.run.out.clone(),
            resumed: None,
            prior_wall_s: 0.0,
        })
    }

    /// The pass after this one, which refines `done`'s rule base; `None`
    /// when this was the last (or it kept its input: the next pass would
    /// repeat it).
    fn next(self, done: PassDone) -> Option<Self> {
        let p = &self.progress;
        let driven = p.done.iter().map(|s| s.runs_driven).sum::<u64>() + done.summary.runs_driven;
        let spent = self
            .settings
            .budget_spent(driven, u64::from(done.summary.input.runs));
        if p.pass >= p.passes || done.summary.kept_input || spent {
            return None;
        }
        let lineage = done.summary.kept.iter().map(|&i| p.lineage[i]).collect();
        let mut finished = p.done.clone();
        finished.push(done.summary);
        Some(Self {
            input: done.rules,
            rules_name: format!("{} (pass {}'s rules)", done.dir.display(), p.pass),
            progress: PassProgress {
                pass: p.pass + 1,
                passes: p.passes,
                lineage,
                done: finished,
                began_wall_s: done.wall_s,
            },
            resumed: None,
            ..self
        })
    }
}

/// What a finished pass wrote.
struct PassDone {
    /// Its rule base.
    rules: RulesFile,
    /// Its figures.
    summary: PassSummary,
    /// Where it wrote them.
    dir: PathBuf,
    /// Wall time at its end (all passes), s.
    wall_s: f64,
}

/// Runs the command, then writes its `report.html` (also when it failed
/// or was stopped, saying so).
pub fn run(args: RefineArgs) -> Result<(), Failure> {
    let dir = args.resume.clone().unwrap_or_else(|| args.run.out.clone());
    let quiet = args.run.quiet;
    super::report::after(&dir, super::report::Kind::Refine, quiet, || run_inner(args))
}

/// Runs `fuzzy-irl refine`: its passes, one after the other.
fn run_inner(args: RefineArgs) -> Result<(), Failure> {
    super::check_resume_or_out(args.resume.as_ref(), &args.run.out)?;
    let started = Instant::now();
    let mut job = match &args.resume {
        Some(dir) => Job::resume(dir)?,
        None => Job::fresh(&args)?,
    };
    // Generations this invocation has run, for --stop-after.
    let mut generations_run = 0u32;
    loop {
        let Some(done) = run_pass(&args, &job, started, &mut generations_run)? else {
            return Ok(());
        };
        match job.next(done) {
            Some(next) => job = next,
            None => return Ok(()),
        }
    }
}

/// Runs one pass of `job`; `None` if `--stop-after` stopped it.
fn run_pass(
    args: &RefineArgs,
    job: &Job,
    started: Instant,
    generations_run: &mut u32,
) -> Result<Option<PassDone>, Failure> {
    let Job {
        input,
        rules_name,
        suite,
        settings,
        seed,
        out,
        resumed: state,
        prior_wall_s,
        progress,
    } = job.clone();
    let sim = input.config.simulator.clone();
    // `NAME:N` is NAME's maps and more of its seed.
    let named = suite.split(':').next().unwrap_or_default();
    if named == "evaluation" && !args.run.quiet {
        fuzzy_irl::say!(
            "warning: refining on the evaluation suite: what it then reports there measures the set the rules were chosen on"
        );
    }
    let maps = suite_maps(&suite, sim.body_radius_m(), &sim)?;
    // The suite the Pareto front's pick is made on.
    let pick_maps = match settings.selection {
        fuzzy_irl::refine::Selection::Pareto => {
            if named == "validation" && !args.run.quiet {
                fuzzy_irl::say!(
                    "warning: refining on the validation suite, where --selection pareto also makes its pick"
                );
            }
            Some(suite_maps("validation", sim.body_radius_m(), &sim)?)
        }
        fuzzy_irl::refine::Selection::Ranked => None,
    };
    let map_names: Vec<String> = maps.iter().map(|m| m.env.name.clone()).collect();
    let job = RefineJob {
        rules: input,
        maps,
        settings,
        seed,
    };
    let refiner = job.refiner(&rules_name).map_err(usage)?;
    if let Some((_, names)) = &state
        && *names != map_names
    {
        return Err(usage_msg(format!(
            "--resume: the suite `{suite}` now holds other maps than when the checkpoint was written"
        )));
    }
    let workers = super::procs::WorkerFlags::check(&args.procs)?;
    // With workers, `--threads` is each worker's: the coordinator keeps
    // every core, since it drives the rule bases itself once every worker
    // is gone.
    let pool = run_thread_pool(args.run.threads, workers.is_some())?;
    let threads = match workers {
        None => pool.current_num_threads(),
        Some(_) => super::procs::worker_threads(args.run.threads, args.procs.workers),
    };
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    fuzzy_irl::files::remove_stale_temporaries(&out);
    let run = Run {
        args,
        job: &job,
        refiner: &refiner,
        suite: &suite,
        map_names: &map_names,
        out: &out,
        started,
        prior_wall_s,
        threads,
        coordinator_threads: pool.current_num_threads(),
        progress: &progress,
        generations_run: std::sync::atomic::AtomicU32::new(*generations_run),
        pick_maps: pick_maps.as_deref(),
    };
    let done = pool.install(|| match workers {
        None => run.drive(state.map(|(s, _)| s), &mut Farm::here()),
        Some(flags) => run.with_workers(state.map(|(s, _)| s), &flags),
    })?;
    *generations_run = run.generations_run.into_inner();
    Ok(done)
}

/// A refinement ready to run, whatever evaluates its rule bases.
struct Run<'a> {
    args: &'a RefineArgs,
    job: &'a RefineJob,
    refiner: &'a Refiner<'a>,
    suite: &'a str,
    map_names: &'a [String],
    out: &'a Path,
    started: Instant,
    prior_wall_s: f64,
    threads: usize,
    coordinator_threads: usize,
    progress: &'a PassProgress,
    /// Generations this invocation has run (all passes), for --stop-after.
    generations_run: std::sync::atomic::AtomicU32,
    /// The maps a `pareto` pick is made on (the validation suite).
    pick_maps: Option<&'a [SuiteMap]>,
}

impl Run<'_> {
    fn wall_s(&self) -> f64 {
        self.prior_wall_s + self.started.elapsed().as_secs_f64()
    }

    fn checkpoint(&self, state: &RefineState) -> Result<(), Failure> {
        RefineCheckpoint {
            format: REFINE_CHECKPOINT_FORMAT.into(),
            input: self.job.rules.clone(),
            suite: self.suite.into(),
            maps: self.map_names.to_vec(),
            settings: self.job.settings,
            seed: self.job.seed,
            state: state.clone(),
            wall_s: self.wall_s(),
            passes: self.progress.clone(),
        }
        .save(&self.out.join(CHECKPOINT_FILE))
        .map_err(|e| Failure::from(anyhow::anyhow!(e)))
    }

    /// Drives the rule bases on worker processes, falling back to this
    /// process when every worker is gone.
    #[cfg(feature = "iceoryx2")]
    fn with_workers(
        &self,
        state: Option<RefineState>,
        flags: &super::procs::WorkerFlags,
    ) -> Result<Option<PassDone>, Failure> {
        let workload = fuzzy_irl::farm::workload_of(self.job).map_err(|e| anyhow::anyhow!(e))?;
        let quiet = self.args.run.quiet;
        let (opened, mut workers) = super::crew::Crew::open(
            flags,
            workload,
            self.args.run.threads,
            quiet,
            super::crew::OfferedTables::none(),
        )?;
        let result = super::crew::on_transport!(opened, transport => {
            let mut transport = transport;
            let mut farm = Farm::on(&mut transport, |why: &str| {
                if !quiet {
                    fuzzy_irl::say!("coordinator: {why}");
                }
            });
            let result = self.drive(state, &mut farm);
            let on_workers = farm.on_workers();
            drop(farm);
            if on_workers && let Err(e) = transport.stop() {
                fuzzy_irl::say!("warning: could not tell the workers to stop: {e}");
            }
            result
        });
        super::crew::finish_workers(&mut workers);
        result
    }

    #[cfg(not(feature = "iceoryx2"))]
    fn with_workers(
        &self,
        _state: Option<RefineState>,
        _flags: &super::procs::WorkerFlags,
    ) -> Result<Option<PassDone>, Failure> {
        Err(usage_msg(
            "--workers: this fuzzy-irl was built without a worker transport".into(),
        ))
    }

    /// The generations, a checkpoint after each, then the outputs; `None`
    /// if `--stop-after` stopped it first.
    fn drive(
        &self,
        state: Option<RefineState>,
        farm: &mut Farm<'_>,
    ) -> Result<Option<PassDone>, Failure> {
        let (args, refiner, settings) = (self.args, self.refiner, self.job.settings);
        let failed = |e: fuzzy_irl::refine::RefineError| Failure::from(anyhow::anyhow!(e));
        let bar = progress_bar(
            args.run.quiet,
            u64::from(settings.generations),
            "generations",
        )?;
        let mut state = match state {
            Some(s) => s,
            None => refiner.init(farm).map_err(failed)?,
        };
        self.checkpoint(&state)?;
        bar.set_position(u64::from(state.generation));
        let earlier = self.progress.done.iter().map(|s| s.runs_driven).sum();
        while !refiner.done_after(&state, earlier) {
            if args
                .stop_after
                .is_some_and(|n| self.generations_run.load(Ordering::Relaxed) >= n)
            {
                bar.finish_and_clear();
                return Ok(None);
            }
            refiner.step(&mut state, farm).map_err(failed)?;
            self.generations_run.fetch_add(1, Ordering::Relaxed);
            self.checkpoint(&state)?;
            if let Some(r) = state.history.last() {
                bar.set_message(format!(
                    "best {}/{} runs, {} rules, cost {:.2}",
                    r.best.completed, r.best.runs, r.best.rules, r.best.cost
                ));
            }
            bar.set_position(u64::from(state.generation));
        }
        bar.finish_and_clear();
        self.write_outputs(&state).map(Some)
    }
}

/// The default `refine` of a rules file into `out` (for `reproduce`).
pub fn default_args(rules: PathBuf, out: PathBuf, threads: Option<usize>) -> RefineArgs {
    let d = RefineSettings::default();
    RefineArgs {
        rules: Some(rules),
        suite: DEFAULT_SUITE.into(),
        islands: d.islands,
        restarts: d.restarts,
        seed: None,
        max_rules: d.search.max_rules,
        generations: d.generations,
        population: d.search.population,
        runs: d.runs_per_map,
        tune_outputs: d.search.output_shift_steps,
        evaluations: d.max_evaluations,
        selection: d.selection,
        racing: d.racing,
        resume: None,
        procs: super::procs::WorkerArgs::default(),
        stop_after: None,
        passes: DEFAULT_PASSES,
        run: super::RunFlags {
            out,
            threads,
            quiet: true,
        },
    }
}
