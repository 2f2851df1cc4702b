//! The island model across hosts over Zenoh (cargo feature `zenoh`, on by
//! default): the same generic protocol as iceoryx2
//! ([`crate::transport::remote`]), carried over TCP.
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
//! Every payload is sealed ([`crate::transport::auth`]): an HMAC-SHA256
//! tag under the run's key, with the sender and a counter; a message
//! without the right tag, or replayed, is dropped and logged.
//!
//! `--zenoh-config FILE` gives Zenoh's own configuration (TLS, other
//! endpoints, lease); the role's mode, and the `--listen`/`--connect`
//! endpoint when given, are set on top of it.

use std::collections::{HashSet, VecDeque};
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Config, Session, Wait};

use crate::transport::auth::{RunKey, Seal};
use crate::transport::messages::Workload;
use crate::transport::remote::DropLine;
use crate::transport::remote::worker::{WorkerExit, open_and_join, serve};
use crate::transport::remote::{
    Channel, CoordinatorLink, Link, RemoteError, RemoteTransport, WorkerId, WorkerLink,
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
    RemoteError::Link(format!("zenoh: {e}"))
}

/// Key prefix of run `run_id`.
pub fn prefix(run_id: &str) -> String {
    format!("fuzzy-irl/{run_id}")
}

/// Where a process's session connects.
#[derive(Debug, Clone, Default)]
pub struct ZenohEndpoint {
    /// The coordinator's listen endpoint, or the worker's connect endpoint
    /// (Zenoh's locator syntax, `tcp/HOST:PORT`).
    pub endpoint: Option<String>,
    /// A Zenoh configuration file to start from.
    pub config_file: Option<std::path::PathBuf>,
}

/// Checks an endpoint's syntax (`tcp/HOST:PORT`), for the CLI's flags.
///
/// Only `tcp/…` is accepted: this build carries Zenoh's TCP transport
/// alone (Zenoh 1.10.2's TLS link drops links under two-way traffic,
/// zenoh issue #2557; `docs/distributed.md` gives a tunnel for confidentiality).
pub fn check_endpoint(endpoint: &str) -> Result<(), String> {
    let parsed = endpoint
        .parse::<zenoh::config::EndPoint>()
        .map_err(|e| format!("expected an endpoint such as tcp/10.0.0.1:7447: {e}"))?;
    match parsed.protocol().as_str() {
        "tcp" => Ok(()),
        other => Err(format!(
            "expected a tcp/HOST:PORT endpoint: this build has Zenoh's TCP transport only, \
             not {other:?} (for confidentiality, carry the TCP in an SSH tunnel or WireGuard: \
             docs/distributed.md, \"Across hosts with Zenoh\")"
        )),
    }
}

/// Checks, before anything is written, that a coordinator can listen on
/// `endpoint`: a `tcp/HOST:PORT` whose host resolves and whose address
/// this host can bind now (the listener is closed at once).
pub fn check_listen_endpoint(endpoint: &str) -> Result<(), String> {
    check_endpoint(endpoint)?;
    let (listen, _) = listen_endpoints(Some(endpoint)).map_err(|e| match e {
        RemoteError::Setup(why) => why,
        other => other.to_string(),
    })?;
    let Some(addr) = listen.strip_prefix("tcp/") else {
        return Ok(());
    };
    let bind = addr.replace(['[', ']'], "");
    let bind = match bind.rsplit_once(':') {
        Some((h, p)) if h.contains(':') => format!("[{h}]:{p}"),
        _ => bind,
    };
    use std::net::ToSocketAddrs;
    let addrs: Vec<_> = bind
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve the host of {endpoint}: {e}"))?
        .collect();
    let first = addrs
        .first()
        .ok_or_else(|| format!("the host of {endpoint} has no address"))?;
    std::net::TcpListener::bind(first)
        .map(drop)
        .map_err(|e| format!("cannot listen on {first}: {e}"))
}

/// Checks that Zenoh accepts a configuration file, for the CLI's flags;
/// the error is Zenoh's message, with the file's line and column where it
/// gives them ([`tidy_config_error`]).
pub fn check_config_file(path: &Path) -> Result<(), String> {
    load_config_file(path).map(|_| ())
}

/// Zenoh's configuration file `path`, or Zenoh's reason, tidied.
fn load_config_file(path: &Path) -> Result<Config, String> {
    Config::from_file(path).map_err(|e| tidy_config_error(&e.to_string()))
}

/// Zenoh's error about a configuration file, without the source location
/// in Zenoh's crate that it appends (` at /…/zenoh-config-…/src/lib.rs:N.`)
/// and with a JSON5 error's `Message { msg: "…", location: Some(Location
/// { line: L, column: C }) }` written as `line L, column C: …`.
pub fn tidy_config_error(raw: &str) -> String {
    let mut text = raw.trim_end().trim_end_matches('.').to_string();
    if let Some(at) = text.rfind(" at ")
        && text[at + 4..].contains(".rs:")
        && !text[at + 4..].contains(' ')
    {
        text.truncate(at);
    }
    let Some(start) = text.find("Message { msg: \"") else {
        return text.trim().to_string();
    };
    let rest = &text[start + "Message { msg: \"".len()..];
    let (msg, tail) = rest.split_once("\", location: ").unwrap_or((rest, ""));
    let number = |key: &str| {
        tail.split_once(key).and_then(|(_, t)| {
            t.trim_start()
                .split(|c: char| !c.is_ascii_digit())
                .next()
                .filter(|n| !n.is_empty())
                .map(str::to_string)
        })
    };
    let prefix = text[..start].trim();
    let place = match (number("line:"), number("column:")) {
        (Some(l), Some(c)) => format!("line {l}, column {c}: "),
        (Some(l), None) => format!("line {l}: "),
        _ => String::new(),
    };
    let msg = msg.replace("\\\"", "\"");
    if prefix.is_empty() {
        format!("{place}{msg}")
    } else {
        format!("{prefix} {place}{msg}")
    }
}

/// The first `tcp/…` endpoint a Zenoh configuration file tells a router
/// to listen on (`listen.endpoints`, a list or per mode), if any: a
/// coordinator given a file but no `--listen` listens there, and the
/// workers it starts connect there.
pub fn file_listen_endpoint(path: &Path) -> Result<Option<String>, String> {
    let c = load_config_file(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let Ok(text) = c.get_json("listen/endpoints") else {
        return Ok(None);
    };
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let list = match &value {
        serde_json::Value::Object(per_mode) => per_mode.get("router").cloned(),
        v => Some(v.clone()),
    };
    Ok(list
        .and_then(|l| l.as_array().cloned())
        .unwrap_or_default()
        .iter()
        .filter_map(serde_json::Value::as_str)
        .find(|e| e.starts_with("tcp/"))
        .map(str::to_string))
}

/// The session configuration of a coordinator (`router`, listening) or a
/// worker (`client`, connecting; it listens nowhere, whatever a shared
/// file says, so it cannot take its coordinator's port).
///
/// Zenoh's own log goes to stderr when `RUST_LOG` says so (for instance
/// `RUST_LOG=zenoh=debug`); without it Zenoh logs nothing.
fn session_config(coordinator: bool, at: &ZenohEndpoint) -> Result<Config, RemoteError> {
    static LOG: std::sync::Once = std::sync::Once::new();
    LOG.call_once(zenoh::try_init_log_from_env);
    let mut c = match &at.config_file {
        Some(path) => load_config_file(path)
            .map_err(|e| RemoteError::Setup(format!("{}: {e}", path.display())))?,
        None => {
            let mut c = Config::default();
            c.insert_json5("scouting/multicast/enabled", "false")
                .map_err(zerr)?;
            c
        }
    };
    let mode = if coordinator { "router" } else { "client" };
    c.insert_json5("mode", &format!("\"{mode}\""))
        .map_err(zerr)?;
    if !coordinator {
        c.insert_json5("listen/endpoints", "[]").map_err(zerr)?;
    }
    // A router's open sleeps `scouting/delay` (500 ms by default) whatever
    // it scouts; with multicast scouting off it waits for nothing, and it
    // was a third of a short run's overhead. A file that sets it keeps it.
    let multicast = c.get_json("scouting/multicast/enabled").ok();
    let delay_unset = c.get_json("scouting/delay").map_or(true, |v| v == "null");
    if coordinator && multicast.as_deref() == Some("false") && delay_unset {
        c.insert_json5("scouting/delay", "0").map_err(zerr)?;
    }
    if let Some(e) = &at.endpoint {
        check_endpoint(e).map_err(RemoteError::Setup)?;
        let key = if coordinator {
            "listen/endpoints"
        } else {
            "connect/endpoints"
        };
        c.insert_json5(key, &format!("[\"{e}\"]")).map_err(zerr)?;
    }
    Ok(c)
}

/// One channel's ends in this process.
struct Port {
    publisher: Option<Publisher<'static>>,
    subscriber: Option<Subscriber<FifoChannelHandler<Sample>>>,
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
            Some(
                session
                    .declare_subscriber(key)
                    .with(zenoh::handlers::FifoChannel::new(QUEUE))
                    .wait()
                    .map_err(zerr)?,
            )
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
        let nonce = crate::transport::remote::worker::join_nonce(pid);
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
    fn unseal(&self, channel: Channel, sample: &Sample) -> Option<Vec<u8>> {
        let bytes = sample.payload().to_bytes();
        match self.seal.open(channel.name(), &bytes) {
            Ok(payload) => Some(payload.to_vec()),
            Err(e) => {
                match crate::transport::remote::count_drop(&self.dropped) {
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
        if let Some(sub) = &port.subscriber {
            while let Some(s) = sub.try_recv().map_err(zerr)? {
                out.extend(self.unseal(channel, &s));
            }
        }
        Ok(out)
    }

    fn wait(&self, channel: Channel, timeout: Duration) -> Result<(), RemoteError> {
        let port = &self.ports[index(channel)];
        let Some(sub) = &port.subscriber else {
            return Ok(());
        };
        if port.pending.lock().is_ok_and(|q| !q.is_empty()) {
            return Ok(());
        }
        if let Some(s) = sub.recv_timeout(timeout).map_err(zerr)?
            && let Some(payload) = self.unseal(channel, &s)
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

/// Where a coordinator listens and where local workers connect to it:
/// `listen` (`tcp/HOST:PORT`, default [`LOOPBACK`]) with a port of 0
/// replaced by a free one (the system picks it now: Zenoh does not report
/// the port it was given), and for the workers the same address, with a
/// wildcard host (`0.0.0.0`, `[::]`) replaced by loopback.
pub fn listen_endpoints(listen: Option<&str>) -> Result<(String, String), RemoteError> {
    let listen = listen.unwrap_or(LOOPBACK);
    check_endpoint(listen).map_err(RemoteError::Setup)?;
    let Some(addr) = listen.strip_prefix("tcp/") else {
        // Another protocol: used as given, workers connect to the same.
        return Ok((listen.to_string(), listen.to_string()));
    };
    let (host, port) = addr
        .rsplit_once(':')
        .ok_or_else(|| RemoteError::Setup(format!("{listen}: expected tcp/HOST:PORT")))?;
    let port: u16 = if port == "0" {
        let bound = std::net::TcpListener::bind(format!(
            "{}:0",
            host.trim_start_matches('[').trim_end_matches(']')
        ))
        .map_err(|e| RemoteError::Setup(format!("{listen}: cannot find a free port: {e}")))?;
        bound
            .local_addr()
            .map_err(|e| RemoteError::Setup(format!("{listen}: {e}")))?
            .port()
    } else {
        port.parse()
            .map_err(|_| RemoteError::Setup(format!("{listen}: expected a port number")))?
    };
    let local = match host {
        "0.0.0.0" => "127.0.0.1",
        "[::]" => "[::1]",
        h => h,
    };
    Ok((format!("tcp/{host}:{port}"), format!("tcp/{local}:{port}")))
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
        let session = zenoh::open(session_config(true, at)?)
            .wait()
            .map_err(|e| RemoteError::Setup(format!("cannot open the Zenoh session: {e}")))?;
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
            Err(e) if began.elapsed() > timeout => {
                crate::say!("fuzzy-irl-worker: cannot reach the coordinator: {e}");
                return Ok(None);
            }
            Err(_) => std::thread::sleep(CONNECT_RETRY),
        }
    }
}

/// Joins run `run_id` over Zenoh as a worker started by hand, connected at
/// `at` (see [`crate::transport::remote::worker::join`]); waits up to
/// `join_timeout` in all for its coordinator.
pub fn join_and_run_worker(
    run_id: &str,
    at: &ZenohEndpoint,
    key: &RunKey,
    join_timeout: Duration,
    orphan_timeout: Duration,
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
) -> Result<WorkerExit, RemoteError> {
    crate::fault::stall_if_named("worker-start", Some(index));
    match open_worker(run_id, at, key, orphan_timeout)? {
        Some(link) => serve(&link, index, secret, orphan_timeout),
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
