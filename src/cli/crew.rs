//! The worker processes of a run, for both GA stages: the run's
//! transport opened and its workers started or awaited (`Crew`), the
//! score-tables file they share on this host (`TablesFile`), and the
//! generic code run on whichever backend was opened (`on_transport!`).
//! The worker processes talk over iceoryx2 (cargo feature `iceoryx2`) or
//! Zenoh (`zenoh`).

use super::procs::WorkerFlags;
#[cfg(feature = "iceoryx2")]
use super::procs::{TransportKind, worker_threads};
use super::{Failure, usage_msg};

/// Without a worker transport there is nothing to share the tables with.
#[cfg(not(feature = "iceoryx2"))]
pub(super) struct TablesFile;

/// Without a worker transport no worker starts.
#[cfg(not(feature = "iceoryx2"))]
pub(super) struct Launched;

#[cfg(not(feature = "iceoryx2"))]
impl Launched {
    /// Never called: no worker starts ([`launch`] refuses).
    pub(super) fn measure(
        &mut self,
        _flags: &WorkerFlags,
        _config: &fuzzy_irl::Config,
        _maps: &[fuzzy_irl::sim::Environment],
        _cache_dir: Option<&std::path::Path>,
        _quiet: bool,
    ) -> Result<fuzzy_irl::survey::MeasuredTable, Failure> {
        Err(usage_msg(
            "--workers: this fuzzy-irl was built without a worker transport".into(),
        ))
    }

    /// Never called: no worker starts.
    pub(super) fn set_workload(&mut self, _workload: fuzzy_irl::transport::messages::Workload) {}
}

/// Starts the workers of a learning run: not without a worker transport.
#[cfg(not(feature = "iceoryx2"))]
pub(super) fn launch(
    _flags: &WorkerFlags,
    _workload: fuzzy_irl::transport::messages::Workload,
    _threads: Option<usize>,
    _quiet: bool,
) -> Result<Launched, Failure> {
    Err(usage_msg(
        "--workers: this fuzzy-irl was built without a worker transport".into(),
    ))
}

/// Opens the transport of a learning run and starts its workers, which
/// then start while this process builds its score tables
/// ([`Crew::launch`]).
#[cfg(feature = "iceoryx2")]
pub(super) fn launch(
    flags: &WorkerFlags,
    workload: fuzzy_irl::transport::messages::Workload,
    threads: Option<usize>,
    quiet: bool,
) -> Result<Launched, Failure> {
    Crew::launch(flags, workload, threads, quiet)
}

/// Ends the workers of a run that is over
/// ([`fuzzy_irl::transport::supervise::WorkerProcesses::finish`]), says
/// how each one that did not exit cleanly ended (killed by a fault or a
/// test, crashed, or killed after the stop: whatever `quiet` says), and
/// clears the iceoryx2 nodes of those it had to kill. Then, if this
/// process dropped bad messages, how many.
#[cfg(feature = "iceoryx2")]
pub(super) fn finish_workers(workers: &mut fuzzy_irl::transport::supervise::WorkerProcesses) {
    let ends = workers.finish();
    for end in ends.iter().filter(|e| !e.clean()) {
        fuzzy_irl::say!("coordinator: {end}");
    }
    if ends.iter().any(|e| e.killed) {
        let _ = fuzzy_irl::transport::iceoryx::clean_dead_nodes();
    }
    let dropped = fuzzy_irl::transport::remote::dropped_in_all();
    if dropped > 0 {
        fuzzy_irl::say!("coordinator: dropped {dropped} bad message(s) in all");
    }
}

/// Builds the run's score tables. With workers (`flags`), in the run's
/// tables file, for the workers on this host to map
/// (`Evaluator::build_into_file`: built in place, so the host holds them
/// once and nothing is copied), with the file's guard; if the file cannot
/// be made, says so and builds them in memory (each worker then builds its
/// own). Without workers, in memory. A bad configuration is the build's
/// error.
pub(super) fn build_tables(
    problem: std::sync::Arc<dyn fuzzy_irl::problem::Problem + Send + Sync>,
    config: &fuzzy_irl::Config,
    evaluator: fuzzy_irl::EvaluatorKind,
    digest: u64,
    flags: Option<&WorkerFlags>,
    quiet: bool,
) -> Result<(fuzzy_irl::Evaluator, Option<TablesFile>), fuzzy_irl::fitness::FitnessError> {
    #[cfg(feature = "iceoryx2")]
    if let Some(flags) = flags {
        use fuzzy_irl::fitness::FitnessError;
        let path = TablesFile::path(&flags.run_id);
        match fuzzy_irl::Evaluator::build_into_file(
            problem.clone(),
            config.delta,
            evaluator,
            &path,
            digest,
        ) {
            Ok(eval) => return Ok((eval, Some(TablesFile { path }))),
            Err(FitnessError::TablesFile { why, .. }) => {
                if !quiet {
                    fuzzy_irl::say!(
                        "coordinator: cannot build the score tables in {} ({why}); each worker builds its own",
                        path.display()
                    );
                }
            }
            Err(e) => return Err(e),
        }
    }
    #[cfg(not(feature = "iceoryx2"))]
    let _ = (digest, flags, quiet);
    Ok((
        fuzzy_irl::Evaluator::build_shared(problem, config.delta, evaluator)?,
        None,
    ))
}

/// The run's key: `--key-file`'s (made there, and said, when missing),
/// or a fresh one for the workers this run starts.
#[cfg(feature = "zenoh")]
fn run_key(args: &super::procs::WorkerArgs) -> Result<fuzzy_irl::transport::auth::RunKey, Failure> {
    use fuzzy_irl::transport::auth::RunKey;
    Ok(match &args.key_file {
        Some(path) => {
            let (key, created) =
                RunKey::load_or_create(path).map_err(|e| usage_msg(format!("--key-file: {e}")))?;
            if created {
                fuzzy_irl::say!(
                    "coordinator: wrote a new run key to {} (give the workers this file)",
                    path.display()
                );
            }
            key
        }
        None => RunKey::generate().map_err(|e| anyhow::anyhow!(e))?,
    })
}

/// The workers' workload of a learning run.
pub(super) fn learn_workload(
    config: &fuzzy_irl::Config,
    evaluator: fuzzy_irl::EvaluatorKind,
    measured: Option<&fuzzy_irl::survey::MeasuredTable>,
) -> Result<fuzzy_irl::transport::messages::Workload, Failure> {
    fuzzy_irl::irl::remote::learn_workload(config, evaluator, measured)
        .map_err(|e| anyhow::anyhow!("cannot encode the learning workload: {e}").into())
}

/// The run's score-tables file (`Evaluator::write_tables_file`), in
/// `/dev/shm` when there is one (else the temporary directory), named
/// `fuzzy-irl-<run>.<coordinator pid>.tables`, removed when dropped: once
/// the workers are ready, so it exists only while they start. One left by
/// a coordinator killed in those moments is removed by the next
/// coordinator on the host (its pid no longer runs).
#[cfg(feature = "iceoryx2")]
pub(super) struct TablesFile {
    /// Where the file is.
    pub(super) path: std::path::PathBuf,
}

#[cfg(feature = "iceoryx2")]
impl TablesFile {
    /// The run's tables file: `fuzzy-irl-<run>.<pid>.tables` in
    /// `/dev/shm` when there is one (else the temporary directory), once
    /// the files left there by coordinators that no longer run are gone.
    fn path(run_id: &str) -> std::path::PathBuf {
        let shm = std::path::Path::new("/dev/shm");
        let dir = if shm.is_dir() {
            shm.to_path_buf()
        } else {
            std::env::temp_dir()
        };
        remove_tables_of_dead_coordinators(&dir);
        dir.join(format!("fuzzy-irl-{run_id}.{}.tables", std::process::id()))
    }
}

/// Removes the tables files in `dir` whose coordinator (the pid in the
/// name) no longer runs on this host, whole or half-built (`.tmp`).
#[cfg(feature = "iceoryx2")]
fn remove_tables_of_dead_coordinators(dir: &std::path::Path) {
    fuzzy_irl::files::remove_files_of_dead_processes(dir, tables_file_pid);
}

/// The coordinator pid in the name of a tables file
/// (`fuzzy-irl-<run>.<pid>.tables`, or that `.tmp` while it is built).
#[cfg(feature = "iceoryx2")]
fn tables_file_pid(name: &str) -> Option<u32> {
    name.strip_prefix("fuzzy-irl-")
        .and_then(|n| n.strip_suffix(".tmp").unwrap_or(n).strip_suffix(".tables"))
        .and_then(|n| n.rsplit_once('.'))
        .and_then(|(_, pid)| pid.parse().ok())
}

#[cfg(feature = "iceoryx2")]
impl Drop for TablesFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The coordinator's score tables as the workers' prepare offers them: the
/// file on this host, and (computed only for a transport that may reach
/// other hosts) their bytes, if small enough to send.
#[cfg(feature = "iceoryx2")]
pub(super) struct OfferedTables<'a> {
    /// The tables file (`TablesFile`), for workers on this host.
    pub(super) file: Option<String>,
    /// The tables' bytes (`Evaluator::tables_bytes`), for the others.
    pub(super) bytes: &'a dyn Fn() -> Option<Vec<u8>>,
}

#[cfg(feature = "iceoryx2")]
impl OfferedTables<'_> {
    /// No tables: a refinement's workers need none.
    pub(super) fn none() -> OfferedTables<'static> {
        OfferedTables {
            file: None,
            bytes: &|| None,
        }
    }
}

/// The workers of a run, ready for its workload.
#[cfg(feature = "iceoryx2")]
pub(super) struct Crew;

/// A run's worker transport, opened, its workers ready.
#[cfg(feature = "iceoryx2")]
pub(super) enum Opened {
    /// Over iceoryx2.
    Iceoryx(Box<fuzzy_irl::transport::iceoryx::IceoryxTransport>),
    /// Over Zenoh.
    #[cfg(feature = "zenoh")]
    Zenoh(Box<fuzzy_irl::transport::zenoh::ZenohTransport>),
}

/// Evaluates `$body` with `$t` bound to the transport inside `$opened`
/// (each backend is its own type; the code on top is generic).
#[cfg(feature = "iceoryx2")]
macro_rules! on_transport {
    ($opened:expr, $t:ident => $body:expr) => {
        match $opened {
            crate::cli::crew::Opened::Iceoryx($t) => {
                let $t = *$t;
                $body
            }
            #[cfg(feature = "zenoh")]
            crate::cli::crew::Opened::Zenoh($t) => {
                let $t = *$t;
                $body
            }
        }
    };
}
#[cfg(feature = "iceoryx2")]
pub(super) use on_transport;

/// Where a worker started by hand connects to a coordinator listening on
/// `listen`: the same endpoint, with a wildcard host (`0.0.0.0`, `[::]`)
/// shown as `HOST` (this machine's address as the workers reach it).
#[cfg(feature = "zenoh")]
fn manual_connect_hint(listen: &str) -> String {
    listen
        .replacen("tcp/0.0.0.0:", "tcp/HOST:", 1)
        .replacen("tcp/[::]:", "tcp/HOST:", 1)
}

#[cfg(feature = "iceoryx2")]
impl Crew {
    /// Opens the run's transport, starts (or admits) the workers and has
    /// them get ready for `workload`. `threads` per worker (default: the
    /// cores shared out).
    pub(super) fn open(
        flags: &WorkerFlags,
        workload: fuzzy_irl::transport::messages::Workload,
        threads: Option<usize>,
        quiet: bool,
        tables: OfferedTables<'_>,
    ) -> Result<(Opened, fuzzy_irl::transport::supervise::WorkerProcesses), Failure> {
        Self::launch(flags, workload, threads, quiet)?.ready(flags, tables)
    }

    /// Opens the run's transport and starts the workers (or says how to
    /// start them by hand), without waiting for them: they start while
    /// this process builds its score tables; [`Launched::ready`] then
    /// admits them and has them get ready.
    pub(super) fn launch(
        flags: &WorkerFlags,
        workload: fuzzy_irl::transport::messages::Workload,
        threads: Option<usize>,
        quiet: bool,
    ) -> Result<Launched, Failure> {
        use anyhow::Context;
        use fuzzy_irl::transport::iceoryx::IceoryxTransport;
        use fuzzy_irl::transport::supervise::run_secret;

        let args = &flags.args;
        let run_id = &flags.run_id;
        let secret = run_secret(run_id);
        match args.transport {
            TransportKind::Iceoryx2 => {
                let transport = IceoryxTransport::open(run_id, args.workers, workload, secret)
                    .context("cannot open the iceoryx2 services")?;
                let stale = transport.stale_cleanup();
                if !quiet && stale.removed + stale.failed > 0 {
                    fuzzy_irl::say!(
                        "coordinator: removed the resources of {} dead iceoryx2 node(s) of crashed runs ({} could not be removed)",
                        stale.removed,
                        stale.failed
                    );
                }
                let mut transport = transport;
                let workers =
                    Self::spawn(flags, &mut transport, secret, threads, quiet, (&[], &[]))?;
                Ok(Launched::new(Opened::Iceoryx(Box::new(transport)), workers))
            }
            #[cfg(feature = "zenoh")]
            TransportKind::Zenoh => Self::launch_zenoh(flags, workload, secret, threads, quiet),
            #[cfg(not(feature = "zenoh"))]
            TransportKind::Zenoh => Err(usage_msg(
                "--transport zenoh: this fuzzy-irl was built without it".into(),
            )),
        }
    }

    /// [`Self::launch`] over Zenoh: the coordinator's session listening
    /// where `--listen` or `--zenoh-config` says, the run's key, and the
    /// workers started with the flags that reach it.
    #[cfg(feature = "zenoh")]
    fn launch_zenoh(
        flags: &WorkerFlags,
        workload: fuzzy_irl::transport::messages::Workload,
        secret: u64,
        threads: Option<usize>,
        quiet: bool,
    ) -> Result<Launched, Failure> {
        use anyhow::Context;
        let args = &flags.args;
        let run_id = &flags.run_id;
        use fuzzy_irl::transport::zenoh::{ZenohEndpoint, ZenohTransport, listen_endpoints};
        // Where to listen and where local workers connect; `what`
        // names the source in errors.
        let endpoints = |given: Option<&str>, what: &str| {
            listen_endpoints(given)
                .map(|(l, c)| (Some(l), Some(c)))
                .map_err(|e| usage_msg(format!("{what}: {e}")))
        };
        let (listen, connect) = match (&args.listen, &args.zenoh_config) {
            // The file says where to listen: its first TCP endpoint
            // is used as `--listen` would be, so the workers started
            // here connect to it; without one, they connect where
            // the file says.
            (None, Some(file)) => {
                match fuzzy_irl::transport::zenoh::file_listen_endpoint(file)
                    .map_err(|e| usage_msg(format!("--zenoh-config: {e}")))?
                {
                    Some(e) => endpoints(
                        Some(&e),
                        &format!("--zenoh-config: {}: listen endpoint {e}", file.display()),
                    )?,
                    None => (None, None),
                }
            }
            (given, _) => endpoints(given.as_deref(), "--listen")?,
        };
        let at = ZenohEndpoint {
            endpoint: listen.clone(),
            config_file: args.zenoh_config.clone(),
        };
        use fuzzy_irl::transport::auth::KEY_ENV;
        let key = run_key(args)?;
        let envs = [(KEY_ENV, key.to_hex())];
        let transport =
            ZenohTransport::open_zenoh(run_id, &at, key, args.workers, workload, secret)
                .context("cannot open the Zenoh session")?;
        if let Some(l) = &listen
            && (!quiet || args.manual)
        {
            fuzzy_irl::say!("coordinator: listening on {l}");
        }
        let mut extra = vec!["--transport".to_string(), "zenoh".to_string()];
        match (&connect, &listen) {
            // Workers started by hand may be on other hosts: the
            // listen address as they reach it (a wildcard host
            // becomes `HOST`, for the user to fill in), and the key.
            (Some(_), Some(l)) if args.manual => {
                extra.extend(["--connect".to_string(), manual_connect_hint(l)]);
            }
            (Some(c), _) => extra.extend(["--connect".to_string(), c.clone()]),
            _ => {}
        }
        if let Some(f) = &args.zenoh_config {
            extra.extend(["--zenoh-config".to_string(), f.display().to_string()]);
        }
        if let (true, Some(path)) = (args.manual, &args.key_file) {
            extra.extend(["--key-file".to_string(), path.display().to_string()]);
        }
        let mut transport = transport;
        let workers = Self::spawn(
            flags,
            &mut transport,
            secret,
            threads,
            quiet,
            (&extra, &envs),
        )?;
        Ok(Launched::new(Opened::Zenoh(Box::new(transport)), workers))
    }

    /// Starts the workers of an opened `transport`, each started with
    /// `extra` arguments and environment variables, without waiting for
    /// them; with `--manual`, says how to start them by hand instead.
    fn spawn<L: fuzzy_irl::transport::remote::CoordinatorLink>(
        flags: &WorkerFlags,
        transport: &mut fuzzy_irl::transport::remote::RemoteTransport<L>,
        secret: u64,
        threads: Option<usize>,
        quiet: bool,
        (extra, envs): (&[String], &[(&str, String)]),
    ) -> Result<fuzzy_irl::transport::supervise::WorkerProcesses, Failure> {
        use fuzzy_irl::transport::supervise::WorkerProcesses;

        let args = &flags.args;
        let run_id = &flags.run_id;
        if args.manual {
            let command = extra.iter().map(|a| format!(" {a}")).collect::<String>();
            let host = if command.contains("tcp/HOST:") {
                " (HOST: this machine's address as the workers reach it)"
            } else {
                ""
            };
            let key = if command.contains("--key-file") {
                "; on another host, give the worker a copy of the key file (mode 0600)"
            } else {
                ""
            };
            fuzzy_irl::say!(
                "coordinator: run {run_id} waiting for {} worker(s): start each with `fuzzy-irl worker --run-id {run_id}{command}`{host}{key}",
                args.workers,
            );
            Ok(WorkerProcesses::none())
        } else {
            start_workers(flags, threads, quiet, secret, (extra, envs), transport)
        }
    }

    /// Admits the workers of `transport` (by hand: their hellos; started
    /// here: their connections).
    fn admit<L: fuzzy_irl::transport::remote::CoordinatorLink>(
        flags: &WorkerFlags,
        transport: &mut fuzzy_irl::transport::remote::RemoteTransport<L>,
        workers: &mut fuzzy_irl::transport::supervise::WorkerProcesses,
    ) -> Result<(), Failure> {
        use std::time::Duration;

        use anyhow::Context;

        let args = &flags.args;
        if args.manual {
            transport
                .admit_workers(Duration::from_secs_f64(args.connect_timeout_s()))
                .context("the workers did not join")?;
        } else {
            fuzzy_irl::fault::stall_if_named("coordinator-hello", None);
            workers
                .wait_connected(|| transport.connected_workers(), args.connect_timeout_s())
                .map_err(|e| anyhow::anyhow!(e))?;
        }
        Ok(())
    }

    /// Has the admitted workers of `transport` get ready, with `tables`.
    fn prepare<L: fuzzy_irl::transport::remote::CoordinatorLink>(
        transport: &mut fuzzy_irl::transport::remote::RemoteTransport<L>,
        (tables_file, tables): (Option<String>, Option<Vec<u8>>),
    ) -> Result<(), Failure> {
        use anyhow::Context;

        transport.set_tables_file(tables_file);
        transport.set_tables_bytes(tables);
        match transport.prepare_workers(std::time::Duration::from_secs(600)) {
            // Every worker died getting ready: the work moves to this
            // process at its first step (a round, a batch), as when they
            // die later; the same bytes.
            Err(fuzzy_irl::transport::remote::RemoteError::NoWorkers) => {
                fuzzy_irl::say!("coordinator: every worker died while getting ready");
                Ok(())
            }
            r => Ok(r.context("the workers could not get ready")?),
        }
    }
}

/// A run's worker transport, opened, its workers started (or awaited) but
/// not yet ready ([`Crew::launch`]).
#[cfg(feature = "iceoryx2")]
pub(super) struct Launched {
    opened: Opened,
    workers: fuzzy_irl::transport::supervise::WorkerProcesses,
    /// Whether the workers were admitted (for a measured table's build).
    admitted: bool,
}

#[cfg(feature = "iceoryx2")]
impl Launched {
    fn new(opened: Opened, workers: fuzzy_irl::transport::supervise::WorkerProcesses) -> Self {
        Self {
            opened,
            workers,
            admitted: false,
        }
    }

    /// Admits the workers, unless they were.
    fn admit(&mut self, flags: &WorkerFlags) -> Result<(), Failure> {
        if !self.admitted {
            match &mut self.opened {
                Opened::Iceoryx(t) => Crew::admit(flags, t, &mut self.workers)?,
                #[cfg(feature = "zenoh")]
                Opened::Zenoh(t) => Crew::admit(flags, t, &mut self.workers)?,
            }
            self.admitted = true;
        }
        Ok(())
    }

    /// Admits the workers (unless they were) and has them get ready,
    /// offered `tables` (their bytes computed only for a transport that
    /// may reach other hosts).
    pub(super) fn ready(
        mut self,
        flags: &WorkerFlags,
        tables: OfferedTables<'_>,
    ) -> Result<(Opened, fuzzy_irl::transport::supervise::WorkerProcesses), Failure> {
        self.admit(flags)?;
        match &mut self.opened {
            Opened::Iceoryx(t) => Crew::prepare(t, (tables.file, None))?,
            #[cfg(feature = "zenoh")]
            Opened::Zenoh(t) => Crew::prepare(t, (tables.file, (tables.bytes)()))?,
        }
        Ok((self.opened, self.workers))
    }

    /// Builds the measured table of `config` in `maps` with its
    /// look-aheads on the workers, admitted first, and caches it
    /// ([`super::examples::table_on_workers`]).
    pub(super) fn measure(
        &mut self,
        flags: &WorkerFlags,
        config: &fuzzy_irl::Config,
        maps: &[fuzzy_irl::sim::Environment],
        cache_dir: Option<&std::path::Path>,
        quiet: bool,
    ) -> Result<fuzzy_irl::survey::MeasuredTable, Failure> {
        self.admit(flags)?;
        match &mut self.opened {
            Opened::Iceoryx(t) => {
                super::examples::table_on_workers(t, config, maps, cache_dir, quiet)
            }
            #[cfg(feature = "zenoh")]
            Opened::Zenoh(t) => {
                super::examples::table_on_workers(t, config, maps, cache_dir, quiet)
            }
        }
    }

    /// Gives the workers `workload` to get ready for ([`Self::ready`]).
    pub(super) fn set_workload(&mut self, workload: fuzzy_irl::transport::messages::Workload) {
        match &mut self.opened {
            Opened::Iceoryx(t) => t.set_workload(workload),
            #[cfg(feature = "zenoh")]
            Opened::Zenoh(t) => t.set_workload(workload),
        }
    }
}

/// Starts the `--workers` worker processes of the run (without waiting
/// for them: [`Launched::ready`] admits them).
#[cfg(feature = "iceoryx2")]
fn start_workers<L: fuzzy_irl::transport::remote::CoordinatorLink>(
    flags: &WorkerFlags,
    threads: Option<usize>,
    quiet: bool,
    secret: u64,
    (extra, envs): (&[String], &[(&str, String)]),
    transport: &mut fuzzy_irl::transport::remote::RemoteTransport<L>,
) -> Result<fuzzy_irl::transport::supervise::WorkerProcesses, Failure> {
    use fuzzy_irl::transport::supervise::{WorkerLaunch, WorkerProcesses};

    let args = &flags.args;
    let run_id = &flags.run_id;
    if !quiet {
        fuzzy_irl::say!(
            "coordinator: run {run_id}, starting {} worker(s) from {}",
            args.workers,
            flags.worker_bin
        );
    }
    let threads = worker_threads(threads, args.workers);
    let launch = WorkerLaunch {
        bin: &flags.worker_bin,
        run_id,
        workers: args.workers,
        threads,
        quiet,
        secret,
        extra,
        envs,
    };
    let started = WorkerProcesses::start(&launch, |i, pid| {
        if !quiet {
            fuzzy_irl::say!("coordinator: worker {i} is pid {pid}");
        }
    })
    .map_err(|e| anyhow::anyhow!(e))?;
    transport.set_worker_pids(started.pids());
    Ok(started)
}

#[cfg(all(test, feature = "iceoryx2"))]
mod tests {
    use super::tables_file_pid;

    #[test]
    fn a_tables_file_whole_or_half_built_names_its_coordinator() {
        assert_eq!(tables_file_pid("fuzzy-irl-7-99.123.tables"), Some(123));
        assert_eq!(tables_file_pid("fuzzy-irl-7-99.123.tables.tmp"), Some(123));
        assert_eq!(tables_file_pid("fuzzy-irl-a.b.5.tables"), Some(5));
        assert_eq!(tables_file_pid("fuzzy-irl-7-99.123.tablesx"), None);
        assert_eq!(tables_file_pid("iox2_123.tables"), None);
        assert_eq!(tables_file_pid("fuzzy-irl-run.tables"), None);
    }

    #[cfg(feature = "zenoh")]
    #[test]
    fn a_wildcard_listen_host_is_shown_as_host_to_workers_started_by_hand() {
        use super::manual_connect_hint;
        assert_eq!(manual_connect_hint("tcp/0.0.0.0:7447"), "tcp/HOST:7447");
        assert_eq!(manual_connect_hint("tcp/[::]:7447"), "tcp/HOST:7447");
        assert_eq!(
            manual_connect_hint("tcp/10.1.2.3:7447"),
            "tcp/10.1.2.3:7447"
        );
    }
}
