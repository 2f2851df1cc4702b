//! The worker-process flags of `learn`, `refine` and `coordinator`
//! (`WorkerArgs`), and their check before anything is written
//! (`WorkerFlags::check`).

use std::path::PathBuf;

use super::{Failure, usage_msg};

/// Default of `--connect-timeout-s` for the workers a run starts, s.
#[cfg(feature = "iceoryx2")]
const CONNECT_TIMEOUT_S: f64 = 30.0;
/// Default of `--connect-timeout-s` of `coordinator`: people start its
/// workers by hand, so they get time.
#[cfg(feature = "iceoryx2")]
const MANUAL_CONNECT_TIMEOUT_S: f64 = 600.0;

/// The worker-process flags of `learn`, `coordinator` and `refine`.
#[derive(Debug, Clone, clap::Args)]
pub struct WorkerArgs {
    /// Worker processes on this host (`fuzzy-irl worker`, over the
    /// `--transport`): they run the islands of `learn` (island k on
    /// worker k mod N: give at least N islands), drive the rule bases of
    /// `refine`, or learn and drive whole points of `study`, one each at
    /// a time; 0 does everything in this process. The result does not
    /// depend on it.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub workers: u32,
    /// A standalone worker executable to start instead (`fuzzy-irl-worker`
    /// of the `workers/` crate) [default: this executable's `worker`
    /// subcommand].
    #[arg(long, value_name = "PATH")]
    pub worker_bin: Option<PathBuf>,
    /// Run id naming the run's iceoryx2 services or Zenoh keys; workers
    /// join with the same `--run-id` [default: made from the process id
    /// and the time].
    #[arg(long, value_name = "ID")]
    pub run_id: Option<String>,
    /// How long to wait for the workers to connect, s [default: 30 for the
    /// workers a run starts, 600 for `coordinator`].
    #[arg(long, value_name = "S")]
    pub connect_timeout_s: Option<f64>,
    /// How the workers are reached: `iceoryx2` (shared memory, this host
    /// only) or `zenoh` (TCP: workers over loopback, or on other hosts,
    /// see `--listen`).
    #[arg(long, value_enum, default_value_t = TransportKind::Iceoryx2)]
    pub transport: TransportKind,
    /// With `--transport zenoh`: the endpoint the coordinator listens on,
    /// e.g. `tcp/0.0.0.0:7447` for workers on other hosts [default:
    /// tcp/127.0.0.1:0, loopback, any free port].
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Option<String>,
    /// With `--transport zenoh`: a Zenoh configuration file (Zenoh's own
    /// JSON5 format: endpoints, lease, buffers; this build has the TCP link
    /// only); `--listen` is applied on top.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// With `--transport zenoh`: the run's key file (64 hex digits; a fresh
    /// random key is written there, mode 0600, if it does not exist). Every
    /// message is sealed with HMAC-SHA256 under it; give the workers the
    /// same file. Required by `coordinator`; without it `learn` and
    /// `refine` make a key and hand it to the workers they start.
    #[arg(long, value_name = "PATH")]
    pub key_file: Option<PathBuf>,
    /// Set by `fuzzy-irl coordinator`: wait for workers started by hand.
    #[arg(skip)]
    pub manual: bool,
}

impl WorkerArgs {
    /// `--connect-timeout-s`, or its default for this kind of run.
    #[cfg(feature = "iceoryx2")]
    pub fn connect_timeout_s(&self) -> f64 {
        self.connect_timeout_s.unwrap_or(if self.manual {
            MANUAL_CONNECT_TIMEOUT_S
        } else {
            CONNECT_TIMEOUT_S
        })
    }
}

/// The worker transports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TransportKind {
    /// iceoryx2 shared memory: workers on this host.
    Iceoryx2,
    /// Zenoh over TCP: workers on this or other hosts.
    Zenoh,
}

impl Default for WorkerArgs {
    fn default() -> Self {
        Self {
            workers: 0,
            worker_bin: None,
            run_id: None,
            connect_timeout_s: None,
            transport: TransportKind::Iceoryx2,
            listen: None,
            zenoh_config: None,
            key_file: None,
            manual: false,
        }
    }
}

/// The checked process flags of a run with workers.
#[derive(Debug)]
#[cfg_attr(not(feature = "iceoryx2"), allow(dead_code))]
pub(super) struct WorkerFlags {
    /// The run id (given, or made).
    pub(super) run_id: String,
    /// The worker executable (empty for `coordinator`, which starts none).
    pub(super) worker_bin: fuzzy_irl::transport::supervise::WorkerExe,
    /// The flags, as given.
    pub(super) args: WorkerArgs,
}

impl WorkerFlags {
    /// Checks `--run-id`, `--worker-bin`, `--workers` and
    /// `--connect-timeout-s` before anything is written; `None` without
    /// workers.
    pub(super) fn check(args: &WorkerArgs) -> Result<Option<Self>, Failure> {
        if args.workers == 0 {
            return Ok(None);
        }
        #[cfg(not(feature = "iceoryx2"))]
        {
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
                fuzzy_irl::transport::supervise::WorkerExe::default()
            } else {
                super::worker_bin(args.worker_bin.as_ref())?
            };
            let connect_timeout_s = args.connect_timeout_s();
            if !(connect_timeout_s.is_finite() && connect_timeout_s > 0.0) {
                return Err(usage_msg(format!(
                    "--connect-timeout-s: expected a time > 0, got {}",
                    connect_timeout_s
                )));
            }
            check_zenoh_flags(args)?;
            Ok(Some(Self {
                run_id,
                worker_bin,
                args: args.clone(),
            }))
        }
    }
}

/// Checks `--listen` and `--zenoh-config`: Zenoh's only, and parseable.
#[cfg(feature = "iceoryx2")]
fn check_zenoh_flags(args: &WorkerArgs) -> Result<(), Failure> {
    if args.transport != TransportKind::Zenoh {
        for (flag, given) in [
            ("--listen", args.listen.is_some()),
            ("--zenoh-config", args.zenoh_config.is_some()),
            ("--key-file", args.key_file.is_some()),
        ] {
            if given {
                return Err(usage_msg(format!("{flag}: only with --transport zenoh")));
            }
        }
        return Ok(());
    }
    #[cfg(not(feature = "zenoh"))]
    {
        Err(usage_msg(
            "--transport zenoh: this fuzzy-irl was built without it (cargo feature `zenoh`)".into(),
        ))
    }
    #[cfg(feature = "zenoh")]
    {
        use fuzzy_irl::transport::zenoh::{
            check_config_file, check_listen_endpoint, file_listen_endpoint,
        };
        if let Some(e) = &args.listen {
            check_listen_endpoint(e).map_err(|why| usage_msg(format!("--listen {e}: {why}")))?;
        }
        if let Some(path) = &args.zenoh_config {
            check_config_file(path)
                .map_err(|why| usage_msg(format!("--zenoh-config {}: {why}", path.display())))?;
            if args.listen.is_none()
                && let Some(e) = file_listen_endpoint(path)
                    .map_err(|why| usage_msg(format!("--zenoh-config: {why}")))?
            {
                check_listen_endpoint(&e).map_err(|why| {
                    usage_msg(format!(
                        "--zenoh-config {}: listen endpoint {e}: {why}",
                        path.display()
                    ))
                })?;
            }
        }
        if args.manual && args.key_file.is_none() {
            return Err(usage_msg(
                "--transport zenoh: expected --key-file PATH (the run's key, made there if missing; give the workers the same file)".into(),
            ));
        }
        if let Some(path) = &args.key_file {
            if path.exists() {
                fuzzy_irl::transport::auth::RunKey::load(path)
                    .map_err(|e| usage_msg(format!("--key-file: {e}")))?;
            } else {
                // The key is made there when the run opens: its folder
                // must be there now.
                let dir = match path.parent() {
                    Some(d) if !d.as_os_str().is_empty() => d,
                    _ => std::path::Path::new("."),
                };
                if !dir.is_dir() {
                    return Err(usage_msg(format!(
                        "--key-file {}: no folder {} to make the key in",
                        path.display(),
                        dir.display()
                    )));
                }
            }
        }
        Ok(())
    }
}

/// Threads of each of `workers` workers: `threads`, or the cores shared
/// out between them.
pub(super) fn worker_threads(threads: Option<usize>, workers: u32) -> usize {
    threads.unwrap_or_else(|| {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        (cores / workers.max(1) as usize).max(1)
    })
}

#[cfg(all(test, feature = "iceoryx2"))]
mod tests {
    use super::WorkerArgs;

    /// `coordinator --connect-timeout-s 30` means 30 s, not its 600 s
    /// default (the default was once recognised by its value).
    #[test]
    fn an_explicit_connect_timeout_is_kept_for_coordinator_too() {
        let mut a = WorkerArgs::default();
        assert_eq!(a.connect_timeout_s(), 30.0);
        a.manual = true;
        assert_eq!(a.connect_timeout_s(), 600.0);
        a.connect_timeout_s = Some(30.0);
        assert_eq!(a.connect_timeout_s(), 30.0);
    }
}
