//! Local worker processes, whatever transport they talk over: where the
//! worker executable is, run ids and secrets, starting the workers with
//! their flags, waiting until they connect, and ending them (by PID) when
//! the run is over or fails.
//!
//! Architecture invariant: nothing here knows a transport; what "connected"
//! means is the caller's closure.

use std::path::PathBuf;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// File name of the worker executable, looked for beside the running one.
pub const WORKER_BIN: &str = "fuzzy-irl-worker";

/// Environment variable through which the coordinator hands its workers
/// the run's secret.
pub const SECRET_ENV: &str = "FUZZY_IRL_RUN_SECRET";

/// Errors of starting and watching worker processes.
#[derive(Debug, thiserror::Error)]
pub enum SuperviseError {
    /// The path of this executable is unknown.
    #[error("cannot locate this executable")]
    NoExe(#[source] std::io::Error),
    /// A worker could not be started.
    #[error("cannot start {bin}")]
    Spawn {
        /// The worker executable.
        bin: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A worker ended before it connected.
    #[error("worker {index} (pid {pid}) exited with {status} before connecting")]
    Exited {
        /// Its index.
        index: usize,
        /// Its process id.
        pid: u32,
        /// How it ended.
        status: std::process::ExitStatus,
    },
    /// A stop signal came while the workers were starting.
    #[error("{} while the workers started", crate::interrupt::INTERRUPTED)]
    Interrupted,
    /// Not every worker connected in time.
    #[error(
        "only {connected} of {want} worker(s) connected within {timeout_s} s (--connect-timeout-s)"
    )]
    Timeout {
        /// Workers connected.
        connected: usize,
        /// Workers started.
        want: usize,
        /// The time allowed, s.
        timeout_s: f64,
    },
}

/// Whether process `pid` of this host is stopped (SIGSTOP, or held by a
/// debugger: state `T` or `t` in `/proc/PID/stat`); false where that cannot
/// be read (the process is gone, or not Linux).
pub fn process_stopped(pid: u32) -> bool {
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return false;
    };
    // "PID (COMM) STATE ...": COMM may hold spaces and parentheses.
    stat.rsplit_once(')')
        .and_then(|(_, rest)| rest.split_whitespace().next())
        .is_some_and(|state| state == "T" || state == "t")
}

/// The worker executable beside the running one (the standalone
/// `fuzzy-irl-worker`).
pub fn default_worker_bin() -> Result<PathBuf, SuperviseError> {
    Ok(std::env::current_exe()
        .map_err(SuperviseError::NoExe)?
        .with_file_name(WORKER_BIN))
}

/// A worker executable and the arguments that come before a worker's own
/// flags: this executable's `worker` subcommand, or a standalone
/// `fuzzy-irl-worker`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct WorkerExe {
    /// The executable.
    pub path: PathBuf,
    /// Its arguments before the worker's flags (`["worker"]` for
    /// `fuzzy-irl worker`).
    pub lead: Vec<String>,
}

impl WorkerExe {
    /// This executable's `worker` subcommand (`fuzzy-irl worker`).
    pub fn this_exe() -> Result<Self, SuperviseError> {
        Ok(Self {
            path: std::env::current_exe().map_err(SuperviseError::NoExe)?,
            lead: vec!["worker".into()],
        })
    }

    /// A standalone worker executable, e.g. `fuzzy-irl-worker`.
    pub fn standalone(path: PathBuf) -> Self {
        Self {
            path,
            lead: Vec::new(),
        }
    }
}

impl std::fmt::Display for WorkerExe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.path.display())?;
        for a in &self.lead {
            write!(f, " {a}")?;
        }
        Ok(())
    }
}

/// A run id made from the process id and the time (unique on one host).
pub fn new_run_id() -> String {
    format!(
        "{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    )
}

/// A per-run secret from the run id, the time and the process id.
pub fn run_secret(run_id: &str) -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write(run_id.as_bytes());
    h.write_u32(std::process::id());
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    h.finish()
}

/// How to start the workers of one run.
#[derive(Debug, Clone)]
pub struct WorkerLaunch<'a> {
    /// The worker executable.
    pub bin: &'a WorkerExe,
    /// The run id.
    pub run_id: &'a str,
    /// Number of workers N.
    pub workers: u32,
    /// Threads per worker.
    pub threads: usize,
    /// Start them with `--quiet`.
    pub quiet: bool,
    /// The run's secret (handed over in [`SECRET_ENV`]).
    pub secret: u64,
    /// More arguments for every worker (its transport's flags).
    pub extra: &'a [String],
    /// More environment variables for every worker (e.g. the run's key).
    pub envs: &'a [(&'a str, String)],
}

/// Worker processes of one run, killed (and reaped) if still running when
/// dropped.
#[derive(Debug, Default)]
pub struct WorkerProcesses {
    children: Vec<Child>,
}

impl WorkerProcesses {
    /// No processes (workers started by hand).
    pub fn none() -> Self {
        Self::default()
    }

    /// Starts worker `0 .. N−1` of `launch`; `on_start(index, pid)` is told
    /// of each.
    pub fn start(
        launch: &WorkerLaunch<'_>,
        mut on_start: impl FnMut(u32, u32),
    ) -> Result<Self, SuperviseError> {
        let mut started = Self::default();
        for i in 0..launch.workers {
            let child = Command::new(&launch.bin.path)
                .args(&launch.bin.lead)
                .args(["--run-id", launch.run_id])
                .args(["--index", &i.to_string()])
                .args(["--workers", &launch.workers.to_string()])
                .args(["--threads", &launch.threads.to_string()])
                .args(["--protocol", &crate::messages::PROTOCOL.to_string()])
                .args(if launch.quiet {
                    &["--quiet"][..]
                } else {
                    &[][..]
                })
                .args(launch.extra)
                .envs(launch.envs.iter().map(|(k, v)| (*k, v.as_str())))
                .env(SECRET_ENV, launch.secret.to_string())
                .spawn()
                .map_err(|source| SuperviseError::Spawn {
                    bin: launch.bin.to_string(),
                    source,
                })?;
            on_start(i, child.id());
            started.children.push(child);
        }
        Ok(started)
    }

    /// The process ids, worker `i` at index `i`.
    pub fn pids(&self) -> Vec<u32> {
        self.children.iter().map(Child::id).collect()
    }

    /// Waits until `connected()` counts every worker still running: a
    /// worker that exits before it connects is left out (said on stderr;
    /// the coordinator finds it dead and gives its islands to the others);
    /// fails if every worker exits, or `timeout_s` passes.
    pub fn wait_connected(
        &mut self,
        connected: impl Fn() -> usize,
        timeout_s: f64,
    ) -> Result<(), SuperviseError> {
        let start = Instant::now();
        let mut exited = vec![false; self.children.len()];
        loop {
            for (index, c) in self.children.iter_mut().enumerate() {
                if exited[index] {
                    continue;
                }
                if let Ok(Some(status)) = c.try_wait() {
                    exited[index] = true;
                    if exited.iter().all(|&e| e) {
                        return Err(SuperviseError::Exited {
                            index,
                            pid: c.id(),
                            status,
                        });
                    }
                    crate::say!(
                        "coordinator: worker {index} (pid {}) exited with {status} before connecting; the run goes on without it",
                        c.id()
                    );
                }
            }
            let want = exited.iter().filter(|&&e| !e).count();
            let n = connected();
            if n >= want {
                return Ok(());
            }
            if crate::interrupt::requested() {
                return Err(SuperviseError::Interrupted);
            }
            if start.elapsed().as_secs_f64() > timeout_s {
                return Err(SuperviseError::Timeout {
                    connected: n,
                    want,
                    timeout_s,
                });
            }
            // Waiting for other processes to start: outside any round.
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits up to 5 s for the workers to exit (after they were told to
    /// stop), then kills the rest (a worker stalled or hung) and waits for
    /// them; how each ended, worker `i` at index `i`. Those it had to kill
    /// left their resources (an iceoryx2 node) behind for the caller to
    /// clear.
    pub fn finish(&mut self) -> Vec<WorkerEnd> {
        let deadline = Instant::now() + Duration::from_secs(5);
        let mut ends: Vec<WorkerEnd> = Vec::with_capacity(self.children.len());
        for (index, c) in self.children.iter_mut().enumerate() {
            let mut status = None;
            while status.is_none() && Instant::now() < deadline {
                match c.try_wait() {
                    Ok(Some(s)) => status = Some(s),
                    Ok(None) => std::thread::sleep(Duration::from_millis(10)),
                    Err(_) => break,
                }
            }
            let (status, killed) = match status {
                Some(s) => (Some(s), false),
                None => {
                    let _ = c.kill();
                    (c.wait().ok(), true)
                }
            };
            ends.push(WorkerEnd {
                index: index as u32,
                pid: c.id(),
                status,
                killed,
            });
        }
        ends
    }

    /// Kills the workers still running and waits for every one.
    fn kill_the_rest(&mut self) {
        for c in &mut self.children {
            if let Ok(None) = c.try_wait() {
                let _ = c.kill();
            }
            let _ = c.wait();
        }
    }
}

/// How a worker process ended ([`WorkerProcesses::finish`]).
#[derive(Debug, Clone, Copy)]
pub struct WorkerEnd {
    /// Its index.
    pub index: u32,
    /// Its process id.
    pub pid: u32,
    /// Its exit status (`None` if it could not be read).
    pub status: Option<std::process::ExitStatus>,
    /// Whether it was killed, still running 5 s after the stop.
    pub killed: bool,
}

impl WorkerEnd {
    /// Whether it exited of itself with status 0.
    pub fn clean(&self) -> bool {
        !self.killed && self.status.is_some_and(|s| s.success())
    }
}

impl std::fmt::Display for WorkerEnd {
    /// `worker I (pid P) was killed 5 s after the stop` or `… ended with
    /// STATUS`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "worker {} (pid {})", self.index, self.pid)?;
        match (self.killed, self.status) {
            (true, _) => write!(f, " was still running 5 s after the stop and was killed"),
            (false, Some(s)) => write!(f, " ended with {s}"),
            (false, None) => write!(f, " ended, its status unknown"),
        }
    }
}

impl Drop for WorkerProcesses {
    fn drop(&mut self) {
        self.kill_the_rest();
    }
}
