//! The island model across hosts over Zenoh (cargo feature `zenoh`, on by
//! default): the same generic protocol as iceoryx2
//! ([`crate::remote`]), carried over TCP.
//!
//! # Shape
//! A star, as Zenoh's own notes advise since peers stopped relaying for
//! each other (1.9): the coordinator's session is a `router` listening on
//! one endpoint, every worker's session a `client` connected to it;
//! multicast scouting is off, so nothing joins by accident. Every key
//! starts with `fuzzy-irl/<run id>/`, so two runs never see each other's
//! messages:
//! - `…/coord`, `…/migrate`, `…/result`: the three channels, one byte
//!   payload (the bincode message) per sample; every publisher blocks
//!   rather than drops under congestion, and is express (no batching);
//! - `…/alive/coordinator`, `…/alive/worker/<pid>-<nonce>`: liveliness
//!   tokens (the nonce is the one of the worker's hello: pids repeat
//!   across hosts).
//!   A process's token vanishes when its session ends: at once when it is
//!   killed (its TCP socket closes), at the lease's end when the link is
//!   cut. That is how each side sees the other die.
//!
//! Every payload is sealed ([`crate::auth`]): an HMAC-SHA256
//! tag under the run's key, with the sender and a counter; a message
//! without the right tag, or replayed, is dropped and logged.
//!
//! `--zenoh-config FILE` gives Zenoh's own configuration (endpoints,
//! lease, buffers; this build has the TCP link only); the role's mode, and
//! the `--listen`/`--connect` endpoint when given, are set on top of it.

use std::collections::{HashSet, VecDeque};
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crossbeam_channel::Receiver;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Config, Session, Wait};

use crate::auth::{RunKey, Seal};
use crate::messages::Workload;
use crate::remote::worker::Skills;
use crate::remote::worker::{WorkerExit, open_and_join, serve};
use crate::remote::{
    Channel, CoordinatorLink, Link, RemoteError, RemoteTransport, WorkerId, WorkerLink,
};
use crate::remote::{DropLine, select_arrival};

mod endpoints;
use endpoints::session_config;
pub use endpoints::{
    ZenohEndpoint, check_config_file, check_endpoint, check_listen_endpoint, file_listen_endpoint,
    listen_endpoints, tidy_config_error,
};

/// The coordinator's side over Zenoh.
pub type ZenohTransport = RemoteTransport<ZenohLink>;

/// Samples a subscriber queues before Zenoh waits for the process to take
/// them (back-pressure, not loss).
const QUEUE: usize = 4096;

/// The default endpoint of a coordinator with local workers: loopback, a
/// port the system picks.
pub const LOOPBACK: &str = "tcp/127.0.0.1:0";

/// How often a worker tries again to reach a coordinator that is not there
/// yet.
const CONNECT_RETRY: Duration = Duration::from_millis(200);

fn zerr(e: impl std::fmt::Display) -> RemoteError {
    RemoteError::Link(format!(
        "zenoh: {}",
        endpoints::without_location(&e.to_string())
    ))
}

/// Key prefix of run `run_id`.
pub fn prefix(run_id: &str) -> String {
    format!("fuzzy-irl/{run_id}")
}

/// One channel's ends in this process.
struct Port {
    publisher: Option<Publisher<'static>>,
    /// The subscriber, whose callback puts each sample's payload on the
    /// crossbeam channel whose receiver is kept beside it (bounded: when
    /// it is full, Zenoh waits: back-pressure, not loss), so a wait can
    /// select on it, a stop signal and a timeout at once.
    subscriber: Option<(Subscriber<()>, Receiver<Vec<u8>>)>,
    /// Samples taken off the subscriber while waiting, not yet received.
    pending: Mutex<VecDeque<Vec<u8>>>,
}

impl Port {
    fn open(
        session: &Session,
        key: String,
        publish: bool,
        listen: bool,
    ) -> Result<Self, RemoteError> {
        let publisher = if publish {
            Some(
                session
                    .declare_publisher(key.clone())
                    .congestion_control(CongestionControl::Block)
                    .express(true)
                    .wait()
                    .map_err(zerr)?,
            )
        } else {
            None
        };
        let subscriber = if listen {
            let (tx, rx) = crossbeam_channel::bounded(QUEUE);
            let sub = session
                .declare_subscriber(key)
                .callback(move |s: Sample| {
                    // The receiver lives as long as the subscriber.
                    let _ = tx.send(s.payload().to_bytes().into_owned());
                })
                .wait()
                .map_err(zerr)?;
            Some((sub, rx))
        } else {
            None
        };
        Ok(Self {
            publisher,
            subscriber,
            pending: Mutex::new(VecDeque::new()),
        })
    }
}

/// One process's Zenoh session and its ends of the run's channels.
pub struct ZenohLink {
    session: Session,
    ports: [Port; 3],
    /// The liveliness keys present now (`alive/...` suffixes).
    alive: Arc<Mutex<HashSet<String>>>,
    _token: LivelinessToken,
    _watch: Subscriber<()>,
    run_id: String,
    seal: Seal,
    /// Who this process is, in its log lines.
    who: &'static str,
    /// Messages dropped so far as unauthenticated or replayed.
    dropped: std::sync::atomic::AtomicU64,
    /// Workers' liveliness tokens that vanished so far (a session closed,
    /// whether or not it reconnected since).
    worker_links_lost: Arc<std::sync::atomic::AtomicU64>,
    /// A worker's join nonce, also in its liveliness token's name.
    nonce: u64,
}

/// The liveliness token of the worker with process id `pid` whose hello
/// carries `nonce` (`alive/` suffix): pids alone repeat across hosts.
fn worker_token(pid: u32, nonce: u64) -> String {
    format!("worker/{pid}-{nonce:016x}")
}

impl std::fmt::Debug for ZenohLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohLink")
            .field("run_id", &self.run_id)
            .field("zid", &self.session.zid())
            .finish_non_exhaustive()
    }
}

fn index(channel: Channel) -> usize {
    match channel {
        Channel::Coord => 0,
        Channel::Migrate => 1,
        Channel::Result => 2,
    }
}

impl ZenohLink {
    /// Opens this process's end of run `run_id` on `session`.
    fn new(
        session: Session,
        run_id: &str,
        key: RunKey,
        coordinator: bool,
    ) -> Result<Self, RemoteError> {
        let seal = Seal::new(key, run_id).map_err(|e| RemoteError::Setup(e.to_string()))?;
        let p = prefix(run_id);
        let worker = !coordinator;
        let port = |name: &str, publish, listen| {
            Port::open(&session, format!("{p}/{name}"), publish, listen)
        };
        let ports = [
            port("coord", coordinator, worker)?,
            port("migrate", worker, worker)?,
            port("result", worker, coordinator)?,
        ];
        let alive: Arc<Mutex<HashSet<String>>> = Arc::default();
        let seen = alive.clone();
        let worker_links_lost = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let lost = worker_links_lost.clone();
        let alive_prefix = format!("{p}/alive/");
        let watch = session
            .liveliness()
            .declare_subscriber(format!("{p}/alive/**"))
            .history(true)
            .callback(move |s: Sample| {
                let Some(name) = s.key_expr().as_str().strip_prefix(&alive_prefix) else {
                    return;
                };
                if let Ok(mut set) = seen.lock() {
                    match s.kind() {
                        SampleKind::Put => set.insert(name.to_string()),
                        SampleKind::Delete => {
                            if name.starts_with("worker/") {
                                lost.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                            }
                            set.remove(name)
                        }
                    };
                }
            })
            .wait()
            .map_err(zerr)?;
        let pid = std::process::id();
        let nonce = crate::remote::worker::join_nonce(pid);
        let me = if coordinator {
            "coordinator".to_string()
        } else {
            worker_token(pid, nonce)
        };
        let token = session
            .liveliness()
            .declare_token(format!("{p}/alive/{me}"))
            .wait()
            .map_err(zerr)?;
        Ok(Self {
            session,
            ports,
            alive,
            _token: token,
            _watch: watch,
            run_id: run_id.to_string(),
            seal,
            who: if coordinator { "coordinator" } else { "worker" },
            dropped: 0.into(),
            worker_links_lost,
            nonce,
        })
    }

    /// The payload of a received sample if it is sealed under the run's key
    /// and not replayed; otherwise says why it is dropped.
    fn unseal(&self, channel: Channel, bytes: &[u8]) -> Option<Vec<u8>> {
        match self.seal.open(channel.name(), bytes) {
            Ok(payload) => Some(payload.to_vec()),
            Err(e) => {
                match crate::remote::count_drop(&self.dropped) {
                    DropLine::Full => crate::say!(
                        "{}: dropped an unauthenticated message on {} ({} bytes): {e}",
                        self.who,
                        channel.name(),
                        bytes.len()
                    ),
                    DropLine::Count(n) => crate::say!(
                        "{}: dropped {n} unauthenticated or replayed messages so far \
                         (the last on {}: {e})",
                        self.who,
                        channel.name()
                    ),
                    DropLine::Quiet => {}
                }
                None
            }
        }
    }

    fn alive_names(&self) -> HashSet<String> {
        self.alive.lock().map(|s| s.clone()).unwrap_or_default()
    }
}

impl Link for ZenohLink {
    fn send_bytes(&self, channel: Channel, bytes: &[u8]) -> Result<(), RemoteError> {
        let Some(publisher) = &self.ports[index(channel)].publisher else {
            return Err(RemoteError::Message(
                "this process does not send on this channel".into(),
            ));
        };
        publisher
            .put(self.seal.seal(channel.name(), bytes))
            .wait()
            .map_err(zerr)
    }

    fn receive_bytes(&self, channel: Channel) -> Result<Vec<Vec<u8>>, RemoteError> {
        let port = &self.ports[index(channel)];
        let mut out: Vec<Vec<u8>> = port
            .pending
            .lock()
            .map(|mut q| q.drain(..).collect())
            .unwrap_or_default();
        if let Some((_, rx)) = &port.subscriber {
            for bytes in rx.try_iter() {
                out.extend(self.unseal(channel, &bytes));
            }
        }
        Ok(out)
    }

    /// Waits on the channel's samples, the timeout and (the coordinator's
    /// wait) a stop signal at once ([`select_arrival`]); a sample taken is
    /// kept for the next receive.
    fn wait(&self, channel: Channel, timeout: Duration) -> Result<(), RemoteError> {
        let port = &self.ports[index(channel)];
        let Some((_, rx)) = &port.subscriber else {
            return Ok(());
        };
        if port.pending.lock().is_ok_and(|q| !q.is_empty()) {
            return Ok(());
        }
        if let Ok(Some(bytes)) = select_arrival(channel, rx, timeout)
            && let Some(payload) = self.unseal(channel, &bytes)
            && let Ok(mut q) = port.pending.lock()
        {
            q.push_back(payload);
        }
        Ok(())
    }
}

impl CoordinatorLink for ZenohLink {
    fn connected_workers(&self) -> usize {
        self.alive_names()
            .iter()
            .filter(|n| n.starts_with("worker/"))
            .count()
    }

    fn links_lost(&self) -> u64 {
        self.worker_links_lost
            .load(std::sync::atomic::Ordering::Relaxed)
    }

    fn workers_alive(&self, workers: &[WorkerId]) -> Vec<bool> {
        let alive = self.alive_names();
        workers
            .iter()
            .map(|w| match w.nonce {
                Some(n) => alive.contains(&worker_token(w.pid, n)),
                // Started by this coordinator, on this host: its pid is its own.
                None => {
                    let prefix = format!("worker/{}-", w.pid);
                    alive.iter().any(|a| a.starts_with(&prefix))
                }
            })
            .collect()
    }
}

impl WorkerLink for ZenohLink {
    fn coordinator_alive(&self) -> bool {
        self.alive_names().contains("coordinator")
    }

    fn join_nonce(&self) -> Option<u64> {
        Some(self.nonce)
    }
}

impl RemoteTransport<ZenohLink> {
    /// Opens run `run_id`'s channels as coordinator for `workers` workers
    /// working on `workload`, listening at `at` (its endpoint is used as
    /// given: see [`listen_endpoints`]), its messages sealed under `key`.
    pub fn open_zenoh(
        run_id: &str,
        at: &ZenohEndpoint,
        key: RunKey,
        workers: u32,
        workload: Workload,
        secret: u64,
    ) -> Result<Self, RemoteError> {
        let session = zenoh::open(session_config(true, at)?).wait().map_err(|e| {
            RemoteError::Setup(format!(
                "cannot open the Zenoh session: {}",
                endpoints::without_location(&e.to_string())
            ))
        })?;
        let link = ZenohLink::new(session, run_id, key, true)?;
        Ok(RemoteTransport::new(link, workers, workload, secret))
    }
}

/// This worker's end of run `run_id`, connected at `at`, retrying until
/// `timeout` while the coordinator is not there yet; `None` if it never
/// was.
fn open_worker(
    run_id: &str,
    at: &ZenohEndpoint,
    key: &RunKey,
    timeout: Duration,
) -> Result<Option<ZenohLink>, RemoteError> {
    let config = session_config(false, at)?;
    let began = Instant::now();
    loop {
        match zenoh::open(config.clone()).wait() {
            Ok(session) => return ZenohLink::new(session, run_id, key.clone(), false).map(Some),
            // Zenoh's own words ("Unable to connect to any of […]") add
            // nothing to the caller's, which names the endpoint and the wait.
            Err(_) if began.elapsed() > timeout => return Ok(None),
            Err(_) => std::thread::sleep(CONNECT_RETRY),
        }
    }
}

/// Joins run `run_id` over Zenoh as a worker started by hand, connected at
/// `at` (see [`crate::remote::worker::join`]); waits up to
/// `join_timeout` in all for its coordinator.
pub fn join_and_run_worker(
    run_id: &str,
    at: &ZenohEndpoint,
    key: &RunKey,
    join_timeout: Duration,
    orphan_timeout: Duration,
    skills: Skills,
) -> Result<WorkerExit, RemoteError> {
    open_and_join(
        |timeout| open_worker(run_id, at, key, timeout),
        run_id,
        &format!(
            "the coordinator's endpoint to be reachable ({})",
            at.endpoint.as_deref().unwrap_or("from --zenoh-config")
        ),
        join_timeout,
        orphan_timeout,
        skills,
    )
}

/// Runs worker `index` of run `run_id` over Zenoh, connected at `at`,
/// until the coordinator stops it or has not been seen for
/// `orphan_timeout` (also when it cannot be reached at all).
pub fn run_worker(
    run_id: &str,
    at: &ZenohEndpoint,
    key: &RunKey,
    index: u32,
    secret: u64,
    orphan_timeout: Duration,
    skills: Skills,
) -> Result<WorkerExit, RemoteError> {
    crate::fault::stall_if_named("worker-start", Some(index));
    match open_worker(run_id, at, key, orphan_timeout)? {
        Some(link) => serve(&link, index, secret, orphan_timeout, skills),
        None => Ok(WorkerExit::CoordinatorGone),
    }
}

/// What a process on the network without the run's key can do, for
/// isolation tests: connected at `connect`, until `stop` says so, it
/// copies every message it sees on run `run_id`'s channels and publishes
/// it again (a replay), once as it was and once with a byte flipped (a
/// forgery), and publishes a sealed message under a key of its own.
/// Returns how many messages it replayed.
pub fn replay_and_forge(
    run_id: &str,
    connect: &str,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<usize, RemoteError> {
    use std::sync::atomic::Ordering;
    let at = ZenohEndpoint {
        endpoint: Some(connect.to_string()),
        config_file: None,
    };
    let session = zenoh::open(session_config(false, &at)?)
        .wait()
        .map_err(zerr)?;
    let p = prefix(run_id);
    let own = Seal::new(
        RunKey::generate().map_err(|e| RemoteError::Setup(e.to_string()))?,
        run_id,
    )
    .map_err(|e| RemoteError::Setup(e.to_string()))?;
    let channels = [Channel::Coord, Channel::Migrate, Channel::Result];
    let mut ports = Vec::new();
    for c in channels {
        let key = format!("{p}/{}", c.name());
        // Its own copies go to the others only, never back to itself.
        let publisher = session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Block)
            .allowed_destination(zenoh::sample::Locality::Remote)
            .wait()
            .map_err(zerr)?;
        let subscriber = session
            .declare_subscriber(key)
            .with(zenoh::handlers::FifoChannel::new(QUEUE))
            .wait()
            .map_err(zerr)?;
        ports.push((c, publisher, subscriber));
    }
    let mut replayed = 0;
    while !stop.load(Ordering::Relaxed) {
        for (c, publisher, sub) in &ports {
            while let Some(s) = sub.try_recv().map_err(zerr)? {
                let bytes = s.payload().to_bytes().into_owned();
                let mut flipped = bytes.clone();
                if let Some(b) = flipped.first_mut() {
                    *b ^= 0x40;
                }
                let forged = own.seal(c.name(), &bytes[..bytes.len().saturating_sub(48)]);
                for m in [bytes, flipped, forged] {
                    publisher.put(m).wait().map_err(zerr)?;
                }
                replayed += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(replayed)
}

#[cfg(test)]
mod tests {
    /// Zenoh's reason for refusing a configuration file is said with the
    /// file's line, never with a source path of Zenoh's crate.
    #[test]
    fn a_zenoh_config_error_is_tidied() {
        let raw = "JSON error: Message { msg: \"unknown field `bogus_key`, expected one of `id`, `mode`\", location: Some(Location { line: 4, column: 3 }) } at /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/zenoh-config-1.10.2/src/lib.rs:1484.";
        assert_eq!(
            super::tidy_config_error(raw),
            "JSON error: line 4, column 3: unknown field `bogus_key`, expected one of `id`, `mode`"
        );
        let raw = " --> 3:25\n  |\n3 |   listen: { endpoints: [tcp/0.0.0.0:7447 },\n  |                         ^---\n  |\n  = expected array, boolean, null, number, object, or string at /root/.cargo/registry/src/x/zenoh-config-1.10.2/src/lib.rs:1486.";
        let tidy = super::tidy_config_error(raw);
        assert!(tidy.starts_with("--> 3:25"), "{tidy}");
        assert!(tidy.ends_with("object, or string"), "{tidy}");
        assert!(!tidy.contains(".rs:"), "{tidy}");
    }

    /// A file that Zenoh refuses is reported through `check_config_file`
    /// with its line.
    #[test]
    fn a_bad_zenoh_config_file_names_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.json5");
        std::fs::write(&p, "{\n  mode: \"router\",\n  bogus_key: 3,\n}\n").unwrap();
        let e = super::check_config_file(&p).unwrap_err();
        assert!(e.contains("line 3") && e.contains("bogus_key"), "{e}");
        assert!(!e.contains(".rs:"), "{e}");
    }

    use super::{ZenohEndpoint, check_endpoint, session_config};

    #[test]
    fn a_router_without_scouting_does_not_sleep_on_open_unless_told_to() {
        let delay = |coordinator: bool, file: Option<&str>| {
            let dir = tempfile::tempdir().unwrap();
            let config_file = file.map(|text| {
                let p = dir.path().join("z.json5");
                std::fs::write(&p, text).unwrap();
                p
            });
            let at = ZenohEndpoint {
                endpoint: None,
                config_file,
            };
            session_config(coordinator, &at)
                .unwrap()
                .get_json("scouting/delay")
                .unwrap()
        };
        assert_eq!(delay(true, None), "0");
        assert_eq!(delay(false, None), "null");
        let off = r#"{ scouting: { multicast: { enabled: false } } }"#;
        assert_eq!(delay(true, Some(off)), "0");
        let kept = r#"{ scouting: { delay: 300, multicast: { enabled: false } } }"#;
        assert_eq!(delay(true, Some(kept)), "300");
        // With multicast scouting on, the delay is Zenoh's to keep.
        let on = r#"{ scouting: { multicast: { enabled: true } } }"#;
        assert_eq!(delay(true, Some(on)), "null");
    }

    #[test]
    fn only_tcp_endpoints_are_accepted() {
        assert!(check_endpoint("tcp/10.0.0.1:7447").is_ok());
        assert!(check_endpoint("tcp/[::1]:7447").is_ok());
        for bad in ["tls/10.0.0.1:7447", "udp/10.0.0.1:7447", "nonsense", ""] {
            assert!(check_endpoint(bad).is_err(), "{bad}");
        }
        assert!(
            check_endpoint("tls/10.0.0.1:7447")
                .unwrap_err()
                .contains("tunnel")
        );
    }
}
