//! The worker's side of the island model across processes: join the run
//! (when started by hand), get ready for the run's workload (with its
//! [`Skills`]), then either run its islands of each learning round and
//! exchange migrants with the other workers, or run the shares of a
//! farmed job's tasks it is sent; exit when told or when the coordinator
//! is gone.

use std::collections::{HashMap, VecDeque};
use std::time::{Duration, Instant};

use super::rounds::{Emigrants, LearningKind, PreparedRounds, SharedTables};
use super::{Channel, Every, RemoteError, WorkerLink};
use crate::farm::{JobKinds, Payload, PreparedJob};
use crate::messages::{
    Answer, AnswersMsg, CoordMsg, Migration, ResultMsg, StartMsg, TasksMsg, WorkerMsg, Workload,
};

mod tasks;
use tasks::Answered;

/// How often a worker looks whether its coordinator is alive.
const WATCH_INTERVAL: Duration = Duration::from_millis(200);
/// How long a receiver blocks before it looks around again.
const POLL: Duration = Duration::from_millis(100);
/// Longest wait for the migrants of one boundary.
const MIGRANT_TIMEOUT: Duration = Duration::from_secs(600);

/// What a worker can get ready for: the farmed jobs by their kind, and
/// the learning rounds. The library's is `fuzzy_irl::jobs::SKILLS`.
#[derive(Debug, Clone, Copy)]
pub struct Skills {
    /// The farmed jobs.
    pub jobs: JobKinds,
    /// The learning rounds.
    pub learning: LearningKind,
}

/// How a worker ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorkerExit {
    /// The coordinator said stop.
    Stopped,
    /// The coordinator went away.
    CoordinatorGone,
    /// The coordinator took this worker for dead (it had been stopped or
    /// silent too long) and gave its islands to others.
    Dismissed,
}

/// Opens a worker's link with `open` (given how long it may wait for the
/// coordinator to be reachable; `None` if it never was, then `unreachable`
/// names what was awaited) and joins as [`join`] within what is left of
/// `join_timeout`.
pub fn open_and_join<L: WorkerLink>(
    open: impl FnOnce(Duration) -> Result<Option<L>, RemoteError>,
    run: &str,
    unreachable: &str,
    join_timeout: Duration,
    orphan_timeout: Duration,
    skills: Skills,
) -> Result<WorkerExit, RemoteError> {
    let began = Instant::now();
    let Some(link) = open(join_timeout)? else {
        return Err(RemoteError::Timeout {
            what: unreachable.to_string(),
            seconds: join_timeout.as_secs_f64(),
        });
    };
    let left = join_timeout.saturating_sub(began.elapsed());
    join(&link, run, left, orphan_timeout, skills)
}

/// Joins a run as a worker started by hand: says hello (again every
/// second) with this process's id until the coordinator admits it, then
/// works as [`serve`] with the index, worker count and secret it was
/// given. Waits up to `join_timeout` for a coordinator; `run` names the
/// run in messages.
pub fn join<L: WorkerLink>(
    link: &L,
    run: &str,
    join_timeout: Duration,
    orphan_timeout: Duration,
    skills: Skills,
) -> Result<WorkerExit, RemoteError> {
    let pid = std::process::id();
    let nonce = link.join_nonce().unwrap_or_else(|| join_nonce(pid));
    let began = Instant::now();
    let mut last_hello: Option<Instant> = None;
    crate::fault::stall_if_named("worker-hello", None);
    loop {
        if last_hello.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
            link.send(
                Channel::Result,
                &WorkerMsg::Hello {
                    pid,
                    nonce,
                    protocol: crate::messages::PROTOCOL,
                },
            )?;
            last_hello = Some(Instant::now());
        }
        let mut batch: VecDeque<CoordMsg> = link
            .drain::<CoordMsg>(Channel::Coord, "joining worker")?
            .into();
        while let Some(m) = batch.pop_front() {
            if let CoordMsg::Welcome {
                nonce: n,
                index,
                workers,
                secret,
            } = m
                && n == nonce
            {
                crate::say!("fuzzy-irl-worker: admitted as worker {index} of {workers}");
                // What came after the welcome (e.g. the prepare) is for us too.
                return Worker::new(link, (index, secret), orphan_timeout, skills, batch).serve();
            }
        }
        if began.elapsed() > join_timeout {
            return Err(RemoteError::NotAdmitted {
                run: run.to_string(),
                seconds: join_timeout.as_secs_f64(),
            });
        }
        link.wait(Channel::Coord, POLL)?;
    }
}

/// A number that tells this join apart from every other: the process id,
/// the time and a per-process count (several joins in one process, or the
/// same process id on two hosts, still differ).
pub(crate) fn join_nonce(pid: u32) -> u64 {
    use std::hash::{BuildHasher, Hasher};
    use std::sync::atomic::{AtomicU64, Ordering};
    static JOINS: AtomicU64 = AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u32(pid);
    h.write_u64(JOINS.fetch_add(1, Ordering::Relaxed));
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    h.finish()
}

/// Runs worker `index` (whose starts carry `secret`) until the coordinator
/// stops it or has not been seen alive for `orphan_timeout`; it can do
/// the work of `skills`.
pub fn serve<L: WorkerLink>(
    link: &L,
    index: u32,
    secret: u64,
    orphan_timeout: Duration,
    skills: Skills,
) -> Result<WorkerExit, RemoteError> {
    Worker::new(
        link,
        (index, secret),
        orphan_timeout,
        skills,
        VecDeque::new(),
    )
    .serve()
}

/// Watches whether the run's coordinator is alive, looking at most every
/// [`WATCH_INTERVAL`].
#[derive(Debug)]
struct CoordinatorWatch {
    last_alive: Instant,
    check: Every,
    orphan_timeout: Duration,
}

impl CoordinatorWatch {
    fn new(orphan_timeout: Duration) -> Self {
        Self {
            last_alive: Instant::now(),
            check: Every::new(WATCH_INTERVAL),
            orphan_timeout,
        }
    }

    /// True once the coordinator has not been seen alive for the timeout.
    fn gone(&mut self, link: &impl WorkerLink) -> bool {
        if self.check.due() && link.coordinator_alive() {
            self.last_alive = Instant::now();
        }
        self.last_alive.elapsed() > self.orphan_timeout
    }
}

/// Migrants received ahead of their boundary, by `(round, generation, to,
/// tag)`: the tag (the start's digest) is kept until the migrants are
/// used, so a plausible message with another tag that arrives first for a
/// later round never stands in for the genuine one.
type PendingMigrants = HashMap<(u32, u32, u32, u64), Vec<Vec<u16>>>;

/// Most migrant messages a worker keeps ahead of their boundary, per
/// island of the run (a flood of plausible ones is dropped beyond it).
const PENDING_PER_ISLAND: usize = 64;

/// One worker's state between the coordinator's messages.
struct Worker<'l, L> {
    link: &'l L,
    who: String,
    index: u32,
    secret: u64,
    /// What it can get ready for.
    skills: Skills,
    /// The prepared learning workload and its [`Workload::digest`].
    rounds: Option<(u64, Box<dyn PreparedRounds>)>,
    /// The prepared job and its [`Workload::digest`].
    job: Option<(u64, Box<dyn PreparedJob>)>,
    /// What this worker answered in the batch it last worked on.
    answered: Answered,
    pending: PendingMigrants,
    watch: CoordinatorWatch,
    inbox: VecDeque<CoordMsg>,
    /// What this worker sent for the start it last ran.
    said: Said,
}

/// What a worker has sent for one start (by its digest): its migrants so
/// far and, once the round is done, its result. A start that comes again
/// with the same digest (the coordinator took a message for lost) is
/// answered by sending all of it again, not by running the round again:
/// receivers drop what they already have, and whatever was lost arrives.
#[derive(Debug, Default)]
struct Said {
    digest: u64,
    migrants: Vec<Migration>,
    result: Option<ResultMsg>,
}

impl Said {
    /// Sends again everything said for the current start.
    fn again(&self, link: &impl WorkerLink) -> Result<(), RemoteError> {
        for m in &self.migrants {
            link.send(Channel::Migrate, m)?;
        }
        if let Some(r) = &self.result {
            link.send(Channel::Result, &WorkerMsg::Result(r.clone()))?;
        }
        Ok(())
    }
}

impl<'l, L: WorkerLink> Worker<'l, L> {
    fn new(
        link: &'l L,
        (index, secret): (u32, u64),
        orphan_timeout: Duration,
        skills: Skills,
        inbox: VecDeque<CoordMsg>,
    ) -> Self {
        crate::fault::mark_worker();
        Self {
            link,
            who: format!("worker {index}"),
            index,
            secret,
            skills,
            rounds: None,
            job: None,
            answered: Answered::default(),
            pending: HashMap::new(),
            watch: CoordinatorWatch::new(orphan_timeout),
            inbox,
            said: Said::default(),
        }
    }

    /// The loop over the coordinator's messages.
    fn serve(mut self) -> Result<WorkerExit, RemoteError> {
        loop {
            let fresh = self.link.drain::<CoordMsg>(Channel::Coord, &self.who)?;
            self.inbox.extend(fresh);
            while let Some(m) = self.inbox.pop_front() {
                if let Some(exit) = self.handle(m)? {
                    return Ok(exit);
                }
            }
            if self.watch.gone(self.link) {
                return Ok(WorkerExit::CoordinatorGone);
            }
            // Until a message, a stop, or the next look at the coordinator.
            let left = self
                .watch
                .check
                .next()
                .saturating_duration_since(Instant::now());
            self.link.wait(Channel::Coord, left)?;
        }
    }

    /// Acts on one message from the coordinator; `Some` ends the worker.
    fn handle(&mut self, m: CoordMsg) -> Result<Option<WorkerExit>, RemoteError> {
        let who = self.who.clone();
        let start = match m {
            CoordMsg::Stop => return Ok(Some(WorkerExit::Stopped)),
            CoordMsg::Prepare { secret, .. } if secret != self.secret => {
                crate::fault::crash_if_worker_drops();
                crate::say!("{who}: dropped a prepare without the run's secret");
                return Ok(None);
            }
            CoordMsg::Prepare {
                workload,
                tables_file,
                tables,
                ..
            } => {
                crate::fault::stall_if_named("worker-prepare", Some(self.index));
                let shared = SharedTables {
                    file: tables_file.as_deref().map(std::path::Path::new),
                    bytes: tables.as_deref(),
                };
                match self.prepare_workload(workload, shared) {
                    Ok(()) => self.link.send(
                        Channel::Result,
                        &WorkerMsg::Ready {
                            worker: self.index,
                            threads: rayon::current_num_threads() as u32,
                        },
                    )?,
                    Err(e) => crate::say!("{who}: dropped an unusable prepare: {e}"),
                }
                return Ok(None);
            }
            CoordMsg::Tasks(m) if m.worker != self.index => return Ok(None),
            CoordMsg::Tasks(m) if m.secret != self.secret => {
                crate::fault::crash_if_worker_drops();
                crate::say!("{who}: dropped tasks without the run's secret");
                return Ok(None);
            }
            CoordMsg::Tasks(m) => return self.do_tasks(&m),
            CoordMsg::Start(start) if start.secret != self.secret => {
                crate::fault::crash_if_worker_drops();
                crate::say!(
                    "{who}: dropped a start of round {} without the run's secret",
                    start.round
                );
                return Ok(None);
            }
            CoordMsg::Start(start) => start,
            CoordMsg::Welcome { .. } => return Ok(None),
            CoordMsg::Dismiss { worker, secret } => {
                if worker == self.index && secret == self.secret {
                    crate::say!(
                        "{who}: dismissed: the coordinator took this worker for dead (stopped or silent too long) and gave its islands to others"
                    );
                    return Ok(Some(WorkerExit::Dismissed));
                }
                return Ok(None);
            }
        };
        // The start's digest tags its migrants and its result.
        let digest = start.digest();
        if self.said.result.is_some() && digest == self.said.digest {
            // The round is done here: what was lost is in what it said.
            self.said.again(self.link)?;
            return Ok(None);
        }
        let began = Instant::now();
        let results = match self.run_round(&start, digest) {
            Ok(r) => r,
            Err(RemoteError::Setup(e)) => {
                crate::fault::crash_if_worker_drops();
                crate::say!(
                    "{who}: dropped an unusable start of round {}: {e}",
                    start.round
                );
                return Ok(None);
            }
            Err(RemoteError::CoordinatorGone) => return Ok(Some(WorkerExit::CoordinatorGone)),
            Err(RemoteError::Superseded) => return Ok(None),
            Err(e) => return Err(e),
        };
        // A worker given no island this round has nothing to say (a late
        // empty answer would only reach the next round, dropped).
        if !results.is_empty() {
            let result = ResultMsg {
                worker: self.index,
                round: start.round,
                digest,
                compute_s: began.elapsed().as_secs_f64(),
                results,
            };
            self.link
                .send(Channel::Result, &WorkerMsg::Result(result.clone()))?;
            self.said.result = Some(result);
            crate::fault::stall_if_named("worker-between-rounds", Some(self.index));
        }
        Ok(None)
    }

    /// Gets ready for `workload`: a learning run's (its score tables), or
    /// a farmed job's. A repeated prepare of what it holds: ready as it is.
    fn prepare_workload(
        &mut self,
        workload: Workload,
        tables: SharedTables<'_>,
    ) -> Result<(), RemoteError> {
        let digest = workload.digest();
        match workload {
            Workload::Learn { .. } if self.rounds.as_ref().is_some_and(|(d, _)| *d == digest) => {
                Ok(())
            }
            Workload::Learn { spec, .. } => {
                // The old tables go before the new ones are built.
                self.rounds = None;
                let prepared = (self.skills.learning)(&spec.0, tables, digest, &self.who)
                    .map_err(RemoteError::Setup)?;
                self.rounds = Some((digest, prepared));
                Ok(())
            }
            Workload::Job { .. } if self.job.as_ref().is_some_and(|(d, _)| *d == digest) => Ok(()),
            Workload::Job { kind, spec } => {
                let prepared = (self.skills.jobs)(&kind, &spec.0).map_err(RemoteError::Setup)?;
                self.job = Some((digest, prepared));
                Ok(())
            }
        }
    }

    /// Runs this worker's islands of the round `start` (of digest `tag`)
    /// describes: each one's encoded result.
    fn run_round(
        &mut self,
        start: &StartMsg,
        tag: u64,
    ) -> Result<Vec<(u32, Payload)>, RemoteError> {
        // The islands borrow the prepared workload while each migration
        // boundary needs `&mut self`: hold it outside `self` for the round.
        let Some((digest, rounds)) = self.rounds.take() else {
            return Err(RemoteError::Setup(
                "a round's start before its workload's prepare".into(),
            ));
        };
        let result = if digest == start.workload {
            self.run_islands(start, tag, rounds.as_ref())
        } else {
            Err(RemoteError::Setup(
                "a round of another workload than the one prepared".into(),
            ))
        };
        self.rounds = Some((digest, rounds));
        result
    }

    fn run_islands(
        &mut self,
        start: &StartMsg,
        tag: u64,
        rounds: &dyn PreparedRounds,
    ) -> Result<Vec<(u32, Payload)>, RemoteError> {
        let k = start.workers.len() as u32;
        let mine: Vec<u32> = (0..k)
            .filter(|&i| start.workers[i as usize] == self.index)
            .collect();
        // This round's migrants under another tag can never be used.
        self.pending.retain(|&(round, _, _, t), _| {
            round > start.round || (round == start.round && t == tag)
        });
        self.said = Said {
            digest: tag,
            ..Said::default()
        };
        let mut boundary = Boundary {
            start,
            k,
            rounds,
            mine: &mine,
            tag,
        };
        rounds.run(&start.start.0, k, &mine, &mut |generation, out| {
            boundary.exchange(self, generation, out)
        })
    }
}

/// The migration boundaries of one round on one worker.
struct Boundary<'a> {
    start: &'a StartMsg,
    /// The islands of the round.
    k: u32,
    rounds: &'a dyn PreparedRounds,
    mine: &'a [u32],
    tag: u64,
}

impl Boundary<'_> {
    fn k(&self) -> u32 {
        self.k
    }

    /// Routes the local islands' emigrants (to a local neighbour directly,
    /// to a remote one over [`Channel::Migrate`]) and returns the local
    /// islands' immigrants, waiting for those that come from other workers.
    fn exchange<L: WorkerLink>(
        &mut self,
        worker: &mut Worker<'_, L>,
        generation: u32,
        out: Vec<Emigrants>,
    ) -> Result<Vec<Emigrants>, RemoteError> {
        let k = self.k();
        let round = self.start.round;
        let mut incoming = Vec::new();
        for (from, genomes) in out {
            let to = (from + 1) % k;
            if self.mine.contains(&to) {
                incoming.push((to, genomes));
            } else {
                let m = Migration {
                    round,
                    generation,
                    from,
                    to,
                    tag: self.tag,
                    genomes,
                };
                worker.link.send(Channel::Migrate, &m)?;
                worker.said.migrants.push(m);
            }
        }
        // The local islands whose neighbour is remote.
        let needed: Vec<u32> = self
            .mine
            .iter()
            .copied()
            .filter(|to| !self.mine.contains(&((to + k - 1) % k)))
            .collect();
        self.await_migrants(worker, generation, &needed)?;
        for to in needed {
            if let Some(g) = worker.pending.remove(&(round, generation, to, self.tag)) {
                incoming.push((to, g));
            }
        }
        Ok(incoming)
    }

    /// Receives migrants until those of `needed` for this boundary are in;
    /// ends early when the coordinator is gone or starts anew.
    fn await_migrants<L: WorkerLink>(
        &self,
        worker: &mut Worker<'_, L>,
        generation: u32,
        needed: &[u32],
    ) -> Result<(), RemoteError> {
        let round = self.start.round;
        let began = Instant::now();
        loop {
            for m in worker
                .link
                .drain::<Migration>(Channel::Migrate, &worker.who)?
            {
                // This round's own migrants always have room; those kept
                // for the next round (whose tag is not known yet) are capped.
                let room = m.round == round
                    || worker.pending.len() < PENDING_PER_ISLAND * self.k() as usize;
                if self.plausible(&m) && room {
                    worker
                        .pending
                        .insert((m.round, m.generation, m.to, m.tag), m.genomes);
                } else {
                    crate::fault::crash_if_worker_drops();
                    crate::say!(
                        "{}: dropped an implausible migration (round {}, island {} -> {})",
                        worker.who,
                        m.round,
                        m.from,
                        m.to
                    );
                }
            }
            if needed.iter().all(|to| {
                worker
                    .pending
                    .contains_key(&(round, generation, *to, self.tag))
            }) {
                return Ok(());
            }
            if worker.watch.gone(worker.link) {
                return Err(RemoteError::CoordinatorGone);
            }
            // A new start (a worker died and islands moved) or a stop ends
            // this round; this round's start again (a message was taken for
            // lost) has this worker send again what it sent, and go on.
            let fresh = worker.link.drain::<CoordMsg>(Channel::Coord, &worker.who)?;
            worker.inbox.extend(fresh);
            let before = worker.inbox.len();
            worker.inbox.retain(|m| {
                !matches!(m, CoordMsg::Start(s)
                    if s.secret == self.start.secret && s.digest() == self.tag)
            });
            if worker.inbox.len() != before {
                worker.said.again(worker.link)?;
            }
            if worker.inbox.iter().any(|m| {
                matches!(m, CoordMsg::Stop)
                    || matches!(m, CoordMsg::Start(s) if s.secret == self.start.secret)
                    || matches!(m, CoordMsg::Dismiss { worker: w, secret }
                        if *w == worker.index && *secret == self.start.secret)
            }) {
                return Err(RemoteError::Superseded);
            }
            if began.elapsed() > MIGRANT_TIMEOUT {
                return Err(RemoteError::Timeout {
                    what: format!("migrants of round {round}, generation {generation}"),
                    seconds: MIGRANT_TIMEOUT.as_secs_f64(),
                });
            }
            worker.link.wait(Channel::Migrate, POLL)?;
        }
    }

    /// Whether a migration could belong to this run: a round not past, the
    /// ring's sender, this start's tag (for this round), well-formed genomes.
    fn plausible(&self, m: &Migration) -> bool {
        let k = self.k();
        let round = self.start.round;
        m.round >= round
            && m.to < k
            // The next round's migrants can come before its start does;
            // none from further ahead can be genuine.
            && m.round <= round.saturating_add(1)
            && (m.round > round || m.tag == self.tag)
            && m.from == (m.to + k - 1) % k
            && self.rounds.plausible(&m.genomes)
    }
}
