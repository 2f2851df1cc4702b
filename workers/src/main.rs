//! `fuzzy-irl-worker`: a worker process of the island model. It joins the
//! run named by `--run-id`, runs the islands the coordinator assigns it,
//! exchanges migrants with the other workers over iceoryx2, and exits when
//! the coordinator says stop or disappears.

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use fuzzy_irl::ipc::{SECRET_ENV, WorkerExit, check_run_id, run_worker};

/// A worker of a `fuzzy-irl learn --workers N` run.
#[derive(Debug, Parser)]
#[command(name = "fuzzy-irl-worker", version, about)]
struct Args {
    /// Run id of the coordinator to join (names the iceoryx2 services).
    #[arg(long, value_name = "ID")]
    run_id: String,
    /// This worker's index, 0 .. N−1.
    #[arg(long, value_name = "I")]
    index: u32,
    /// Number of workers N of the run.
    #[arg(long, value_name = "N")]
    workers: u32,
    /// Exit when no coordinator has been seen for this long, s.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    orphan_timeout_s: f64,
    /// Threads for this worker's islands (default: one per core).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Print nothing but errors.
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Err(e) = check_run_id(&args.run_id) {
        eprintln!("error: --run-id: {e}");
        return ExitCode::from(2);
    }
    if args.workers == 0 || args.index >= args.workers {
        eprintln!(
            "error: --index: expected 0 <= index < workers, got index {} of {} workers",
            args.index, args.workers
        );
        return ExitCode::from(2);
    }
    if !(args.orphan_timeout_s.is_finite() && args.orphan_timeout_s > 0.0) {
        eprintln!(
            "error: --orphan-timeout-s: expected a time > 0, got {}",
            args.orphan_timeout_s
        );
        return ExitCode::from(2);
    }
    if !args.quiet {
        eprintln!(
            "fuzzy-irl-worker {} of {} joining run {} (pid {})",
            args.index,
            args.workers,
            args.run_id,
            std::process::id()
        );
    }
    if let Some(n) = args.threads {
        if n == 0 {
            eprintln!("error: --threads: expected at least 1 thread, got 0");
            return ExitCode::from(2);
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("error: cannot start {n} threads: {e}");
            return ExitCode::from(1);
        }
    }
    let secret = match std::env::var(SECRET_ENV) {
        Ok(v) => match v.parse::<u64>() {
            Ok(s) => s,
            Err(_) => {
                eprintln!("error: {SECRET_ENV}: expected an unsigned integer, got {v:?}");
                return ExitCode::from(2);
            }
        },
        Err(_) => 0,
    };
    match run_worker(
        &args.run_id,
        args.index,
        args.workers,
        secret,
        Duration::from_secs_f64(args.orphan_timeout_s),
    ) {
        Ok(exit) => {
            if !args.quiet {
                let why = match exit {
                    WorkerExit::Stopped => "stopped by the coordinator",
                    WorkerExit::CoordinatorGone => "the coordinator is gone",
                };
                eprintln!("fuzzy-irl-worker {}: {why}", args.index);
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("fuzzy-irl-worker {}: error: {e}", args.index);
            ExitCode::from(1)
        }
    }
}
