//! Learning with worker processes: `learn --workers N` starts them,
//! `coordinator` waits for workers started by hand. The worker processes
//! talk over the iceoryx2 transport (cargo feature `iceoryx2`); when every
//! worker is gone the run goes on in this process, with the same result.

use std::path::PathBuf;

use super::learn::{LearnArgs, LearnSetup};
use super::{Failure, usage_msg};

/// Default of `--connect-timeout-s`, s.
const CONNECT_TIMEOUT_S: f64 = 30.0;
/// `--connect-timeout-s` of `coordinator` when left at its default:
/// people start workers by hand, so they get time.
const MANUAL_CONNECT_TIMEOUT_S: f64 = 600.0;

/// Runs `fuzzy-irl coordinator`.
pub fn run(mut args: LearnArgs) -> Result<(), Failure> {
    args.manual = true;
    if args.run_id.is_none() || args.workers == 0 {
        return Err(usage_msg(
            "coordinator: expected --run-id ID and --workers N (N >= 1)".into(),
        ));
    }
    if args.connect_timeout_s == CONNECT_TIMEOUT_S {
        args.connect_timeout_s = MANUAL_CONNECT_TIMEOUT_S;
    }
    super::learn::run(args)
}

/// The checked process flags of a run with workers.
#[derive(Debug)]
#[cfg_attr(not(feature = "iceoryx2"), allow(dead_code))]
pub(super) struct WorkerFlags {
    run_id: String,
    worker_bin: PathBuf,
}

impl WorkerFlags {
    /// Checks `--run-id`, `--worker-bin`, `--workers` and
    /// `--connect-timeout-s` before anything is written.
    pub(super) fn check(args: &LearnArgs) -> Result<Self, Failure> {
        #[cfg(not(feature = "iceoryx2"))]
        {
            let _ = args;
            Err(usage_msg(
                "--workers: this fuzzy-irl was built without a worker transport (cargo feature `iceoryx2`)".into(),
            ))
        }
        #[cfg(feature = "iceoryx2")]
        {
            use fuzzy_irl::transport::iceoryx::MAX_WORKERS;
            use fuzzy_irl::transport::messages::check_run_id;
            use fuzzy_irl::transport::supervise::new_run_id;
            let run_id = match &args.run_id {
                Some(id) => {
                    check_run_id(id).map_err(|e| usage_msg(format!("--run-id: {e}")))?;
                    id.clone()
                }
                None => new_run_id(),
            };
            if args.workers > MAX_WORKERS {
                return Err(usage_msg(format!(
                    "--workers: expected at most {MAX_WORKERS} workers, got {}",
                    args.workers
                )));
            }
            let worker_bin = if args.manual {
                args.worker_bin.clone().unwrap_or_default()
            } else {
                super::worker_bin(args.worker_bin.as_ref())?
            };
            if !(args.connect_timeout_s.is_finite() && args.connect_timeout_s > 0.0) {
                return Err(usage_msg(format!(
                    "--connect-timeout-s: expected a time > 0, got {}",
                    args.connect_timeout_s
                )));
            }
            Ok(Self { run_id, worker_bin })
        }
    }
}

/// Runs the learning rounds on worker processes.
#[cfg(not(feature = "iceoryx2"))]
pub(super) fn with_workers(_run: LearnSetup<'_>, _flags: WorkerFlags) -> Result<(), Failure> {
    Err(usage_msg(
        "--workers: this fuzzy-irl was built without a worker transport".into(),
    ))
}

/// Runs the learning rounds on worker processes over iceoryx2: opens the
/// services, starts (or admits) the workers, has them build their tables,
/// and drives the rounds with a fallback to this process.
#[cfg(feature = "iceoryx2")]
pub(super) fn with_workers(run: LearnSetup<'_>, flags: WorkerFlags) -> Result<(), Failure> {
    use std::time::Duration;

    use anyhow::Context;
    use fuzzy_irl::InProcess;
    use fuzzy_irl::transport::Fallback;
    use fuzzy_irl::transport::iceoryx::IceoryxTransport;
    use fuzzy_irl::transport::supervise::{WorkerProcesses, run_secret};

    let args = run.args;
    let WorkerFlags { run_id, worker_bin } = flags;
    let secret = run_secret(&run_id);
    let mut transport = IceoryxTransport::open(
        &run_id,
        args.workers,
        run.config.clone(),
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
    let mut workers = if args.manual {
        eprintln!(
            "coordinator: run {run_id} waiting for {} worker(s): start each with `fuzzy-irl-worker --run-id {run_id}`",
            args.workers
        );
        transport
            .admit_workers(Duration::from_secs_f64(args.connect_timeout_s))
            .context("the workers did not join")?;
        WorkerProcesses::none()
    } else {
        start_workers(args, &run_id, &worker_bin, secret, &mut transport)?
    };
    transport
        .prepare_workers(Duration::from_secs(600))
        .context("the workers could not get ready")?;
    let quiet = args.quiet;
    let transport = Fallback::new(
        transport,
        InProcess::new(run.eval, run.config),
        move |why: &str| {
            if !quiet {
                eprintln!("coordinator: {why}; the islands now run in the coordinator");
            }
        },
    );
    let result = super::learn::drive(run, transport);
    workers.finish();
    result
}

/// Starts the `--workers` worker processes of `run_id` and waits until
/// they all listen.
#[cfg(feature = "iceoryx2")]
fn start_workers(
    args: &LearnArgs,
    run_id: &str,
    worker_bin: &std::path::Path,
    secret: u64,
    transport: &mut fuzzy_irl::transport::iceoryx::IceoryxTransport,
) -> Result<fuzzy_irl::transport::supervise::WorkerProcesses, Failure> {
    use fuzzy_irl::transport::supervise::{WorkerLaunch, WorkerProcesses};

    if !args.quiet {
        eprintln!(
            "coordinator: run {run_id}, starting {} worker(s) from {}",
            args.workers,
            worker_bin.display()
        );
    }
    // Share the cores between the workers unless told otherwise.
    let threads = args.threads.unwrap_or_else(|| {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        (cores / args.workers as usize).max(1)
    });
    let launch = WorkerLaunch {
        bin: worker_bin,
        run_id,
        workers: args.workers,
        threads,
        quiet: args.quiet,
        secret,
    };
    let mut started = WorkerProcesses::start(&launch, |i, pid| {
        if !args.quiet {
            eprintln!("coordinator: worker {i} is pid {pid}");
        }
    })
    .map_err(|e| anyhow::anyhow!(e))?;
    transport.set_worker_pids(started.pids());
    started
        .wait_connected(|| transport.connected_workers(), args.connect_timeout_s)
        .map_err(|e| anyhow::anyhow!(e))?;
    Ok(started)
}
