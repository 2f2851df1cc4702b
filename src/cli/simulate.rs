//! `fuzzy-irl simulate`: drive a learned controller (or the baseline) in
//! simulated environments; writes `metrics.json`, `paths.json` (every
//! run's path, for `report.html`) and one SVG per environment.

use std::path::{Path, PathBuf};

use anyhow::Context;

use fuzzy_irl::Config;
use fuzzy_irl::controller::FuzzyController;
use fuzzy_irl::files::write_atomic;
use fuzzy_irl::maps::load_suite;
use fuzzy_irl::rules_file::RulesFile;
use fuzzy_irl::sim::batch::{EnvSummary, run_batch, summarize};
use fuzzy_irl::sim::perception::PerceptionVariant;
use fuzzy_irl::sim::svg::path_svg;
use fuzzy_irl::sim::{Environment, Episode, RunMetrics, SimulatorConfig};

use super::{Failure, conjunction, usage, write_json};

/// The flags of `simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// The rule base (rules.json from `learn`); its config gives the robot,
    /// reference distance and velocity. Not needed with --baseline.
    #[arg(long, value_name = "PATH", required_unless_present = "baseline")]
    pub rules: Option<PathBuf>,
    /// An environment file (TOML); repeat for several [default, with no
    /// --suite either: the shipped a, b, c].
    #[arg(long = "env", value_name = "PATH")]
    pub envs: Vec<PathBuf>,
    /// A suite of maps: training, evaluation or validation (configs/suites.toml),
    /// NAME:N for the first N maps of one's seed (the suite's own first), or a
    /// folder of .toml maps; repeat for several. Combines with --env.
    #[arg(long = "suite", value_name = "NAME|DIR")]
    pub suites: Vec<String>,
    /// Runs per environment (different sonar-noise seeds).
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub runs: usize,
    /// Seed of the sonar-noise streams.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Drive the hand-written proportional baseline instead of the rules.
    #[arg(long)]
    pub baseline: bool,
    /// Conjunction of the fuzzy inference.
    #[arg(long, value_name = "product|min", default_value = "product")]
    pub conjunction: String,
    /// Read the sonar another way than the project's perception, to see
    /// whether a controller only works under one reading of it:
    /// `ties-by-index` (the nearest-sensor fallback breaks ties by sensor
    /// number), `cone-from-centre` (each cone cast from the robot's centre,
    /// the range less the body's radius), `axis-points` (echoes on the beam
    /// axes, no re-placement); docs/method.md, "The perception, exactly".
    #[arg(long, value_name = "VARIANT", default_value = "standard", value_parser = perception_variant)]
    pub perception: PerceptionVariant,
    /// Where it writes, its threads, how much it says.
    #[command(flatten)]
    pub run: super::RunFlags,
}

/// Parses `--perception`.
fn perception_variant(s: &str) -> Result<PerceptionVariant, String> {
    PerceptionVariant::named(s).ok_or_else(|| {
        let names: Vec<&str> = PerceptionVariant::ALL.iter().map(|v| v.name()).collect();
        format!("expected one of {}, got `{s}`", names.join(", "))
    })
}

fn is_standard(v: &PerceptionVariant) -> bool {
    *v == PerceptionVariant::Standard
}

/// The content of `metrics.json` (written by `simulate`, read by `report`).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct MetricsFile {
    /// `fuzzy` or `baseline`.
    pub controller: String,
    /// The rules file driven, if any.
    pub rules: Option<String>,
    /// Number of rules driven (0 for the baseline).
    pub rule_count: usize,
    /// Runs per environment.
    pub runs_per_env: usize,
    /// Seed of the noise streams.
    pub seed: u64,
    /// How the sonar was read, when not as the project's perception does.
    #[serde(default, skip_serializing_if = "is_standard")]
    pub perception: PerceptionVariant,
    /// Per environment: mean and standard deviation over its runs.
    pub environments: Vec<EnvSummary>,
    /// Every run.
    pub runs: Vec<RunMetrics>,
}

/// The format of `paths.json`.
pub const PATHS_FORMAT: &str = "fuzzy-irl/paths/1";

/// The content of `paths.json`: every environment's walls and every run's
/// path, to the centimetre (what `report.html` draws).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct PathsFile {
    /// [`PATHS_FORMAT`].
    pub format: String,
    /// One entry per environment, in `metrics.json`'s order.
    pub envs: Vec<EnvPaths>,
}

/// An environment's walls and its runs' paths.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct EnvPaths {
    /// The environment's name.
    pub env: String,
    /// Its walls: polylines in metres, and whether each is closed.
    pub walls: Vec<fuzzy_irl::sim::environment::Wall>,
    /// Its runs, in order.
    pub runs: Vec<RunPath>,
}

/// One run's path and how it ended.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct RunPath {
    /// The run's index.
    pub run: usize,
    /// Went round and came back.
    pub completed: bool,
    /// Touched a wall (the path's last point is where).
    pub collided: bool,
    /// The robot's centre at every control step, cm.
    pub points_cm: Vec<[i32; 2]>,
}

impl EnvPaths {
    fn of(env: &Environment, episodes: &[Episode]) -> Self {
        let cm = |v: f64| (v * 100.0).round() as i32;
        Self {
            env: env.name.clone(),
            walls: env.wall.clone(),
            runs: episodes
                .iter()
                .map(|e| RunPath {
                    run: e.metrics.run,
                    completed: e.metrics.completed,
                    collided: e.metrics.collisions > 0,
                    points_cm: e.path.iter().map(|p| [cm(p.x), cm(p.y)]).collect(),
                })
                .collect(),
        }
    }
}

/// Runs `fuzzy-irl simulate`; returns what it wrote to `metrics.json`.
pub fn run(args: SimulateArgs) -> Result<MetricsFile, Failure> {
    let pool = super::run_thread_pool(args.run.threads, false)?;
    pool.install(|| simulate(args))
}

/// [`run`] on the current pool.
fn simulate(args: SimulateArgs) -> Result<MetricsFile, Failure> {
    super::check_out_dir("--out", &args.run.out)?;
    let conjunction = conjunction(&args.conjunction)?;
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
    let envs = environments(&args.envs, &args.suites, &config.simulator)?;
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
    std::fs::create_dir_all(&args.run.out)
        .with_context(|| format!("cannot create output directory {}", args.run.out.display()))?;
    let setup = fuzzy_irl::sim::batch::BatchSetup {
        perception: args.perception,
        ..config.batch_setup()
    };
    let routes = super::routes(&envs, &config.simulator);
    let episodes = match &fuzzy {
        Some(f) => run_batch(&envs, &routes, setup, args.runs, args.seed, || f.clone()),
        None => run_batch(&envs, &routes, setup, args.runs, args.seed, || {
            config.baseline()
        }),
    };
    let label = if fuzzy.is_some() { "fuzzy" } else { "baseline" };
    let rule_count = fuzzy.as_ref().map_or(0, |f| f.rule_base().rules.len());
    let mut summaries = Vec::new();
    let mut all = Vec::new();
    let mut paths = PathsFile {
        format: PATHS_FORMAT.to_string(),
        envs: Vec::new(),
    };
    for ((env, eps), route) in envs.iter().zip(&episodes).zip(&routes) {
        paths.envs.push(EnvPaths::of(env, eps));
        let runs: Vec<RunMetrics> = eps.iter().map(|e| e.metrics.clone()).collect();
        summaries.push(summarize(&env.name, &runs));
        all.extend(runs);
        if let Some(first) = eps.first() {
            write_path_svg(&args.run.out, env, route.as_ref(), first, label, rule_count)?;
        }
    }
    let file = MetricsFile {
        controller: label.into(),
        rules: args.rules.as_ref().map(|p| p.display().to_string()),
        rule_count,
        runs_per_env: args.runs,
        seed: args.seed,
        perception: args.perception,
        environments: summaries,
        runs: all,
    };
    write_json(&args.run.out.join("paths.json"), &paths)?;
    write_json(&args.run.out.join("metrics.json"), &file)?;
    if !args.run.quiet {
        print_summary(&file);
        println!("wrote {}", args.run.out.join("metrics.json").display());
    }
    Ok(file)
}

/// The environments of `--env` and `--suite` (default: the shipped
/// ones), for the robot `sim`; their names must differ (they name the
/// output files).
fn environments(
    paths: &[PathBuf],
    suites: &[String],
    sim: &SimulatorConfig,
) -> Result<Vec<Environment>, Failure> {
    let radius_m = sim.body_radius_m();
    let mut envs = if paths.is_empty() && suites.is_empty() {
        Environment::shipped(radius_m).map_err(usage)?
    } else {
        paths
            .iter()
            .map(|p| Environment::load(p, radius_m))
            .collect::<Result<Vec<_>, _>>()
            .map_err(usage)?
    };
    for suite in suites {
        envs.extend(load_suite(suite, radius_m).map_err(usage)?);
    }
    for (i, e) in envs.iter().enumerate() {
        if envs[..i].iter().any(|f| f.name == e.name) {
            return Err(usage(anyhow::anyhow!(
                "--env/--suite: two environments are named `{}`; names must differ (they name the output files)",
                e.name
            )));
        }
    }
    Ok(envs)
}

/// Draws the first run of `env` into `out/<env>.svg`.
fn write_path_svg(
    out: &Path,
    env: &Environment,
    route: Option<&fuzzy_irl::sim::route::Route>,
    first: &Episode,
    label: &str,
    rule_count: usize,
) -> Result<(), Failure> {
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
    let svg = path_svg(env, &first.path, route, &title);
    let path = out.join(format!("{}.svg", env.name));
    write_atomic(&path, svg.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// The table `simulate` prints.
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
        "{:<6} {:>9} {:>10} {:>14} {:>16} {:>16} {:>22} {:>12} {:>9} {:>7}",
        "env",
        "completed",
        "collisions",
        "time s",
        "RD cm",
        "|RD - ref| cm",
        "velocity cm/s",
        "Δv cm/s",
        "no-rule",
        "route"
    );
    for e in &m.environments {
        println!(
            "{:<6} {:>6}/{:<2} {:>10} {:>7.1} ± {:<4.1} {:>8.1} ± {:<4.1} {:>8.1} ± {:<4.1} {:>14.1} ± {:<4.1} {:>6.2} ± {:<4.2} {:>7} {:>7}",
            e.env,
            e.completed_runs,
            e.runs,
            e.collisions,
            e.time_s.mean,
            e.time_s.std,
            e.avg_rd_cm.mean,
            e.avg_rd_cm.std,
            e.rd_error_cm.mean,
            e.rd_error_cm.std,
            e.avg_velocity_cm_s.mean,
            e.avg_velocity_cm_s.std,
            e.avg_velocity_change_cm_s.mean,
            e.avg_velocity_change_cm_s.std,
            e.no_rule_steps,
            e.route_share
                .as_ref()
                .map_or("-".to_string(), |r| format!("{:.0} %", 100.0 * r.mean))
        );
    }
}
