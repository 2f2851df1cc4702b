//! The coordinator's side of the island model across processes:
//! [`RemoteTransport`] admits or waits for the workers and has them get
//! ready for the run's [`Workload`]. For learning it sends each round's
//! start, collects the results, notices dead workers and re-runs the round
//! on the survivors ([`RemoteTransport::run_learning_round`]; the library's
//! learning `Transport`); for a farmed job it hands out the
//! tasks of each batch as workers become free, and gives a dead worker's
//! share to the others (the farm's [`crate::farm::Workers`]).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use super::{Channel, CoordinatorLink, Every, RemoteError, WorkerId};
use crate::farm::Payload;
use crate::messages::{CoordMsg, PROTOCOL, StartMsg, WorkerMsg, Workload};

mod pool;
pub use pool::POINT_STALL_FLOOR;

/// The coordinator's side: runs rounds on worker processes reached
/// through `L`.
#[derive(Debug)]
pub struct RemoteTransport<L> {
    link: L,
    workload: Workload,
    /// [`Workload::digest`], computed once (the job can be large).
    workload_digest: u64,
    /// The digest of the workload every live worker said it is ready for.
    ready_for: Option<u64>,
    workers: u32,
    /// Threads of each worker, from its ready.
    threads: Vec<u32>,
    /// Evaluation batches sent (refining).
    batches: u64,
    secret: u64,
    round_timeout: Duration,
    rounds: u64,
    messaging_s: f64,
    dead: Vec<bool>,
    /// Since when each worker's process has been seen stopped.
    stopped_since: Vec<Option<Instant>>,
    ids: Vec<WorkerId>,
    tables_file: Option<String>,
    tables: Option<Vec<u8>>,
    /// When a round (or a worker's share of a batch) is taken for stalled.
    stall: StallWatch,
    /// The stall floor of a study's points ([`POINT_STALL_FLOOR`] unless
    /// set).
    point_stall_floor: Duration,
    /// Stop signals are left to this transport's loops while it lives.
    _graceful: crate::interrupt::Graceful,
}

/// When a round, or a worker's share of a refining batch, has gone so long
/// without its answer that a message is taken for lost even though no
/// link went down and no worker died (a loss nothing reported): the
/// round's start, or the share, is sent again.
///
/// The `n`-th resend of one round waits `max(floor, FACTOR × the slowest
/// answer so far) × 2^n`: rounds of one run cost about the same, so a
/// round eight times slower than any before has lost something. A resent
/// start has the first one's digest, and a worker given a start it
/// already has sends again what it sent for it (its migrants so far, its
/// result if done) and goes on, so a resend for a round that was merely
/// slow (the first, which has no history, or one on a loaded host) costs
/// messages, not work; the doubling bounds those. A resent share is
/// driven again (shares are small). Whatever happens, the answer is the
/// same: a round's work is a function of (seed, round, island, mask).
#[derive(Debug, Clone, Copy)]
struct StallWatch {
    floor: Duration,
    /// [`STALL_FACTOR`] (tests set 0, so that only the floor counts).
    factor: u32,
    /// The slowest round (or share) answered so far.
    slowest: Duration,
}

/// See [`StallWatch`]: a round is never taken for stalled sooner.
pub const STALL_FLOOR: Duration = Duration::from_secs(5);

/// See [`StallWatch`]: how many times the slowest answer so far a round
/// may take before it is sent again.
pub const STALL_FACTOR: u32 = 8;

impl StallWatch {
    /// How long the `resends`-th attempt may go without its answer.
    fn deadline(&self, resends: u32) -> Duration {
        self.floor.max(self.slowest * self.factor) * 2u32.saturating_pow(resends.min(16))
    }

    /// Records an answer that took `took`.
    fn answered(&mut self, took: Duration) {
        self.slowest = self.slowest.max(took);
    }
}

/// How long [`RemoteTransport::prepare_workers`] waits for every worker's
/// ready before it sends the prepare again.
pub const PREPARE_RESEND: Duration = Duration::from_secs(2);

/// A worker whose process stays stopped (SIGSTOP, a debugger) this long is
/// taken for dead: its islands or rule bases go to the others, and it is
/// told so ([`CoordMsg::Dismiss`]); whatever it sends after waking is
/// refused.
pub const STOPPED_LIMIT: Duration = Duration::from_secs(2);

/// How often the coordinator's loops look at the workers' processes and
/// links: a death sends no message (and a link that went down and came
/// back may have lost some), so these are looked at, not waited for.
pub const LIVENESS_CHECK: Duration = Duration::from_millis(200);

impl<L: CoordinatorLink> RemoteTransport<L> {
    /// The coordinator of a run of `workers` workers over `link` working
    /// on `workload`; its messages carry `secret`.
    pub fn new(link: L, workers: u32, workload: Workload, secret: u64) -> Self {
        Self {
            link,
            workload_digest: workload.digest(),
            ready_for: None,
            workload,
            workers,
            threads: vec![1; workers as usize],
            batches: 0,
            secret,
            round_timeout: Duration::from_secs(600),
            rounds: 0,
            messaging_s: 0.0,
            dead: vec![false; workers as usize],
            stopped_since: vec![None; workers as usize],
            ids: Vec::new(),
            tables_file: None,
            tables: None,
            stall: StallWatch {
                floor: STALL_FLOOR,
                factor: STALL_FACTOR,
                slowest: Duration::ZERO,
            },
            point_stall_floor: POINT_STALL_FLOOR,
            _graceful: crate::interrupt::Graceful::enter(),
        }
    }

    /// Waits for a message on the result channel until `until` at the
    /// latest (a loop's next check or deadline), unless a stop was asked
    /// for (then [`RemoteError::Interrupted`]): every wait of the
    /// coordinator's loops. The backends' waits are a crossbeam `select!`
    /// over the arrivals, the stop signal and `after` the time left
    /// ([`super::select_arrival`]), so a loop wakes when a message comes,
    /// at a stop, or when something of its own is due, never to poll.
    fn await_results(&self, until: Instant) -> Result<(), RemoteError> {
        if crate::interrupt::requested() {
            return Err(RemoteError::Interrupted);
        }
        let left = until.saturating_duration_since(Instant::now());
        self.link.wait(Channel::Result, left)?;
        if crate::interrupt::requested() {
            return Err(RemoteError::Interrupted);
        }
        Ok(())
    }

    /// Sets the least time a round, a share or a study's point goes
    /// without its answer before it is sent again ([`STALL_FLOOR`], for
    /// points [`POINT_STALL_FLOOR`], unless set; see [`StallWatch`]).
    pub fn set_stall_floor(&mut self, floor: Duration) {
        self.stall.floor = floor;
        self.point_stall_floor = floor;
    }

    /// Takes a round or share for stalled after the floor alone, however
    /// slow earlier ones were (tests of resends of work still under way,
    /// over the `memory` backend).
    #[cfg(feature = "memory")]
    pub fn stall_on_floor_alone(&mut self) {
        self.stall.factor = 0;
    }

    /// Names the file holding the score tables of a learning workload
    /// (see [`CoordMsg::Prepare`]), for the workers' prepare step.
    pub fn set_tables_file(&mut self, path: Option<String>) {
        self.tables_file = path;
    }

    /// Gives the bytes of the score tables of a learning workload, sent
    /// with the prepare for workers that cannot map the file (see
    /// [`CoordMsg::Prepare`]).
    pub fn set_tables_bytes(&mut self, bytes: Option<Vec<u8>>) {
        self.tables = bytes;
    }

    /// Gives the workers other work: the next [`Self::prepare_workers`]
    /// has them get ready for `workload` (a learning run after its
    /// measured table's build).
    pub fn set_workload(&mut self, workload: Workload) {
        self.workload_digest = workload.digest();
        self.workload = workload;
    }

    /// The backend's end of the channels.
    pub fn link(&self) -> &L {
        &self.link
    }

    /// Records the process ids of the workers started for this run (worker
    /// `i` is `pids[i]`), so their deaths can be noticed.
    pub fn set_worker_pids(&mut self, pids: Vec<u32>) {
        self.ids = pids
            .into_iter()
            .map(|pid| WorkerId { pid, nonce: None })
            .collect();
    }

    /// Admits `workers` workers started by hand: answers each new
    /// [`WorkerMsg::Hello`] with its index, until all have joined or
    /// `timeout` passes. Prints each admission.
    pub fn admit_workers(&mut self, timeout: Duration) -> Result<(), RemoteError> {
        let began = Instant::now();
        // A worker is known by the nonce of its hello (process ids repeat
        // across hosts); worker `i` is the `i`-th distinct nonce.
        let mut nonces: Vec<u64> = Vec::new();
        let mut pids: Vec<u32> = Vec::new();
        while pids.len() < self.workers as usize {
            for m in self
                .link
                .drain::<WorkerMsg>(Channel::Result, "coordinator")?
            {
                let WorkerMsg::Hello {
                    pid,
                    nonce,
                    protocol,
                } = m
                else {
                    continue;
                };
                if protocol != PROTOCOL {
                    return Err(RemoteError::Setup(format!(
                        "worker pid {pid} speaks protocol {protocol}, this coordinator {PROTOCOL}: start workers of the same build (--worker-bin)"
                    )));
                }
                let index = match nonces.iter().position(|&n| n == nonce) {
                    Some(i) => i as u32,
                    None if pids.len() < self.workers as usize => {
                        nonces.push(nonce);
                        pids.push(pid);
                        crate::say!("coordinator: worker {} is pid {pid}", pids.len() - 1);
                        (pids.len() - 1) as u32
                    }
                    None => continue,
                };
                self.link.send(
                    Channel::Coord,
                    &CoordMsg::Welcome {
                        nonce,
                        index,
                        workers: self.workers,
                        secret: self.secret,
                    },
                )?;
            }
            if pids.len() == self.workers as usize {
                break;
            }
            if began.elapsed() > timeout {
                return Err(RemoteError::Timeout {
                    what: format!("{} worker(s) to join ({} did)", self.workers, pids.len()),
                    seconds: timeout.as_secs_f64(),
                });
            }
            self.await_results(began + timeout)?;
        }
        self.ids = pids
            .into_iter()
            .zip(nonces)
            .map(|(pid, nonce)| WorkerId {
                pid,
                nonce: Some(nonce),
            })
            .collect();
        Ok(())
    }

    /// Workers listening on the run's services now.
    pub fn connected_workers(&self) -> usize {
        self.link.connected_workers()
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

    /// Has every worker get ready for the workload (build its score
    /// tables, or its refiner), and waits until all say they are ready (or
    /// `timeout` passes).
    ///
    /// The prepare is sent again every [`PREPARE_RESEND`] until then: a
    /// message can be lost on a link that has not settled (a subscriber
    /// not yet matched), and a worker answers a repeated prepare of the
    /// workload it holds at once.
    pub fn prepare_workers(&mut self, timeout: Duration) -> Result<(), RemoteError> {
        let prepare = CoordMsg::Prepare {
            workload: self.workload.clone(),
            secret: self.secret,
            tables_file: self.tables_file.clone(),
            tables: self.tables.clone(),
        };
        self.link.send(Channel::Coord, &prepare)?;
        crate::fault::stall_if_named("coordinator-prepare", None);
        let began = Instant::now();
        let mut ready = vec![false; self.workers as usize];
        let mut check = Every::new(LIVENESS_CHECK);
        let mut last_sent = Instant::now();
        loop {
            if last_sent.elapsed() >= PREPARE_RESEND {
                last_sent = Instant::now();
                self.link.send(Channel::Coord, &prepare)?;
            }
            for m in self
                .link
                .drain::<WorkerMsg>(Channel::Result, "coordinator")?
            {
                if let WorkerMsg::Ready { worker, threads } = m
                    && let Some(r) = ready.get_mut(worker as usize)
                {
                    *r = true;
                    self.threads[worker as usize] = threads.clamp(1, 256);
                }
            }
            // A worker that died while getting ready is not waited for: its
            // islands go to the others from the first round on.
            if check.due() {
                self.notice_dead_workers();
                if self.alive().is_empty() {
                    return Err(RemoteError::NoWorkers);
                }
            }
            if self.alive().iter().all(|&w| ready[w as usize]) {
                break;
            }
            if began.elapsed() > timeout {
                return Err(RemoteError::Timeout {
                    what: format!(
                        "the workers to build their score tables ({} of {} ready)",
                        ready.iter().filter(|r| **r).count(),
                        self.workers
                    ),
                    seconds: timeout.as_secs_f64(),
                });
            }
            let until = check
                .next()
                .min(last_sent + PREPARE_RESEND)
                .min(began + timeout);
            self.await_results(until)?;
        }
        self.ready_for = Some(self.workload_digest);
        Ok(())
    }

    /// Whether the workers said they are ready for the workload set now.
    pub fn prepared(&self) -> bool {
        self.ready_for == Some(self.workload_digest)
    }

    /// Tells every worker to exit.
    pub fn stop(&self) -> Result<(), RemoteError> {
        self.link.send(Channel::Coord, &CoordMsg::Stop)
    }
}

/// A learning round as the transport sees it: its number and its encoded
/// start ([`StartMsg::start`]).
#[derive(Debug, Clone, Copy)]
pub struct Round<'a> {
    /// The round's number.
    pub round: u32,
    /// What it starts from, encoded.
    pub start: &'a [u8],
}

impl<L: CoordinatorLink> RemoteTransport<L> {
    /// Runs learning round `start` on the workers (getting them ready for
    /// the learning workload first if they are not): island `i`'s encoded
    /// result at `i`. A worker that dies has its islands' share of the
    /// round run again on the others; a round with a message lost is sent
    /// again. Every island's work is a function of the workload and its
    /// start, so the answer is the same.
    pub fn run_learning_round(&mut self, start: Round<'_>) -> Result<Vec<Payload>, RemoteError> {
        let Workload::Learn { islands, .. } = &self.workload else {
            return Err(RemoteError::Setup(
                "a learning round on a run prepared for a farmed job".into(),
            ));
        };
        let k = *islands;
        if !self.prepared() {
            self.prepare_workers(Duration::from_secs(600))?;
        }
        let began = Instant::now();
        let mut compute_s = 0.0f64;
        if start.round > 0 {
            crate::fault::stall_if_named("coordinator-between-rounds", Some(start.round));
        }
        let (mut assignment, mut digest) = self.send_start(start)?;
        let mut losses = self.link.links_lost();
        crate::fault::stall_if_named("coordinator-mid-round", Some(start.round));
        let mut results: Vec<Option<Payload>> = vec![None; k as usize];
        let mut check = Every::new(LIVENESS_CHECK);
        let mut attempt = Instant::now();
        let mut resends = 0u32;
        while results.iter().any(Option::is_none) {
            compute_s =
                compute_s.max(self.take_results(start, (&assignment, digest), &mut results)?);
            if results.iter().all(Option::is_some) {
                break;
            }
            // The stall deadline (seconds) is looked at with the workers.
            if check.due() {
                let died = self.notice_dead_workers();
                let lost = self.link.links_lost() != losses;
                if lost && !died {
                    crate::say!(
                        "coordinator: a worker's link went down and came back in round {}; \
                         the round is sent again (what was in flight may be lost)",
                        start.round
                    );
                }
                if died || lost {
                    // Re-run the whole round on the survivors: every island's
                    // work is a function of (seed, round, island, mask), so the
                    // answer is the same.
                    (assignment, digest) = self.send_start(start)?;
                    losses = self.link.links_lost();
                    results = vec![None; k as usize];
                    attempt = Instant::now();
                } else if attempt.elapsed() >= self.stall.deadline(resends) {
                    let missing = results.iter().filter(|r| r.is_none()).count();
                    crate::say!(
                        "coordinator: round {} has gone {:.1} s without {missing} of its {k} \
                         results, with no link down and no worker dead; a message is taken \
                         for lost and the start is sent again (the workers repeat what they sent)",
                        start.round,
                        attempt.elapsed().as_secs_f64()
                    );
                    // The same assignment, so the same digest: the results
                    // in hand stay good, and late ones of the first
                    // attempt are as good as the new ones.
                    (assignment, digest) = self.send_start(start)?;
                    resends += 1;
                    attempt = Instant::now();
                }
            }
            if began.elapsed() > self.round_timeout {
                return Err(RemoteError::Timeout {
                    what: format!("the results of round {}", start.round),
                    seconds: self.round_timeout.as_secs_f64(),
                });
            }
            self.await_results(check.next().min(began + self.round_timeout))?;
        }
        self.rounds += 1;
        self.stall.answered(attempt.elapsed());
        self.messaging_s += (began.elapsed().as_secs_f64() - compute_s).max(0.0);
        Ok(results.into_iter().flatten().collect())
    }

    /// Takes the results of round `start` that came, each from the worker
    /// `assignment` gives its island and under the start's `digest`, into
    /// `results`; the longest `compute_s` among them.
    fn take_results(
        &mut self,
        start: Round<'_>,
        (assignment, digest): (&[u32], u64),
        results: &mut [Option<Payload>],
    ) -> Result<f64, RemoteError> {
        let k = results.len() as u32;
        let mut compute_s = 0.0f64;
        for m in self
            .link
            .drain::<WorkerMsg>(Channel::Result, "coordinator")?
        {
            let WorkerMsg::Result(m) = m else { continue };
            if self.refused(m.worker, "a result") {
                continue;
            }
            if m.round < start.round {
                // A late copy of a past round's result: a start sent
                // again has its workers send their results again.
                continue;
            }
            if m.round != start.round || m.digest != digest {
                crate::say!(
                    "coordinator: dropped a result of worker {} for another start (round {})",
                    m.worker,
                    m.round
                );
                continue;
            }
            compute_s = compute_s.max(m.compute_s);
            for (island, r) in m.results {
                if island < k && assignment[island as usize] == m.worker {
                    results[island as usize] = Some(r);
                } else {
                    crate::say!(
                        "coordinator: dropped a result for island {island} from worker {}",
                        m.worker
                    );
                }
            }
        }
        Ok(compute_s)
    }

    /// Sends the round's start with islands spread over the live workers;
    /// returns the assignment and the start's digest.
    fn send_start(&self, start: Round<'_>) -> Result<(Vec<u32>, u64), RemoteError> {
        let Workload::Learn { islands: k, .. } = self.workload else {
            return Err(RemoteError::Setup("not a learning run".into()));
        };
        let alive = self.alive();
        if alive.is_empty() {
            return Err(RemoteError::NoWorkers);
        }
        let workers: Vec<u32> = (0..k).map(|i| alive[i as usize % alive.len()]).collect();
        let msg = StartMsg {
            round: start.round,
            workload: self.workload_digest,
            start: Payload(start.start.to_vec()),
            workers: workers.clone(),
            secret: self.secret,
        };
        let digest = msg.digest();
        self.link
            .send(Channel::Coord, &CoordMsg::Start(Box::new(msg)))?;
        Ok((workers, digest))
    }

    /// The workers not known to be dead.
    fn alive(&self) -> Vec<u32> {
        (0..self.workers)
            .filter(|&w| !self.dead[w as usize])
            .collect()
    }

    /// Marks workers whose process is no longer alive, or has been stopped
    /// for [`STOPPED_LIMIT`], and dismisses them; true if one newly died.
    fn notice_dead_workers(&mut self) -> bool {
        let alive = self.link.workers_alive(&self.ids);
        let stopped = self.link.workers_stopped(&self.ids);
        let now = Instant::now();
        let mut newly = false;
        for w in 0..self.workers {
            let i = w as usize;
            if self.dead[i] {
                continue;
            }
            if stopped.get(i) == Some(&true) {
                let since = *self.stopped_since[i].get_or_insert(now);
                if now - since >= STOPPED_LIMIT {
                    crate::say!(
                        "coordinator: worker {w} has been stopped for {} s; taken for dead, its islands move to the others",
                        STOPPED_LIMIT.as_secs()
                    );
                    self.dead[i] = true;
                    newly = true;
                    self.dismiss(w);
                }
            } else {
                self.stopped_since[i] = None;
            }
            if !self.dead[i] && alive.get(i) == Some(&false) {
                crate::say!("coordinator: worker {w} is gone; its islands move to the others");
                self.dead[i] = true;
                newly = true;
            }
        }
        if newly {
            self.link.worker_died();
        }
        newly
    }

    /// Tells worker `w`, taken for dead, to exit (best effort: a process
    /// that is gone reads nothing).
    fn dismiss(&self, w: u32) {
        let m = CoordMsg::Dismiss {
            worker: w,
            secret: self.secret,
        };
        if let Err(e) = self.link.send(Channel::Coord, &m) {
            crate::say!("coordinator: could not dismiss worker {w}: {e}");
        }
    }

    /// True (and the worker dismissed again) if `w` was taken for dead:
    /// what it sends is refused.
    fn refused(&self, w: u32, what: &str) -> bool {
        if self.dead.get(w as usize) != Some(&true) {
            return false;
        }
        crate::say!("coordinator: refused {what} of worker {w}, taken for dead; dismissed it");
        self.dismiss(w);
        true
    }
}
