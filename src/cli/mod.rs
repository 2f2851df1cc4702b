//! The `fuzzy-irl` command line: one module per subcommand, and the
//! helpers they share (exit codes, thread pool, progress bar, JSON files,
//! the worker executable, `--conjunction`).

mod coordinator;
mod crew;
mod eval;
mod examples;
mod export;
mod learn;
mod maps;
mod procs;
mod progress;
#[cfg(test)]
mod reference;
mod refine;
mod report;
mod reproduce;
mod simulate;
mod stop;
mod study;

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

use fuzzy_irl::ConfigError;
use fuzzy_irl::files::write_atomic;
use fuzzy_irl::fuzzy::Conjunction;
use fuzzy_irl::transport::supervise::WorkerExe;
pub use stop::ResumeHint;

/// The flags `learn`, `refine`, `study` and `simulate` share: where a
/// run writes, on how many threads, how much it says. Each command names
/// its own default folder ([`out_in`]); `--resume`, whose checkpoint holds
/// something else for each, stays with `learn` and `refine`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunFlags {
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Threads; with --workers, each worker's (this process keeps every
    /// core) [default: one per core; with --workers, cores / N]. The result
    /// does not depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Print only warnings and errors: no progress bar, summary, table or listing.
    #[arg(long)]
    pub quiet: bool,
}

/// `--out`'s default for a command: `dir`.
pub(super) fn out_in(dir: &'static str) -> impl FnOnce(clap::Arg) -> clap::Arg {
    move |a| a.default_value(dir).required(false)
}

/// `--out`'s default for a command that resumes: `dir`, and refused
/// beside `--resume` (the checkpoint's folder is the output's).
pub(super) fn resumable_out_in(dir: &'static str) -> impl FnOnce(clap::Arg) -> clap::Arg {
    move |a| out_in(dir)(a).conflicts_with("resume")
}

/// Learns fuzzy controllers with the Iterative Rule Learning genetic
/// algorithm of Mucientes et al.
#[derive(Debug, Parser)]
#[command(name = "fuzzy-irl", version, about, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Learn a rule base (writes DIR/rules.json, DIR/learn.json, DIR/checkpoint.bin).
    #[command(mut_arg("out", resumable_out_in("out/learn")))]
    Learn(learn::LearnArgs),
    /// Drive a learned controller in simulated environments (writes DIR/metrics.json, DIR/paths.json, DIR/<env>.svg).
    #[command(
        mut_arg("out", out_in("out/simulate")),
        mut_arg("threads", |a| a.help("Threads [default: one per core]. The result does not depend on it."))
    )]
    Simulate(simulate::SimulateArgs),
    /// Learn with workers started by hand: like `learn --workers N --run-id ID`,
    /// but waits for N `fuzzy-irl worker --run-id ID` (on this host or, with
    /// `--transport zenoh`, on others) instead of starting them.
    Coordinator(coordinator::CoordinatorArgs),
    /// Be a worker of a run: join the coordinator named by `--run-id` (over
    /// iceoryx2 on this host, or Zenoh with `--connect`), run the islands or
    /// drive the rule bases it assigns, exit when it stops or is gone. The
    /// same code as the standalone `fuzzy-irl-worker`.
    #[cfg(feature = "iceoryx2")]
    Worker(fuzzy_irl::transport::worker_cli::WorkerCli),
    /// Learn with the default config (and the five-input configs/front.toml),
    /// refine, simulate 10 runs per shipped environment and on the evaluation
    /// suite, and print a table shaped like the paper's Table 2.
    Reproduce(reproduce::ReproduceArgs),
    /// Learn and simulate for many δ and seeds (Fig. 3); writes DIR/study.json,
    /// DIR/study.csv, DIR/fig3.svg and DIR/points/; resumes where it stopped.
    #[command(mut_arg("out", out_in("out/study")))]
    Study(study::StudyArgs),
    /// Write a rule base as fuzzylite FLL, IEC 61131-7 FCL or readable text.
    Export(export::ExportArgs),
    /// Run a rule base on input rows (CSV on stdin or a file); write the outputs as CSV.
    Eval(eval::EvalArgs),
    /// Make the rules cooperate: select rules and widen their feet, judged in closed
    /// loop on the training suite (writes DIR/rules.json, DIR/refine.json, DIR/checkpoint.bin).
    #[command(mut_arg("out", resumable_out_in("out/refine")))]
    Refine(refine::RefineArgs),
    /// Write DIR/report.html again from a reproduce, study or refine folder
    /// (also one whose run failed or was stopped): a page of plots and tables.
    Report(report::ReportArgs),
    /// Procedural environments: `maps generate` writes them, `maps show` checks and draws them.
    #[command(subcommand)]
    Maps(maps::MapsCommand),
}

/// The exit codes of every command but `worker`, for its `--help`.
pub const EXIT_CODES_HELP: &str = "Exit codes: 0 done, 1 a failure while running, 2 a usage or configuration error (nothing written), 130 stopped by SIGINT, SIGTERM or SIGHUP (a run with workers stops them and removes its shared files first).";

/// The whole command line as clap sees it: [`Cli`] with the exit codes
/// in every command's help (`worker`'s are its own).
pub fn command() -> clap::Command {
    fn footer(cmd: clap::Command) -> clap::Command {
        let help = if cmd.get_name() == "worker" {
            fuzzy_irl_worker_exit_codes()
        } else {
            EXIT_CODES_HELP
        };
        let cmd = cmd.after_help(help);
        let names: Vec<String> = cmd
            .get_subcommands()
            .map(|c| c.get_name().to_string())
            .collect();
        names
            .iter()
            .fold(cmd, |cmd, name| cmd.mut_subcommand(name, footer))
    }
    footer(Cli::command())
}

/// `worker`'s exit codes.
fn fuzzy_irl_worker_exit_codes() -> &'static str {
    #[cfg(feature = "iceoryx2")]
    {
        fuzzy_irl::transport::worker_cli::EXIT_CODES_HELP
    }
    #[cfg(not(feature = "iceoryx2"))]
    {
        EXIT_CODES_HELP
    }
}

impl Cli {
    /// Parses the process's arguments with [`command`] (clap's usage
    /// errors exit 2, `--help` and `--version` 0), with what a stop
    /// signal will say of how to go on.
    pub fn parse_args() -> (Self, ResumeHint) {
        let cmd = command();
        let argv: Vec<std::ffi::OsString> = std::env::args_os().collect();
        let matches = cmd.clone().get_matches_from(&argv);
        let hint = ResumeHint::of(&cmd, &matches, &argv);
        (
            Self::from_arg_matches(&matches).unwrap_or_else(|e| e.exit()),
            hint,
        )
    }

    /// Whether this is `fuzzy-irl worker`, a process that ends on the first
    /// stop signal like the standalone worker.
    pub fn is_worker(&self) -> bool {
        #[cfg(feature = "iceoryx2")]
        {
            matches!(self.command, Command::Worker(_))
        }
        #[cfg(not(feature = "iceoryx2"))]
        {
            false
        }
    }

    /// Runs the subcommand.
    pub fn run(self) -> Result<(), Failure> {
        match self.command {
            Command::Learn(args) => learn::run(args),
            Command::Coordinator(args) => coordinator::run(args),
            #[cfg(feature = "iceoryx2")]
            Command::Worker(args) => {
                match fuzzy_irl::transport::worker_cli::run(args, fuzzy_irl::jobs::SKILLS) {
                    0 => Ok(()),
                    code => Err(Failure {
                        code,
                        error: anyhow::anyhow!("the worker stopped with exit code {code}"),
                        said: true,
                    }),
                }
            }
            Command::Simulate(args) => simulate::run(args).map(|_| ()),
            Command::Reproduce(args) => reproduce::run(args),
            Command::Study(args) => study::run(args),
            Command::Export(args) => export::run(args),
            Command::Eval(args) => eval::run(args),
            Command::Maps(command) => maps::run(command),
            Command::Refine(args) => refine::run(args),
            Command::Report(args) => report::run(args),
        }
    }
}

/// Writes the report.html of every command under way (a stop signal is
/// about to end the process).
pub fn report_on_signal() {
    report::on_signal();
}

/// The paper's Table 2 per environment: RD cm, velocity cm/s, velocity
/// change cm/s, time s (`reproduce` prints it, its report shows it).
const PAPER_TABLE2: [(&str, [f64; 4]); 3] = [
    ("a", [70.0, 57.0, 4.23, 62.0]),
    ("b", [65.0, 51.0, 4.59, 106.0]),
    ("c", [63.0, 48.0, 5.48, 87.0]),
];

/// The simulation folders of a `reproduce` folder, per controller: its
/// label, its folder for (a), (b), (c) and its folder for the evaluation
/// suite (`reproduce` writes them, its report reads them).
const REPRODUCE_SIMULATIONS: [(&str, &str, &str); 4] = [
    ("IRL", "simulate", "evaluation"),
    ("IRL meas.", "simulate-measured", "evaluation-measured"),
    ("refined", "simulate-refined", "evaluation-refined"),
    ("baseline", "baseline", "evaluation-baseline"),
];

/// An error with the exit code it maps to: 2 for usage and configuration
/// errors, 1 for everything else.
#[derive(Debug)]
pub struct Failure {
    /// The process exit code.
    pub code: u8,
    /// What went wrong.
    pub error: anyhow::Error,
    /// Already said on stderr (by a worker), not to be said again.
    pub said: bool,
}

impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Self {
        Self {
            code: 1,
            error,
            said: false,
        }
    }
}

impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Self {
        usage(e)
    }
}

/// A usage or configuration error (exit code 2).
fn usage(e: impl Into<anyhow::Error>) -> Failure {
    Failure {
        code: 2,
        error: e.into(),
        said: false,
    }
}

/// A usage error from a message.
fn usage_msg(msg: String) -> Failure {
    usage(anyhow::anyhow!(msg))
}

/// Each environment's route ([`fuzzy_irl::sim::route`]), against which
/// its runs are judged; for one the solvability check cannot follow round,
/// says why on stderr and gives none (its runs complete on coming back
/// near their start, whichever way they went).
fn routes(
    envs: &[fuzzy_irl::sim::Environment],
    sim: &fuzzy_irl::sim::SimulatorConfig,
) -> Vec<Option<fuzzy_irl::sim::route::Route>> {
    envs.iter()
        .map(|env| match fuzzy_irl::maps::route_of(env, sim) {
            Ok(r) => Some(r),
            Err(e) => {
                fuzzy_irl::say!(
                    "{}: no route round its wall ({e}); a run completes on coming back near the start, whichever way it went",
                    env.name
                );
                None
            }
        })
        .collect()
}

/// Checks `--threads` and builds a rayon pool of that many threads
/// (default: one per core).
fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, Failure> {
    check_threads(threads)?;
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        pool = pool.num_threads(n);
    }
    Ok(pool.build().context("cannot start the thread pool")?)
}

/// The thread pool of a run's own process, which may have worker
/// processes: with workers, `--threads` is each worker's and this process
/// keeps every core (it builds what the workers wait for, and drives when
/// they are gone); without, `--threads` is its own. `--threads 0` is refused either way.
fn run_thread_pool(
    threads: Option<usize>,
    with_workers: bool,
) -> Result<rayon::ThreadPool, Failure> {
    check_threads(threads)?;
    thread_pool(if with_workers { None } else { threads })
}

/// Refuses `--threads 0` (exit 2).
fn check_threads(threads: Option<usize>) -> Result<(), Failure> {
    match threads {
        Some(0) => Err(usage_msg(
            "--threads: expected at least 1 thread, got 0".into(),
        )),
        _ => Ok(()),
    }
}

/// A run's progress over `len` steps of `what` ("examples covered",
/// "points"): a bar on a terminal, a line every few seconds on any other
/// stderr, nothing when `quiet`.
fn progress_bar(quiet: bool, len: u64, what: &str) -> Result<progress::Progress, Failure> {
    progress::Progress::new(quiet, len, what)
}

/// After a failed run (exit 1 or 2; not a stop signal, whose files
/// resume the run), removes what it made before it did any work: the
/// files `made` that exist, then `dir` if the run made it (`made_dir`)
/// and it is left empty. A run that fails after doing work keeps what
/// resumes it (docs/dev/testing.md, "What a failed run leaves").
fn undo_unstarted(dir: &Path, made_dir: bool, made: &[PathBuf]) {
    if fuzzy_irl::interrupt::requested() {
        return;
    }
    for f in made {
        let gone = if f.is_dir() {
            std::fs::remove_dir(f)
        } else {
            std::fs::remove_file(f)
        };
        // A folder that holds something now (a failed point's files) is
        // left as it is.
        if let Err(e) = gone
            && !matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::DirectoryNotEmpty
            )
        {
            fuzzy_irl::say!("warning: cannot remove {}: {e}", f.display());
        }
    }
    if made_dir && std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_none()) {
        let _ = std::fs::remove_dir(dir);
    }
}

/// `n` and the noun `one` agreeing with it: `1 run`, `3 runs`, `2 passes`.
fn count(n: impl Into<u64>, one: &str) -> String {
    match n.into() {
        1 => format!("1 {one}"),
        n if one.ends_with('s') => format!("{n} {one}es"),
        n => format!("{n} {one}s"),
    }
}

/// Writes `value` as pretty JSON (with a final newline) to `path`, atomically.
fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), Failure> {
    let mut bytes = serde_json::to_vec_pretty(value).context("cannot encode JSON")?;
    bytes.push(b'\n');
    write_atomic(path, &bytes).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// The worker executable: `--worker-bin` (a standalone `fuzzy-irl-worker`,
/// checked to exist), or this executable's `worker` subcommand.
#[cfg_attr(not(feature = "iceoryx2"), allow(dead_code))]
fn worker_bin(given: Option<&PathBuf>) -> Result<WorkerExe, Failure> {
    match given {
        Some(bin) if bin.is_file() => Ok(WorkerExe::standalone(bin.clone())),
        Some(bin) => Err(usage_msg(format!(
            "--worker-bin: no worker executable at {} (leave the flag out to use `fuzzy-irl worker`, or build `fuzzy-irl-worker` with `cargo build --release --workspace`)",
            bin.display()
        ))),
        None => Ok(WorkerExe::this_exe().map_err(|e| anyhow::anyhow!(e))?),
    }
}

/// Refuses an output folder that is a file (exit 2, naming it); a folder
/// that does not exist yet is made later, by the command.
fn check_out_dir(flag: &str, dir: &Path) -> Result<(), Failure> {
    if dir.exists() && !dir.is_dir() {
        return Err(usage_msg(format!(
            "{flag} {}: is a file, expected a folder (made if missing)",
            dir.display()
        )));
    }
    Ok(())
}

/// [`check_out_dir`] for a command that writes into `--resume DIR` when
/// resuming and into `--out DIR` otherwise.
fn check_resume_or_out(resume: Option<&PathBuf>, out: &Path) -> Result<(), Failure> {
    match resume {
        Some(dir) => check_out_dir("--resume", dir),
        None => check_out_dir("--out", out),
    }
}

/// Parses `--conjunction`.
fn conjunction(s: &str) -> Result<Conjunction, Failure> {
    match s {
        "product" => Ok(Conjunction::Product),
        "min" => Ok(Conjunction::Min),
        other => Err(usage_msg(format!(
            "--conjunction: expected product or min, got `{other}`"
        ))),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_count_agrees_with_its_noun() {
        assert_eq!(super::count(1u64, "run"), "1 run");
        assert_eq!(super::count(0u64, "run"), "0 runs");
        assert_eq!(super::count(3u64, "wall ring"), "3 wall rings");
        assert_eq!(super::count(2u64, "pass"), "2 passes");
        assert_eq!(super::count(1u64, "pass"), "1 pass");
    }
}
