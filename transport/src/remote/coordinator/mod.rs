//! The coordinator's side of the island model across processes:
//! [`RemoteTransport`] admits or waits for the workers and has them get
//! ready for the run's [`Workload`]. For learning it sends each round's
//! start, collects the results, notices dead workers and re-runs the round
//! on the survivors ([`RemoteTransport::run_learning_round`]; the library's
//! learning `Transport`); for a farmed job it hands out the
//! tasks of each batch as workers become free, and gives a dead worker's
//! share to the others (the farm's [`crate::farm::Workers`], in `tasks`).
//! Who is in the run (ids, deaths, stops, threads, admission) is
//! `members`' [`Members`]; what they get ready for is [`Work`].

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use super::{Channel, CoordinatorLink, Every, RemoteError, WorkerId};
use crate::farm::Payload;
use crate::messages::{CoordMsg, StartMsg, WorkerMsg, Workload};

mod members;
mod tasks;
use members::Members;
pub use tasks::POINT_STALL_FLOOR;

/// The coordinator's side: runs rounds, and farms tasks, on worker
/// processes reached through `L`.
#[derive(Debug)]
pub struct RemoteTransport<L> {
    /// Who is in the run, over which link.
    members: Members<L>,
    /// What the workers are to get ready for, and whether they are.
    work: Work,
    /// When a round or a share is taken for lost.
    stall: StallWatch,
    /// Learning rounds run.
    rounds: u64,
    /// Their time outside the workers' computation, in all.
    messaging_s: f64,
    /// Batches of farmed tasks sent, counting up.
    batches: u64,
    /// Stop signals are left to this transport's loops while it lives.
    _graceful: crate::interrupt::Graceful,
}

/// What the workers of a run are to get ready for.
#[derive(Debug)]
struct Work {
    workload: Workload,
    /// [`Workload::digest`], computed once (the job can be large).
    digest: u64,
    /// The digest of the workload every live worker said it is ready for.
    ready_for: Option<u64>,
    /// A learning workload's score tables as a file on this host, and as
    /// bytes (see [`CoordMsg::Prepare`]).
    tables_file: Option<String>,
    tables: Option<Vec<u8>>,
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
    /// The floor of a study's points ([`POINT_STALL_FLOOR`] unless set).
    point_floor: Duration,
    /// The longest a round, or a batch of short tasks, may take.
    timeout: Duration,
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
            members: Members::new(link, workers, secret),
            work: Work {
                digest: workload.digest(),
                workload,
                ready_for: None,
                tables_file: None,
                tables: None,
            },
            stall: StallWatch {
                floor: STALL_FLOOR,
                point_floor: POINT_STALL_FLOOR,
                timeout: Duration::from_secs(600),
                factor: STALL_FACTOR,
                slowest: Duration::ZERO,
            },
            rounds: 0,
            messaging_s: 0.0,
            batches: 0,
            _graceful: crate::interrupt::Graceful::enter(),
        }
    }

    /// Sets the least time a round, a share or a study's point goes
    /// without its answer before it is sent again ([`STALL_FLOOR`], for
    /// points [`POINT_STALL_FLOOR`], unless set; see [`StallWatch`]).
    pub fn set_stall_floor(&mut self, floor: Duration) {
        self.stall.floor = floor;
        self.stall.point_floor = floor;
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
        self.work.tables_file = path;
    }

    /// Gives the bytes of the score tables of a learning workload, sent
    /// with the prepare for workers that cannot map the file (see
    /// [`CoordMsg::Prepare`]).
    pub fn set_tables_bytes(&mut self, bytes: Option<Vec<u8>>) {
        self.work.tables = bytes;
    }

    /// Gives the workers other work: the next [`Self::prepare_workers`]
    /// has them get ready for `workload` (a learning run after its
    /// measured table's build).
    pub fn set_workload(&mut self, workload: Workload) {
        self.work.digest = workload.digest();
        self.work.workload = workload;
    }

    /// The backend's end of the channels.
    pub fn link(&self) -> &L {
        &self.members.link
    }

    /// Records the process ids of the workers started for this run (worker
    /// `i` is `pids[i]`), so their deaths can be noticed.
    pub fn set_worker_pids(&mut self, pids: Vec<u32>) {
        self.members.ids = pids
            .into_iter()
            .map(|pid| WorkerId { pid, nonce: None })
            .collect();
    }

    /// Admits `workers` workers started by hand: answers each new
    /// [`WorkerMsg::Hello`] with its index, until all have joined or
    /// `timeout` passes. Prints each admission.
    pub fn admit_workers(&mut self, timeout: Duration) -> Result<(), RemoteError> {
        self.members.admit(timeout)
    }

    /// Workers listening on the run's services now.
    pub fn connected_workers(&self) -> usize {
        self.members.link.connected_workers()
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
            workload: self.work.workload.clone(),
            secret: self.members.secret,
            tables_file: self.work.tables_file.clone(),
            tables: self.work.tables.clone(),
        };
        self.members.link.send(Channel::Coord, &prepare)?;
        crate::fault::stall_if_named("coordinator-prepare", None);
        let began = Instant::now();
        let mut ready = vec![false; self.members.workers as usize];
        let mut check = Every::new(LIVENESS_CHECK);
        let mut last_sent = Instant::now();
        loop {
            if last_sent.elapsed() >= PREPARE_RESEND {
                last_sent = Instant::now();
                self.members.link.send(Channel::Coord, &prepare)?;
            }
            for m in self
                .members
                .link
                .drain::<WorkerMsg>(Channel::Result, "coordinator")?
            {
                if let WorkerMsg::Ready { worker, threads } = m
                    && let Some(r) = ready.get_mut(worker as usize)
                {
                    *r = true;
                    self.members.threads[worker as usize] = threads.clamp(1, 256);
                }
            }
            // A worker that died while getting ready is not waited for: its
            // islands go to the others from the first round on.
            if check.due() {
                self.members.notice_dead_workers();
                if self.members.alive().is_empty() {
                    return Err(RemoteError::NoWorkers);
                }
            }
            if self.members.alive().iter().all(|&w| ready[w as usize]) {
                break;
            }
            if began.elapsed() > timeout {
                return Err(RemoteError::Timeout {
                    what: format!(
                        "the workers to build their score tables ({} of {} ready)",
                        ready.iter().filter(|r| **r).count(),
                        self.members.workers
                    ),
                    seconds: timeout.as_secs_f64(),
                });
            }
            let until = check
                .next()
                .min(last_sent + PREPARE_RESEND)
                .min(began + timeout);
            self.members.await_results(until)?;
        }
        self.work.ready_for = Some(self.work.digest);
        Ok(())
    }

    /// Whether the workers said they are ready for the workload set now.
    pub fn prepared(&self) -> bool {
        self.work.ready_for == Some(self.work.digest)
    }

    /// Tells every worker to exit.
    pub fn stop(&self) -> Result<(), RemoteError> {
        self.members.link.send(Channel::Coord, &CoordMsg::Stop)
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
        let Workload::Learn { islands, .. } = &self.work.workload else {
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
        let mut losses = self.members.link.links_lost();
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
                let died = self.members.notice_dead_workers();
                let lost = self.members.link.links_lost() != losses;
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
                    losses = self.members.link.links_lost();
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
            if began.elapsed() > self.stall.timeout {
                return Err(RemoteError::Timeout {
                    what: format!("the results of round {}", start.round),
                    seconds: self.stall.timeout.as_secs_f64(),
                });
            }
            self.members
                .await_results(check.next().min(began + self.stall.timeout))?;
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
            .members
            .link
            .drain::<WorkerMsg>(Channel::Result, "coordinator")?
        {
            let WorkerMsg::Result(m) = m else { continue };
            if self.members.refused(m.worker, "a result") {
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
        let Workload::Learn { islands: k, .. } = self.work.workload else {
            return Err(RemoteError::Setup("not a learning run".into()));
        };
        let alive = self.members.alive();
        if alive.is_empty() {
            return Err(RemoteError::NoWorkers);
        }
        let workers: Vec<u32> = (0..k).map(|i| alive[i as usize % alive.len()]).collect();
        let msg = StartMsg {
            round: start.round,
            workload: self.work.digest,
            start: Payload(start.start.to_vec()),
            workers: workers.clone(),
            secret: self.members.secret,
        };
        let digest = msg.digest();
        self.members
            .link
            .send(Channel::Coord, &CoordMsg::Start(Box::new(msg)))?;
        Ok((workers, digest))
    }
}
