//! The island model across processes over iceoryx2 shared memory.
//!
//! The core (problem, GA, IRL) does not use this module: the coordinator
//! talks to its islands through [`crate::transport::Transport`], which
//! [`IceoryxTransport`] implements; a worker process runs [`run_worker`].
//!
//! # Protocol
//! Every service name starts with `fuzzy-irl/<run id>/`, so two runs on one
//! host never see each other's messages. All payloads are byte slices
//! holding bincode ([`crate::transport::messages`]); no heap type lives in
//! shared memory.
//! - `coord` (coordinator → workers): [`CoordMsg::Prepare`] has the workers
//!   build their score tables before the first round; [`CoordMsg::Start`] carries the round,
//!   the covered mask, the configuration and evaluator, and which worker
//!   runs which island (island `k` on worker `k mod N`); [`CoordMsg::Stop`]
//!   ends the workers.
//! - `migrate` (worker ↔ worker): [`Migration`]s tagged with round and
//!   generation; each worker keeps those addressed to its islands.
//! - `result` (workers → coordinator): [`WorkerMsg::Ready`], then per round
//!   a [`ResultMsg`], the best candidate of each of a worker's islands.
//!
//! Each pub-sub service has an event service beside it (`…-ev`); a sender
//! notifies after sending and a receiver blocks in `Listener::timed_wait`
//! (no busy loop), draining the subscriber after each wake-up or timeout.
//! Every decoded message is checked (round, generation, island numbers,
//! genomes inside the grid); a bad one is dropped and logged, never applied.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::coverage::CoverageMask;
use crate::fitness::{Evaluator, EvaluatorKind};
use crate::ga::archipelago::{Emigrants, IslandResult, RoundSpec, run_islands};
use crate::transport::messages::{Migration, decode, encode};
use crate::transport::{RoundStart, Transport, TransportError};

/// Messages from the coordinator to the workers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum CoordMsg {
    /// Build the score tables for this configuration now, and say
    /// [`WorkerMsg::Ready`] (so the rounds do not include them).
    Prepare {
        /// The run's configuration.
        config: Config,
        /// The evaluator to use.
        evaluator: EvaluatorKind,
        /// The run's secret.
        secret: u64,
    },
    /// Run a round.
    Start(StartMsg),
    /// Exit.
    Stop,
    /// Admits a worker that said [`WorkerMsg::Hello`].
    Welcome {
        /// The worker's nonce from its hello.
        nonce: u64,
        /// Its index.
        index: u32,
        /// The number of workers.
        workers: u32,
        /// The run's secret.
        secret: u64,
    },
}

/// Messages from a worker to the coordinator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum WorkerMsg {
    /// The worker's score tables are built.
    Ready {
        /// The worker.
        worker: u32,
    },
    /// A round's results.
    Result(ResultMsg),
    /// A worker started by hand asks to join.
    Hello {
        /// Its process id.
        pid: u32,
        /// A number to recognise the answer by.
        nonce: u64,
    },
}

/// Everything a worker needs to run its islands of one round.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartMsg {
    /// Round number.
    pub round: u32,
    /// Examples covered so far.
    pub covered: CoverageMask,
    /// The run's configuration.
    pub config: Config,
    /// The evaluator to use.
    pub evaluator: EvaluatorKind,
    /// `workers[k]` is the worker that runs island `k`.
    pub workers: Vec<u32>,
    /// The run's secret, known to the coordinator and the workers it
    /// starts (environment variable [`SECRET_ENV`]); a start without it is
    /// dropped. Not security, but it keeps a stray or misbehaving process
    /// that publishes plausible messages from driving the workers.
    pub secret: u64,
}

/// Environment variable through which the coordinator hands its workers
/// the run's secret.
pub const SECRET_ENV: &str = "FUZZY_IRL_RUN_SECRET";

impl StartMsg {
    /// A digest of what the round's results depend on (round, mask,
    /// configuration, evaluator, assignment), echoed in every result, so a
    /// result computed for another start is never applied.
    pub fn digest(&self) -> u64 {
        let bytes = encode(self).unwrap_or_default();
        // FNV-1a: stable across processes and builds.
        bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    }
}

/// A worker's answer for a round.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResultMsg {
    /// The worker.
    pub worker: u32,
    /// The round.
    pub round: u32,
    /// [`StartMsg::digest`] of the start it answers.
    pub digest: u64,
    /// Seconds the worker spent on the round, from receiving the start to
    /// sending this (evolution, plus waiting for migrants).
    pub compute_s: f64,
    /// One result per island the worker ran.
    pub results: Vec<IslandResult>,
}

/// Errors of the iceoryx2 transport.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// An iceoryx2 call failed.
    #[error("iceoryx2: {0}")]
    Iceoryx(String),
    /// A message could not be encoded.
    #[error("message: {0}")]
    Message(String),
    /// Waited too long.
    #[error("timed out after {seconds:.1} s waiting for {what}")]
    Timeout {
        /// What was awaited.
        what: String,
        /// How long.
        seconds: f64,
    },
    /// The configuration sent by the coordinator cannot be used.
    #[error("bad setup: {0}")]
    Setup(String),
    /// The coordinator process is gone.
    #[error("the coordinator is gone")]
    CoordinatorGone,
    /// A newer message from the coordinator ends the round in progress.
    #[error("superseded by a newer start")]
    Superseded,
    /// Every worker of the run is gone.
    #[error("every worker has died")]
    NoWorkers,
}

impl From<IpcError> for TransportError {
    fn from(e: IpcError) -> Self {
        match e {
            IpcError::Timeout { what, seconds } => TransportError::Timeout { what, seconds },
            IpcError::NoWorkers => TransportError::Unavailable(IpcError::NoWorkers.to_string()),
            other => TransportError::Io(other.to_string()),
        }
    }
}

fn ice(e: impl std::fmt::Debug) -> IpcError {
    IpcError::Iceoryx(format!("{e:?}"))
}

/// Checks a run id: ASCII letters, digits, `-`, `_`, `.`; 1 to 64 characters.
pub fn check_run_id(id: &str) -> Result<(), String> {
    let ok = !id.is_empty()
        && id.len() <= 64
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "expected 1 to 64 ASCII letters, digits, '-', '_' or '.', got {id:?}"
        ))
    }
}

/// Largest message a worker or the coordinator sends, bytes.
const MAX_MESSAGE_BYTES: usize = 1 << 20;
/// Samples a subscriber can hold before the oldest is overwritten.
const BUFFER: usize = 256;

type Pub = iceoryx2::port::publisher::Publisher<ipc::Service, [u8], ()>;
type Sub = iceoryx2::port::subscriber::Subscriber<ipc::Service, [u8], ()>;
type PubSubFactory =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], ()>;
type Notifier = iceoryx2::port::notifier::Notifier<ipc::Service>;
type Listener = iceoryx2::port::listener::Listener<ipc::Service>;

/// One pub-sub channel with its wake-up event.
#[derive(Debug)]
struct Channel {
    service: PubSubFactory,
    publisher: Option<Pub>,
    subscriber: Option<Sub>,
    notifier: Option<Notifier>,
    listener: Option<Listener>,
}

impl Channel {
    fn open(
        node: &Node<ipc::Service>,
        name: &str,
        peers: usize,
        publish: bool,
        listen: bool,
    ) -> Result<Self, IpcError> {
        let svc_name = ServiceName::new(name).map_err(ice)?;
        let service = node
            .service_builder(&svc_name)
            .publish_subscribe::<[u8]>()
            .max_publishers(peers)
            .max_subscribers(peers)
            .max_nodes(peers)
            .subscriber_max_buffer_size(BUFFER)
            .history_size(0)
            .open_or_create()
            .map_err(ice)?;
        let publisher = if publish {
            Some(
                service
                    .publisher_builder()
                    .initial_max_slice_len(4096)
                    .allocation_strategy(AllocationStrategy::PowerOfTwo)
                    .create()
                    .map_err(ice)?,
            )
        } else {
            None
        };
        let subscriber = if listen {
            Some(
                service
                    .subscriber_builder()
                    .buffer_size(BUFFER)
                    .create()
                    .map_err(ice)?,
            )
        } else {
            None
        };
        let ev_name = ServiceName::new(&format!("{name}-ev")).map_err(ice)?;
        let event = node
            .service_builder(&ev_name)
            .event()
            .max_notifiers(peers)
            .max_listeners(peers)
            .max_nodes(peers)
            .open_or_create()
            .map_err(ice)?;
        let notifier = if publish {
            Some(event.notifier_builder().create().map_err(ice)?)
        } else {
            None
        };
        let listener = if listen {
            Some(event.listener_builder().create().map_err(ice)?)
        } else {
            None
        };
        Ok(Self {
            service,
            publisher,
            subscriber,
            notifier,
            listener,
        })
    }

    fn send<T: Serialize>(&self, msg: &T) -> Result<(), IpcError> {
        let bytes = encode(msg).map_err(|e| IpcError::Message(e.to_string()))?;
        if bytes.len() > MAX_MESSAGE_BYTES {
            return Err(IpcError::Message(format!(
                "message of {} bytes exceeds {MAX_MESSAGE_BYTES}",
                bytes.len()
            )));
        }
        let (Some(publisher), Some(notifier)) = (&self.publisher, &self.notifier) else {
            return Err(IpcError::Message(
                "this process does not send on this channel".into(),
            ));
        };
        let sample = publisher.loan_slice_uninit(bytes.len()).map_err(ice)?;
        let sample = sample.write_from_slice(&bytes);
        sample.send().map_err(ice)?;
        notifier.notify().map_err(ice)?;
        Ok(())
    }

    /// Decodes every waiting message; undecodable ones are logged and dropped.
    fn drain<T: for<'de> Deserialize<'de>>(&self, who: &str) -> Result<Vec<T>, IpcError> {
        let mut out = Vec::new();
        if let Some(sub) = &self.subscriber {
            while let Some(sample) = sub.receive().map_err(ice)? {
                match decode::<T>(sample.payload()) {
                    Ok(m) => out.push(m),
                    Err(e) => eprintln!(
                        "{who}: dropped a bad message ({} bytes): {e}",
                        sample.payload().len()
                    ),
                }
            }
        }
        Ok(out)
    }

    /// Blocks until notified or `timeout` passes.
    fn wait(&self, timeout: Duration) -> Result<(), IpcError> {
        if let Some(l) = &self.listener {
            l.timed_wait(|_| {}, timeout).map_err(ice)?;
        }
        Ok(())
    }
}

/// The services of one run.
#[derive(Debug)]
struct Services {
    coord: Channel,
    migrate: Channel,
    result: Channel,
}

/// Service-name prefix of a run.
pub fn prefix(run_id: &str) -> String {
    format!("fuzzy-irl/{run_id}")
}

impl Services {
    /// `peers` bounds the processes per service (workers + coordinator + spare).
    fn open(
        node: &Node<ipc::Service>,
        run_id: &str,
        peers: usize,
        coordinator: bool,
    ) -> Result<Self, IpcError> {
        let p = prefix(run_id);
        let worker = !coordinator;
        Ok(Self {
            coord: Channel::open(node, &format!("{p}/coord"), peers, coordinator, worker)?,
            migrate: Channel::open(node, &format!("{p}/migrate"), peers, worker, worker)?,
            result: Channel::open(node, &format!("{p}/result"), peers, worker, coordinator)?,
        })
    }
}

fn node(name: &str) -> Result<Node<ipc::Service>, IpcError> {
    // iceoryx2 logs warnings (e.g. "no config file, using defaults") at
    // start; keep errors only unless IOX2_LOG_LEVEL says otherwise.
    set_log_level_from_env_or(LogLevel::Error);
    let node_name = NodeName::new(name).map_err(ice)?;
    NodeBuilder::new()
        .name(&node_name)
        .create::<ipc::Service>()
        .map_err(ice)
}

/// Most workers a run may have.
pub const MAX_WORKERS: u32 = 60;

/// Processes a service may have: workers, the coordinator, and spares for
/// tools and tests. The same for every run, so a worker that joins without
/// knowing N opens the services with the creator's limits.
fn peers() -> usize {
    MAX_WORKERS as usize + 4
}

/// The coordinator's side: runs rounds on worker processes.
#[derive(Debug)]
pub struct IceoryxTransport {
    stale: Cleanup,
    _node: Node<ipc::Service>,
    services: Services,
    config: Config,
    evaluator: EvaluatorKind,
    workers: u32,
    secret: u64,
    round_timeout: Duration,
    rounds: u64,
    messaging_s: f64,
    run_id: String,
    dead: Vec<bool>,
    pids: Vec<u32>,
}

impl IceoryxTransport {
    /// Opens the run's services as coordinator for `workers` workers.
    pub fn new(
        run_id: &str,
        workers: u32,
        config: Config,
        evaluator: EvaluatorKind,
        secret: u64,
    ) -> Result<Self, IpcError> {
        let stale = clean_dead_nodes();
        let node = node(&format!("fuzzy-irl-coordinator-{run_id}"))?;
        let services = Services::open(&node, run_id, peers(), true)?;
        Ok(Self {
            stale,
            _node: node,
            services,
            config,
            evaluator,
            workers,
            secret,
            round_timeout: Duration::from_secs(600),
            rounds: 0,
            messaging_s: 0.0,
            run_id: run_id.to_string(),
            dead: vec![false; workers as usize],
            pids: Vec::new(),
        })
    }

    /// What the clean-up of crashed processes' resources did when the
    /// transport was opened.
    pub fn stale_cleanup(&self) -> Cleanup {
        self.stale
    }

    /// Records the process ids of the workers started for this run (worker
    /// `i` is `pids[i]`), so their deaths can be noticed.
    pub fn set_worker_pids(&mut self, pids: Vec<u32>) {
        self.pids = pids;
    }

    /// Admits `workers` workers started by hand: answers each new
    /// [`WorkerMsg::Hello`] with its index, until all have joined or
    /// `timeout` passes. Prints each admission.
    pub fn admit_workers(&mut self, timeout: Duration) -> Result<(), IpcError> {
        let began = Instant::now();
        let mut pids: Vec<u32> = Vec::new();
        while pids.len() < self.workers as usize {
            for m in self.services.result.drain::<WorkerMsg>("coordinator")? {
                let WorkerMsg::Hello { pid, nonce } = m else {
                    continue;
                };
                let index = match pids.iter().position(|&p| p == pid) {
                    Some(i) => i as u32,
                    None if pids.len() < self.workers as usize => {
                        pids.push(pid);
                        eprintln!("coordinator: worker {} is pid {pid}", pids.len() - 1);
                        (pids.len() - 1) as u32
                    }
                    None => continue,
                };
                self.services.coord.send(&CoordMsg::Welcome {
                    nonce,
                    index,
                    workers: self.workers,
                    secret: self.secret,
                })?;
            }
            if pids.len() == self.workers as usize {
                break;
            }
            if began.elapsed() > timeout {
                return Err(IpcError::Timeout {
                    what: format!("{} worker(s) to join ({} did)", self.workers, pids.len()),
                    seconds: timeout.as_secs_f64(),
                });
            }
            self.services.result.wait(Duration::from_millis(100))?;
        }
        self.pids = pids;
        Ok(())
    }

    /// Workers listening on the run's services now.
    pub fn connected_workers(&self) -> usize {
        self.services
            .coord
            .service
            .dynamic_config()
            .number_of_subscribers()
    }

    /// Mean time per round spent outside the workers' computation: the
    /// coordinator's wall time of a round minus the longest worker's
    /// `compute_s` (sending the start, waking up, receiving the results).
    pub fn messaging_per_round_s(&self) -> f64 {
        if self.rounds == 0 {
            0.0
        } else {
            self.messaging_s / self.rounds as f64
        }
    }

    /// Has every worker build its score tables, and waits until all say
    /// they are ready (or `timeout` passes).
    pub fn prepare_workers(&self, timeout: Duration) -> Result<(), IpcError> {
        self.services.coord.send(&CoordMsg::Prepare {
            config: self.config.clone(),
            evaluator: self.evaluator,
            secret: self.secret,
        })?;
        let began = Instant::now();
        let mut ready = vec![false; self.workers as usize];
        while ready.iter().any(|r| !r) {
            for m in self.services.result.drain::<WorkerMsg>("coordinator")? {
                if let WorkerMsg::Ready { worker } = m
                    && let Some(r) = ready.get_mut(worker as usize)
                {
                    *r = true;
                }
            }
            if ready.iter().all(|r| *r) {
                break;
            }
            if began.elapsed() > timeout {
                return Err(IpcError::Timeout {
                    what: format!(
                        "the workers to build their score tables ({} of {} ready)",
                        ready.iter().filter(|r| **r).count(),
                        self.workers
                    ),
                    seconds: timeout.as_secs_f64(),
                });
            }
            self.services.result.wait(Duration::from_millis(100))?;
        }
        Ok(())
    }

    /// Tells every worker to exit.
    pub fn stop(&self) -> Result<(), IpcError> {
        self.services.coord.send(&CoordMsg::Stop)
    }
}

impl Transport for IceoryxTransport {
    fn run_round(&mut self, start: &RoundStart) -> Result<Vec<IslandResult>, TransportError> {
        let k = self.config.islands.count as u32;
        let began = Instant::now();
        let mut compute_s = 0.0f64;
        let (mut assignment, mut digest) = self.send_start(start)?;
        let mut results: Vec<Option<IslandResult>> = vec![None; k as usize];
        let mut last_check = Instant::now();
        while results.iter().any(Option::is_none) {
            for m in self.services.result.drain::<WorkerMsg>("coordinator")? {
                let WorkerMsg::Result(m) = m else { continue };
                if m.round != start.round || m.digest != digest {
                    eprintln!(
                        "coordinator: dropped a result of worker {} for another start (round {})",
                        m.worker, m.round
                    );
                    continue;
                }
                compute_s = compute_s.max(m.compute_s);
                for r in m.results {
                    let ok = r.round == start.round
                        && r.island < k
                        && assignment[r.island as usize] == m.worker;
                    if ok {
                        let i = r.island as usize;
                        results[i] = Some(r);
                    } else {
                        eprintln!(
                            "coordinator: dropped a result for island {} from worker {}",
                            r.island, m.worker
                        );
                    }
                }
            }
            if results.iter().all(Option::is_some) {
                break;
            }
            if last_check.elapsed() >= Duration::from_millis(200) {
                last_check = Instant::now();
                if self.notice_dead_workers() {
                    // Re-run the whole round on the survivors: every island's
                    // work is a function of (seed, round, island, mask), so the
                    // answer is the same.
                    (assignment, digest) = self.send_start(start)?;
                    results = vec![None; k as usize];
                }
            }
            if began.elapsed() > self.round_timeout {
                return Err(IpcError::Timeout {
                    what: format!("the results of round {}", start.round),
                    seconds: self.round_timeout.as_secs_f64(),
                }
                .into());
            }
            self.services.result.wait(Duration::from_millis(100))?;
        }
        self.rounds += 1;
        self.messaging_s += (began.elapsed().as_secs_f64() - compute_s).max(0.0);
        Ok(results.into_iter().flatten().collect())
    }
}

impl IceoryxTransport {
    /// Sends the round's start with islands spread over the live workers;
    /// returns the assignment and the start's digest.
    fn send_start(&self, start: &RoundStart) -> Result<(Vec<u32>, u64), IpcError> {
        let k = self.config.islands.count as u32;
        let alive: Vec<u32> = (0..self.workers)
            .filter(|&w| !self.dead[w as usize])
            .collect();
        if alive.is_empty() {
            return Err(IpcError::NoWorkers);
        }
        let workers: Vec<u32> = (0..k).map(|i| alive[i as usize % alive.len()]).collect();
        let msg = StartMsg {
            round: start.round,
            covered: start.covered.clone(),
            config: self.config.clone(),
            evaluator: self.evaluator,
            workers: workers.clone(),
            secret: self.secret,
        };
        let digest = msg.digest();
        self.services.coord.send(&CoordMsg::Start(msg))?;
        Ok((workers, digest))
    }

    /// Marks workers whose node is no longer alive; true if one newly died.
    fn notice_dead_workers(&mut self) -> bool {
        let alive = alive_node_names();
        let mut newly = false;
        for w in 0..self.workers {
            let Some(&pid) = self.pids.get(w as usize) else {
                continue;
            };
            if !self.dead[w as usize] && !alive.contains(&worker_node_name(&self.run_id, pid)) {
                eprintln!("coordinator: worker {w} is gone; its islands move to the others");
                self.dead[w as usize] = true;
                newly = true;
            }
        }
        if newly {
            // The dead worker's node, ports and shared memory.
            let _ = clean_dead_nodes();
        }
        newly
    }
}

/// What a clean-up of dead iceoryx2 nodes did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Cleanup {
    /// Dead nodes whose resources were removed.
    pub removed: u64,
    /// Dead nodes whose resources could not be removed (see the README:
    /// a process killed while it was creating its node can leave such a
    /// node; it never blocks a run with another run id).
    pub failed: u64,
}

/// Removes the resources (node files, ports, shared memory) of every
/// iceoryx2 node whose process has died, whatever its run. Run at the start
/// of every coordinator and whenever a worker is found dead, so crashed
/// runs leave nothing behind for long.
pub fn clean_dead_nodes() -> Cleanup {
    let mut c = Cleanup::default();
    let _ = Node::<ipc::Service>::list(iceoryx2::config::Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            match view.try_remove_stale_resources() {
                Ok(()) => c.removed += 1,
                Err(_) => c.failed += 1,
            }
        }
        CallbackProgression::Continue
    });
    c
}

/// The iceoryx2 nodes (alive or dead) and services of run `run_id` that
/// exist now: empty once a run has ended cleanly or its dead processes
/// have been cleaned up. Tests use it to check that nothing is left behind.
pub fn leftovers(run_id: &str) -> Result<Vec<String>, IpcError> {
    let mut found = Vec::new();
    let config = iceoryx2::config::Config::global_config();
    Node::<ipc::Service>::list(config, |state| {
        let (what, details) = match &state {
            NodeState::Alive(v) => ("alive node", v.details().clone()),
            NodeState::Dead(v) => ("dead node", v.details().clone()),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {
                return CallbackProgression::Continue;
            }
        };
        if let Some(d) = details
            && d.name().as_str().contains(run_id)
        {
            found.push(format!("{what} {}", d.name().as_str()));
        }
        CallbackProgression::Continue
    })
    .map_err(ice)?;
    let services = format!("{}/", prefix(run_id));
    ipc::Service::list(config, |s| {
        let name = s.static_details.name().as_str();
        if name.starts_with(&services) {
            found.push(format!("service {name}"));
        }
        CallbackProgression::Continue
    })
    .map_err(ice)?;
    Ok(found)
}

/// Names of the iceoryx2 nodes whose processes are alive.
fn alive_node_names() -> Vec<String> {
    let mut names = Vec::new();
    let _ = Node::<ipc::Service>::list(iceoryx2::config::Config::global_config(), |state| {
        if let NodeState::Alive(view) = &state
            && let Some(d) = view.details().as_ref()
        {
            names.push(d.name().as_str().to_string());
        }
        CallbackProgression::Continue
    });
    names
}

fn worker_node_name(run_id: &str, pid: u32) -> String {
    format!("fuzzy-irl-worker-{run_id}-pid{pid}")
}

/// Watches whether the run's coordinator process is alive, through
/// iceoryx2's node monitoring (a killed process's node reads as dead).
#[derive(Debug)]
struct CoordinatorWatch {
    name: String,
    last_alive: Instant,
    last_check: Instant,
    orphan_timeout: Duration,
}

impl CoordinatorWatch {
    fn new(run_id: &str, orphan_timeout: Duration) -> Self {
        Self {
            name: format!("fuzzy-irl-coordinator-{run_id}"),
            last_alive: Instant::now(),
            last_check: Instant::now(),
            orphan_timeout,
        }
    }

    /// True once no live coordinator node has been seen for the timeout;
    /// looks at the node list at most every 200 ms.
    fn gone(&mut self) -> bool {
        if self.last_check.elapsed() >= Duration::from_millis(200) {
            self.last_check = Instant::now();
            let mut alive = false;
            let _ =
                Node::<ipc::Service>::list(iceoryx2::config::Config::global_config(), |state| {
                    if let NodeState::Alive(view) = &state
                        && view
                            .details()
                            .as_ref()
                            .is_some_and(|d| d.name().as_str() == self.name)
                    {
                        alive = true;
                        return CallbackProgression::Stop;
                    }
                    CallbackProgression::Continue
                });
            if alive {
                self.last_alive = Instant::now();
            }
        }
        self.last_alive.elapsed() > self.orphan_timeout
    }
}

/// How a worker ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorkerExit {
    /// The coordinator said stop.
    Stopped,
    /// The coordinator went away.
    CoordinatorGone,
}

/// Joins run `run_id` as a worker started by hand: says hello (again every
/// second) until the coordinator admits it, then works as [`run_worker`]
/// with the index, worker count and secret it was given. Waits up to
/// `join_timeout` for a coordinator.
pub fn join_and_run_worker(
    run_id: &str,
    join_timeout: Duration,
    orphan_timeout: Duration,
) -> Result<WorkerExit, IpcError> {
    let pid = std::process::id();
    let node = node(&worker_node_name(run_id, pid))?;
    let services = Services::open(&node, run_id, peers(), false)?;
    let nonce = u64::from(pid).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
    let began = Instant::now();
    let mut last_hello: Option<Instant> = None;
    loop {
        if last_hello.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
            services.result.send(&WorkerMsg::Hello { pid, nonce })?;
            last_hello = Some(Instant::now());
        }
        let mut batch: std::collections::VecDeque<CoordMsg> =
            services.coord.drain::<CoordMsg>("joining worker")?.into();
        while let Some(m) = batch.pop_front() {
            if let CoordMsg::Welcome {
                nonce: n,
                index,
                workers,
                secret,
            } = m
                && n == nonce
            {
                eprintln!("fuzzy-irl-worker: admitted as worker {index} of {workers}");
                // What came after the welcome (e.g. the prepare) is for us too.
                return serve(&services, run_id, index, secret, orphan_timeout, batch);
            }
        }
        if began.elapsed() > join_timeout {
            return Err(IpcError::Timeout {
                what: format!("a coordinator of run {run_id} to admit this worker"),
                seconds: join_timeout.as_secs_f64(),
            });
        }
        services.coord.wait(Duration::from_millis(100))?;
    }
}

/// Runs worker `index` of run `run_id` (whose starts carry `secret`) until
/// the coordinator stops it or disappears (no coordinator publisher for
/// `orphan_timeout`).
pub fn run_worker(
    run_id: &str,
    index: u32,
    secret: u64,
    orphan_timeout: Duration,
) -> Result<WorkerExit, IpcError> {
    let node = node(&worker_node_name(run_id, std::process::id()))?;
    let services = Services::open(&node, run_id, peers(), false)?;
    serve(
        &services,
        run_id,
        index,
        secret,
        orphan_timeout,
        Default::default(),
    )
}

/// The worker's loop over the coordinator's messages.
fn serve(
    services: &Services,
    run_id: &str,
    index: u32,
    secret: u64,
    orphan_timeout: Duration,
    mut inbox: std::collections::VecDeque<CoordMsg>,
) -> Result<WorkerExit, IpcError> {
    let who = format!("worker {index}");
    let mut cache: Option<(Config, EvaluatorKind, Evaluator)> = None;
    let mut pending: HashMap<(u32, u32, u32), Vec<Vec<u16>>> = HashMap::new();
    let mut watch = CoordinatorWatch::new(run_id, orphan_timeout);
    loop {
        inbox.extend(services.coord.drain::<CoordMsg>(&who)?);
        while let Some(m) = inbox.pop_front() {
            let start = match m {
                CoordMsg::Stop => return Ok(WorkerExit::Stopped),
                CoordMsg::Prepare { secret: s, .. } if s != secret => {
                    eprintln!("{who}: dropped a prepare without the run's secret");
                    continue;
                }
                CoordMsg::Prepare {
                    config, evaluator, ..
                } => {
                    match prepare(&mut cache, &config, evaluator) {
                        Ok(()) => services.result.send(&WorkerMsg::Ready { worker: index })?,
                        Err(e) => eprintln!("{who}: dropped an unusable prepare: {e}"),
                    }
                    continue;
                }
                CoordMsg::Start(start) if start.secret != secret => {
                    eprintln!(
                        "{who}: dropped a start of round {} without the run's secret",
                        start.round
                    );
                    continue;
                }
                CoordMsg::Start(start) => start,
                CoordMsg::Welcome { .. } => continue,
            };
            let began = Instant::now();
            let round = run_worker_round(
                services,
                &who,
                index,
                &start,
                &mut cache,
                &mut pending,
                &mut watch,
                &mut inbox,
            );
            let results = match round {
                Ok(r) => r,
                Err(IpcError::Setup(e)) => {
                    eprintln!(
                        "{who}: dropped an unusable start of round {}: {e}",
                        start.round
                    );
                    continue;
                }
                Err(IpcError::CoordinatorGone) => return Ok(WorkerExit::CoordinatorGone),
                Err(IpcError::Superseded) => continue,
                Err(e) => return Err(e),
            };
            // A worker given no island this round has nothing to say (a
            // late empty answer would only reach the next round, dropped).
            if !results.is_empty() {
                services.result.send(&WorkerMsg::Result(ResultMsg {
                    worker: index,
                    round: start.round,
                    digest: start.digest(),
                    compute_s: began.elapsed().as_secs_f64(),
                    results,
                }))?;
            }
        }
        if watch.gone() {
            return Ok(WorkerExit::CoordinatorGone);
        }
        services.coord.wait(Duration::from_millis(100))?;
    }
}

/// Builds (or keeps) the score tables for `config` and `evaluator`.
fn prepare(
    cache: &mut Option<(Config, EvaluatorKind, Evaluator)>,
    config: &Config,
    evaluator: EvaluatorKind,
) -> Result<(), IpcError> {
    let fresh = !matches!(cache, Some((c, k, _)) if c == config && *k == evaluator);
    if fresh {
        config
            .validate("<coordinator>")
            .map_err(|e| IpcError::Setup(e.to_string()))?;
        let problem = config.problem();
        let eval = Evaluator::build(&problem, config.delta, evaluator)
            .map_err(|e| IpcError::Setup(e.to_string()))?;
        *cache = Some((config.clone(), evaluator, eval));
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn run_worker_round(
    services: &Services,
    who: &str,
    index: u32,
    start: &StartMsg,
    cache: &mut Option<(Config, EvaluatorKind, Evaluator)>,
    pending: &mut HashMap<(u32, u32, u32), Vec<Vec<u16>>>,
    watch: &mut CoordinatorWatch,
    inbox: &mut std::collections::VecDeque<CoordMsg>,
) -> Result<Vec<IslandResult>, IpcError> {
    prepare(cache, &start.config, start.evaluator)?;
    let Some((config, _, eval)) = cache.as_ref() else {
        return Err(IpcError::Setup("no evaluator".into()));
    };
    if start.covered.len() != eval.examples().len() {
        return Err(IpcError::Setup(format!(
            "mask of {} examples for a problem of {}",
            start.covered.len(),
            eval.examples().len()
        )));
    }
    let k = config.islands.count as u32;
    if start.workers.len() != k as usize {
        return Err(IpcError::Setup(
            "island assignment does not match the island count".into(),
        ));
    }
    let mine: Vec<u32> = (0..k)
        .filter(|&i| start.workers[i as usize] == index)
        .collect();
    pending.retain(|&(round, _, _), _| round >= start.round);
    let view = eval.view(&start.covered);
    let spec = RoundSpec {
        seed: config.seed,
        round: start.round,
        view: &view,
        ga: &config.ga,
        islands: &config.islands,
    };
    let layout = eval.layout().clone();
    let round = start.round;
    let tag = start.digest();
    let exchange = |generation: u32, out: Vec<Emigrants>| -> Result<Vec<Emigrants>, IpcError> {
        let mut incoming = Vec::new();
        for (from, genomes) in out {
            let to = (from + 1) % k;
            if mine.contains(&to) {
                incoming.push((to, genomes));
            } else {
                services.migrate.send(&Migration {
                    round,
                    generation,
                    from,
                    to,
                    tag,
                    genomes,
                })?;
            }
        }
        // Wait for the migrants of local islands whose neighbour is remote.
        let needed: Vec<u32> = mine
            .iter()
            .copied()
            .filter(|to| !mine.contains(&((to + k - 1) % k)))
            .collect();
        let began = Instant::now();
        loop {
            for m in services.migrate.drain::<Migration>(who)? {
                let plausible = m.round >= round
                    && m.to < k
                    && (m.round > round || m.tag == tag)
                    && m.from == (m.to + k - 1) % k
                    && m.genomes.len() <= config.ga.population
                    && m.genomes.iter().all(|g| layout.is_valid(g));
                if plausible {
                    pending.insert((m.round, m.generation, m.to), m.genomes);
                } else {
                    eprintln!(
                        "{who}: dropped an implausible migration (round {}, island {} -> {})",
                        m.round, m.from, m.to
                    );
                }
            }
            if needed
                .iter()
                .all(|to| pending.contains_key(&(round, generation, *to)))
            {
                break;
            }
            if watch.gone() {
                return Err(IpcError::CoordinatorGone);
            }
            // A new start (a worker died and islands moved) or a stop ends this round.
            inbox.extend(services.coord.drain::<CoordMsg>(who)?);
            if inbox.iter().any(|m| {
                matches!(m, CoordMsg::Stop)
                    || matches!(m, CoordMsg::Start(s) if s.secret == start.secret)
            }) {
                return Err(IpcError::Superseded);
            }
            if began.elapsed() > Duration::from_secs(600) {
                return Err(IpcError::Timeout {
                    what: format!("migrants of round {round}, generation {generation}"),
                    seconds: 600.0,
                });
            }
            services.migrate.wait(Duration::from_millis(100))?;
        }
        for to in needed {
            if let Some(g) = pending.remove(&(round, generation, to)) {
                incoming.push((to, g));
            }
        }
        Ok(incoming)
    };
    run_islands(eval, spec, &mine, exchange)
}

/// Publishes `messages` raw byte strings on each of the run's channels, as
/// a misbehaving process would (for isolation tests and diagnostics). The
/// services must exist.
pub fn publish_raw(run_id: &str, messages: &[Vec<u8>]) -> Result<(), IpcError> {
    let node = node(&format!("fuzzy-irl-intruder-{run_id}"))?;
    let p = prefix(run_id);
    for name in ["coord", "migrate", "result"] {
        let ch = Channel::open(&node, &format!("{p}/{name}"), peers(), true, false)?;
        let (Some(publisher), Some(notifier)) = (&ch.publisher, &ch.notifier) else {
            continue;
        };
        for m in messages {
            let sample = publisher.loan_slice_uninit(m.len()).map_err(ice)?;
            sample.write_from_slice(m).send().map_err(ice)?;
            notifier.notify().map_err(ice)?;
        }
    }
    Ok(())
}
