//! `fuzzy-irl-worker`: a worker process of the island model. It joins the
//! run named by `--run-id`, runs the islands the coordinator assigns it,
//! exchanges migrants with the other workers over iceoryx2 (or Zenoh:
//! `--transport zenoh`), and exits when the coordinator says stop or
//! disappears.

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use fuzzy_irl::transport::auth::{KEY_ENV, RunKey};
use fuzzy_irl::transport::iceoryx::{WorkerExit, join_and_run_worker, run_worker};
use fuzzy_irl::transport::messages::check_run_id;
use fuzzy_irl::transport::supervise::SECRET_ENV;
use fuzzy_irl::transport::zenoh::{ZenohEndpoint, check_config_file, check_endpoint};

/// A worker of a `fuzzy-irl learn --workers N` run.
#[derive(Debug, Parser)]
#[command(name = "fuzzy-irl-worker", version, about)]
struct Args {
    /// Run id of the coordinator to join (names the iceoryx2 services).
    #[arg(long, value_name = "ID")]
    run_id: String,
    /// This worker's index, 0 .. N−1, when started by the coordinator
    /// (with --workers). Without it the worker asks the coordinator
    /// (`fuzzy-irl coordinator`) to admit it.
    #[arg(long, value_name = "I", requires = "workers")]
    index: Option<u32>,
    /// Number of workers N of the run (with --index).
    #[arg(long, value_name = "N", requires = "index")]
    workers: Option<u32>,
    /// How long a worker started by hand waits to be admitted, s.
    #[arg(long, value_name = "S", default_value_t = 120.0)]
    join_timeout_s: f64,
    /// Exit when no coordinator has been seen for this long, s.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    orphan_timeout_s: f64,
    /// Threads for this worker's islands (default: one per core).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Print nothing but errors.
    #[arg(long)]
    quiet: bool,
    /// How to reach the coordinator: `iceoryx2` (shared memory, same
    /// host) or `zenoh` (TCP, with `--connect`).
    #[arg(long, value_enum, default_value_t = Transport::Iceoryx2)]
    transport: Transport,
    /// With `--transport zenoh`: the coordinator's endpoint, e.g.
    /// `tcp/10.0.0.1:7447`.
    #[arg(long, value_name = "ENDPOINT")]
    connect: Option<String>,
    /// With `--transport zenoh`: a Zenoh configuration file (Zenoh's own
    /// format); `--connect` is applied on top.
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<std::path::PathBuf>,
    /// With `--transport zenoh`: the run's key file, the coordinator's
    /// `--key-file` (default: the key in FUZZY_IRL_RUN_KEY, which a
    /// coordinator sets for the workers it starts).
    #[arg(long, value_name = "PATH")]
    key_file: Option<std::path::PathBuf>,
}

/// The worker transports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Transport {
    /// iceoryx2 shared memory: the coordinator on this host.
    Iceoryx2,
    /// Zenoh over TCP: the coordinator on this or another host.
    Zenoh,
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Err(e) = check_run_id(&args.run_id) {
        fuzzy_irl::say!("error: --run-id: {e}");
        return ExitCode::from(2);
    }
    if let (Some(index), Some(workers)) = (args.index, args.workers)
        && (workers == 0 || index >= workers)
    {
        fuzzy_irl::say!(
            "error: --index: expected 0 <= index < workers, got index {index} of {workers} workers"
        );
        return ExitCode::from(2);
    }
    if args.transport == Transport::Zenoh {
        match &args.connect {
            None if args.zenoh_config.is_none() => {
                fuzzy_irl::say!(
                    "error: --transport zenoh: expected --connect ENDPOINT (or --zenoh-config FILE)"
                );
                return ExitCode::from(2);
            }
            Some(e) => {
                if let Err(why) = check_endpoint(e) {
                    fuzzy_irl::say!("error: --connect {e}: {why}");
                    return ExitCode::from(2);
                }
            }
            None => {}
        }
        if let Some(path) = &args.zenoh_config
            && let Err(why) = check_config_file(path)
        {
            fuzzy_irl::say!("error: --zenoh-config {}: {why}", path.display());
            return ExitCode::from(2);
        }
    } else if args.connect.is_some() || args.zenoh_config.is_some() || args.key_file.is_some() {
        fuzzy_irl::say!(
            "error: --connect, --zenoh-config and --key-file go with --transport zenoh"
        );
        return ExitCode::from(2);
    }
    let key = if args.transport == Transport::Zenoh {
        let key = match (&args.key_file, std::env::var(KEY_ENV)) {
            (Some(path), _) => RunKey::load(path).map_err(|e| format!("--key-file: {e}")),
            (None, Ok(hex)) => RunKey::from_hex(&hex).map_err(|e| format!("{KEY_ENV}: {e}")),
            (None, Err(_)) => Err(format!(
                "--transport zenoh: expected --key-file PATH (the coordinator's) or {KEY_ENV}"
            )),
        };
        match key {
            Ok(k) => Some(k),
            Err(why) => {
                fuzzy_irl::say!("error: {why}");
                return ExitCode::from(2);
            }
        }
    } else {
        None
    };
    if !(args.join_timeout_s.is_finite() && args.join_timeout_s > 0.0) {
        fuzzy_irl::say!(
            "error: --join-timeout-s: expected a time > 0, got {}",
            args.join_timeout_s
        );
        return ExitCode::from(2);
    }
    if !(args.orphan_timeout_s.is_finite() && args.orphan_timeout_s > 0.0) {
        fuzzy_irl::say!(
            "error: --orphan-timeout-s: expected a time > 0, got {}",
            args.orphan_timeout_s
        );
        return ExitCode::from(2);
    }
    if let Some(n) = args.threads {
        if n == 0 {
            fuzzy_irl::say!("error: --threads: expected at least 1 thread, got 0");
            return ExitCode::from(2);
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            fuzzy_irl::say!("error: cannot start {n} threads: {e}");
            return ExitCode::from(1);
        }
    }
    let threads = rayon::current_num_threads();
    let secret = match std::env::var(SECRET_ENV) {
        Ok(v) => match v.parse::<u64>() {
            Ok(s) => s,
            Err(_) => {
                fuzzy_irl::say!("error: {SECRET_ENV}: expected an unsigned integer, got {v:?}");
                return ExitCode::from(2);
            }
        },
        Err(_) => 0,
    };
    let orphan = Duration::from_secs_f64(args.orphan_timeout_s);
    let who = args.index.map_or_else(
        || format!("(pid {})", std::process::id()),
        |i| i.to_string(),
    );
    if !args.quiet {
        match (args.index, args.workers) {
            (Some(i), Some(n)) => fuzzy_irl::say!(
                "fuzzy-irl-worker {i} of {n} joining run {} (pid {}, {threads} thread(s))",
                args.run_id,
                std::process::id()
            ),
            _ => fuzzy_irl::say!(
                "fuzzy-irl-worker asking to join run {} (pid {}, {threads} thread(s))",
                args.run_id,
                std::process::id()
            ),
        }
    }
    let join_timeout = Duration::from_secs_f64(args.join_timeout_s);
    let outcome = match args.transport {
        Transport::Iceoryx2 => match args.index {
            Some(index) => run_worker(&args.run_id, index, secret, orphan),
            None => join_and_run_worker(&args.run_id, join_timeout, orphan),
        },
        Transport::Zenoh => {
            use fuzzy_irl::transport::zenoh as z;
            let at = ZenohEndpoint {
                endpoint: args.connect.clone(),
                config_file: args.zenoh_config.clone(),
            };
            let Some(key) = &key else {
                return ExitCode::from(2);
            };
            match args.index {
                Some(index) => z::run_worker(&args.run_id, &at, key, index, secret, orphan),
                None => z::join_and_run_worker(&args.run_id, &at, key, join_timeout, orphan),
            }
        }
    };
    match outcome {
        Ok(exit) => {
            if !args.quiet {
                let why = match exit {
                    WorkerExit::Stopped => "stopped by the coordinator",
                    WorkerExit::CoordinatorGone => "the coordinator is gone",
                    WorkerExit::Dismissed => "dismissed by the coordinator",
                };
                fuzzy_irl::say!("fuzzy-irl-worker {who}: {why}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            fuzzy_irl::say!("fuzzy-irl-worker {who}: error: {e}");
            if args.transport == Transport::Zenoh
                && matches!(
                    e,
                    fuzzy_irl::transport::remote::RemoteError::NotAdmitted { .. }
                )
            {
                fuzzy_irl::say!(
                    "fuzzy-irl-worker {who}: the coordinator's endpoint answered, but no coordinator of this run admitted the worker: is --run-id the coordinator's, and --key-file its key (a coordinator drops every message sealed under another key)?"
                );
            }
            ExitCode::from(1)
        }
    }
}
