//! The worker process's entry point: its flags ([`WorkerCli`]) and
//! [`run`], shared by `fuzzy-irl worker` and the standalone
//! `fuzzy-irl-worker` binary (`workers/`), so both are the same code. A
//! worker joins the run named by `--run-id`, runs the islands (or drives
//! the rule bases) the coordinator assigns it, exchanges migrants over
//! iceoryx2 (or Zenoh: `--transport zenoh`), and exits when the
//! coordinator says stop or disappears.

use crate::remote::worker::Skills;
use std::time::Duration;

#[cfg(feature = "zenoh")]
use crate::auth::{KEY_ENV, RunKey};
use crate::iceoryx::{WorkerExit, join_and_run_worker, run_worker};
use crate::messages::check_run_id;
use crate::supervise::SECRET_ENV;
#[cfg(feature = "zenoh")]
use crate::zenoh::{ZenohEndpoint, check_config_file, check_endpoint};

/// The exit codes a worker process ends with, for its `--help`.
pub const EXIT_CODES_HELP: &str = "Exit codes: 0 stopped by the coordinator (or the coordinator is gone), 1 a failure (e.g. no coordinator reachable within --join-timeout-s), 2 a usage error, or refused: reached the run's link but not admitted within --join-timeout-s (another --run-id or --key-file, or the run has its workers).";

/// The flags of a worker process (`fuzzy-irl worker`, `fuzzy-irl-worker`).
#[derive(Debug, Clone, clap::Args)]
pub struct WorkerCli {
    /// Run id of the coordinator to join (its `--run-id`: names the
    /// run's iceoryx2 services or Zenoh keys).
    #[arg(long, value_name = "ID")]
    pub run_id: String,
    /// This worker's index, 0 .. N−1, when started by the coordinator
    /// (with --workers). Without it the worker asks the coordinator
    /// (`fuzzy-irl coordinator`) to admit it.
    #[arg(long, value_name = "I", requires = "workers")]
    pub index: Option<u32>,
    /// Number of workers N of the run (with --index).
    #[arg(long, value_name = "N", requires = "index")]
    pub workers: Option<u32>,
    /// How long a worker started by hand waits to be admitted, s.
    #[arg(long, value_name = "S", default_value_t = 120.0)]
    pub join_timeout_s: f64,
    /// Exit when no coordinator has been seen for this long, s.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub orphan_timeout_s: f64,
    /// Threads for this worker's islands or rule bases [default: one per core].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Print only warnings and errors: no progress bar, summary, table or listing.
    #[arg(long)]
    pub quiet: bool,
    /// How to reach the coordinator: `iceoryx2` (shared memory, same
    /// host) or `zenoh` (TCP, with `--connect`).
    #[arg(long, value_enum, default_value_t = Transport::Iceoryx2)]
    pub transport: Transport,
    /// With `--transport zenoh`: the coordinator's endpoint, e.g.
    /// `tcp/10.0.0.1:7447`.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Option<String>,
    /// With `--transport zenoh`: a Zenoh configuration file (Zenoh's own
    /// JSON5 format; this build has the TCP link only); `--connect` is
    /// applied on top.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<std::path::PathBuf>,
    /// With `--transport zenoh`: the run's key file, the coordinator's
    /// `--key-file` [default: the key in FUZZY_IRL_RUN_KEY, which a
    /// coordinator sets for the workers it starts].
    #[arg(long, value_name = "PATH")]
    pub key_file: Option<std::path::PathBuf>,
    /// The message protocol of the coordinator that started this worker
    /// (it passes its own): another than this worker's ends it at once
    /// (exit 2), as an older worker ends on the unknown flag.
    #[arg(long, value_name = "N", hide = true)]
    pub protocol: Option<u32>,
}

/// The worker transports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Transport {
    /// iceoryx2 shared memory: the coordinator on this host.
    Iceoryx2,
    /// Zenoh over TCP: the coordinator on this or another host.
    Zenoh,
}

/// Runs a worker process with `args`, able to do the work of
/// `skills` (`fuzzy_irl::jobs::SKILLS` for the library's), until the
/// coordinator stops it or is gone; returns the process exit code (0
/// done, 1 a failure, 2 a usage error, said on stderr).
pub fn run(args: WorkerCli, skills: Skills) -> u8 {
    let (key, secret) = match checked(&args) {
        Ok(ready) => ready,
        Err(code) => return code,
    };
    let threads = rayon::current_num_threads();
    let who = args.index.map_or_else(
        || format!("(pid {})", std::process::id()),
        |i| i.to_string(),
    );
    if !args.quiet {
        greet(&args, threads);
    }
    let Some(outcome) = serve_run(&args, key.as_ref(), secret, skills) else {
        return 2;
    };
    let dropped = crate::remote::dropped_in_all();
    if dropped > 0 {
        crate::say!("fuzzy-irl-worker {who}: dropped {dropped} bad message(s) in all");
    }
    ended(&args, &who, outcome)
}

/// The run's key (over Zenoh) and secret once every flag is checked and
/// the thread pool started; else the exit code, the error said.
fn checked(args: &WorkerCli) -> Result<(Option<Key>, u64), u8> {
    let usage = |why: String| {
        crate::say!("error: {why}");
        2
    };
    check_run_id(&args.run_id).map_err(|e| usage(format!("--run-id: {e}")))?;
    if let (Some(index), Some(workers)) = (args.index, args.workers)
        && (workers == 0 || index >= workers)
    {
        return Err(usage(format!(
            "--index: expected 0 <= index < workers, got index {index} of {workers} workers"
        )));
    }
    let ours = crate::messages::PROTOCOL;
    if let Some(theirs) = args.protocol
        && theirs != ours
    {
        return Err(usage(format!(
            "--protocol: this worker speaks protocol {ours}, the coordinator that started it {theirs}: start workers of the same build (--worker-bin)"
        )));
    }
    for (flag, s) in [
        ("--join-timeout-s", args.join_timeout_s),
        ("--orphan-timeout-s", args.orphan_timeout_s),
    ] {
        if !(s.is_finite() && s > 0.0) {
            return Err(usage(format!("{flag}: expected a time > 0, got {s}")));
        }
    }
    let key = zenoh_key(args).map_err(usage)?;
    if let Some(n) = args.threads {
        if n == 0 {
            return Err(usage("--threads: expected at least 1 thread, got 0".into()));
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            crate::say!("error: cannot start {n} threads: {e}");
            return Err(1);
        }
    }
    let secret = match std::env::var(SECRET_ENV) {
        Ok(v) => v.parse::<u64>().map_err(|_| {
            usage(format!(
                "{SECRET_ENV}: expected an unsigned integer, got {v:?}"
            ))
        })?,
        Err(_) => 0,
    };
    Ok((key, secret))
}

/// The worker's first line: who it is, which run, how many threads.
fn greet(args: &WorkerCli, threads: usize) {
    let threads_said = match threads {
        1 => "1 thread".to_string(),
        n => format!("{n} threads"),
    };
    match (args.index, args.workers) {
        (Some(i), Some(n)) => crate::say!(
            "fuzzy-irl-worker {i} of {n} joining run {} (pid {}, {threads_said})",
            args.run_id,
            std::process::id()
        ),
        // Started by hand, a worker cannot know how many others share
        // its host: it takes every core unless told.
        _ if args.threads.is_none() && threads > 1 => crate::say!(
            "fuzzy-irl-worker asking to join run {} (pid {}, {threads_said}: every core of this host; give each worker --threads N, cores / workers, when several share it)",
            args.run_id,
            std::process::id()
        ),
        _ => crate::say!(
            "fuzzy-irl-worker asking to join run {} (pid {}, {threads_said})",
            args.run_id,
            std::process::id()
        ),
    }
}

/// Joins the run over its transport and serves it to the end; `None`
/// when the transport cannot be used (a Zenoh run without its key, a
/// build without Zenoh: said when the flags were checked).
fn serve_run(
    args: &WorkerCli,
    key: Option<&Key>,
    secret: u64,
    skills: Skills,
) -> Option<Result<WorkerExit, crate::remote::RemoteError>> {
    let orphan = Duration::from_secs_f64(args.orphan_timeout_s);
    let join_timeout = Duration::from_secs_f64(args.join_timeout_s);
    match args.transport {
        Transport::Iceoryx2 => Some(match args.index {
            Some(index) => run_worker(&args.run_id, index, secret, orphan, skills),
            None => join_and_run_worker(&args.run_id, join_timeout, orphan, skills),
        }),
        #[cfg(not(feature = "zenoh"))]
        Transport::Zenoh => {
            let _ = (key, join_timeout, skills);
            None
        }
        #[cfg(feature = "zenoh")]
        Transport::Zenoh => {
            use crate::zenoh as z;
            let at = ZenohEndpoint {
                endpoint: args.connect.clone(),
                config_file: args.zenoh_config.clone(),
            };
            let key = key?;
            Some(match args.index {
                Some(index) => z::run_worker(&args.run_id, &at, key, index, secret, orphan, skills),
                None => {
                    z::join_and_run_worker(&args.run_id, &at, key, join_timeout, orphan, skills)
                }
            })
        }
    }
}

/// Says how the worker `who` ended, and its exit code.
fn ended(
    args: &WorkerCli,
    who: &str,
    outcome: Result<WorkerExit, crate::remote::RemoteError>,
) -> u8 {
    match outcome {
        Ok(exit) => {
            if !args.quiet {
                let why = match exit {
                    WorkerExit::Stopped => "stopped by the coordinator",
                    WorkerExit::CoordinatorGone => "the coordinator is gone",
                    WorkerExit::Dismissed => "dismissed by the coordinator",
                };
                crate::say!("fuzzy-irl-worker {who}: {why}");
            }
            0
        }
        Err(e) => {
            crate::say!("fuzzy-irl-worker {who}: error: {e}");
            let refused = matches!(e, crate::remote::RemoteError::NotAdmitted { .. });
            if refused && args.transport == Transport::Zenoh {
                crate::say!(
                    "fuzzy-irl-worker {who}: the coordinator's endpoint answered, but no coordinator of this run admitted the worker: is --run-id the coordinator's, and --key-file its key (a coordinator drops every message sealed under another key)?"
                );
            }
            // Refused is the worker's configuration (another run or key):
            // a usage error, as the other commands' bad input.
            if refused { 2 } else { 1 }
        }
    }
}

/// A Zenoh run's key (nothing in a build without Zenoh).
#[cfg(feature = "zenoh")]
type Key = RunKey;
/// A Zenoh run's key (nothing in a build without Zenoh).
#[cfg(not(feature = "zenoh"))]
type Key = ();

/// The checked Zenoh flags of `args` and the run's key (`None` over
/// iceoryx2), or the usage error to say.
#[cfg(feature = "zenoh")]
fn zenoh_key(args: &WorkerCli) -> Result<Option<Key>, String> {
    if args.transport != Transport::Zenoh {
        if args.connect.is_some() || args.zenoh_config.is_some() || args.key_file.is_some() {
            return Err(
                "--connect, --zenoh-config and --key-file go with --transport zenoh".into(),
            );
        }
        return Ok(None);
    }
    match &args.connect {
        None if args.zenoh_config.is_none() => {
            return Err(
                "--transport zenoh: expected --connect ENDPOINT (or --zenoh-config FILE)".into(),
            );
        }
        Some(e) => check_endpoint(e).map_err(|why| format!("--connect {e}: {why}"))?,
        None => {}
    }
    if let Some(path) = &args.zenoh_config {
        check_config_file(path)
            .map_err(|why| format!("--zenoh-config {}: {why}", path.display()))?;
    }
    match (&args.key_file, std::env::var(KEY_ENV)) {
        (Some(path), _) => RunKey::load(path).map_err(|e| format!("--key-file: {e}")),
        (None, Ok(hex)) => RunKey::from_hex(&hex).map_err(|e| format!("{KEY_ENV}: {e}")),
        (None, Err(_)) => Err(format!(
            "--transport zenoh: expected --key-file PATH (the coordinator's) or {KEY_ENV}"
        )),
    }
    .map(Some)
}

/// Without Zenoh, only iceoryx2 workers run.
#[cfg(not(feature = "zenoh"))]
fn zenoh_key(args: &WorkerCli) -> Result<Option<Key>, String> {
    if args.transport == Transport::Zenoh {
        return Err("--transport zenoh: this build has no Zenoh (cargo feature `zenoh`)".into());
    }
    if args.connect.is_some() || args.zenoh_config.is_some() || args.key_file.is_some() {
        return Err("--connect, --zenoh-config and --key-file go with --transport zenoh".into());
    }
    Ok(None)
}
