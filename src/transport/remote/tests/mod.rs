//! The generic protocol over an in-memory backend: a coordinator and
//! worker threads that share nothing but bytes give the in-process answer,
//! so any backend that carries bytes faithfully keeps the same promise.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use super::*;
use crate::fitness::tests::small_config;
use crate::fitness::{Evaluator, EvaluatorKind};
use crate::irl::Learner;
use crate::transport::InProcess;
use crate::transport::messages::{WorkerMsg, Workload};

/// The jobs the test workers can do: the library's.
const JOBS: crate::farm::JobKinds = crate::jobs::prepare;

/// Waiting messages per (channel, endpoint); endpoint 0 is the coordinator.
type Queues = HashMap<(u8, usize), VecDeque<Vec<u8>>>;

#[derive(Debug, Default)]
struct Bus {
    queues: Mutex<Queues>,
    arrived: Condvar,
    workers: usize,
    /// A hostile network for migrants: each is delivered twice, ahead of
    /// those still waiting (reordered), together with a replay of a
    /// migrant sent long before (a past boundary or round).
    tamper_migrants: bool,
    /// Every migrant sent so far, when tampering.
    migrants_sent: Mutex<Vec<Vec<u8>>>,
    /// The first this many messages of the coordinator's channel never
    /// reach worker endpoint 1 (a message lost before a link settled).
    lose_first_coord: std::sync::atomic::AtomicUsize,
    /// The migrant message of this number (from 1; 0: none) is lost, as
    /// on a link that went down and came back: counted in `losses`.
    lose_migrant: usize,
    /// The loss of `lose_migrant` leaves no trace: no link event is
    /// counted (a loss nothing reported), so only the coordinator's stall
    /// watch can see it.
    lose_silently: bool,
    /// The coordinator's message of this number on its channel (from 1;
    /// 0: none) never reaches worker endpoint 1, and nothing reports it.
    lose_coord_at: usize,
    /// The message of this number on the results channel (from 1; 0:
    /// none: the readies count) is lost, and nothing reports it.
    lose_result_at: usize,
    /// Messages sent on the results channel so far.
    result_sends: std::sync::atomic::AtomicUsize,
    /// Least stall before a round is sent again (see
    /// `RemoteTransport::set_stall_floor`); zero: the default.
    stall_floor: Duration,
    /// Migrant messages sent so far.
    migrants: std::sync::atomic::AtomicUsize,
    /// Links lost so far (see [`CoordinatorLink::links_lost`]).
    losses: std::sync::atomic::AtomicU64,
    /// The coordinator's waits for results that ran out their timeout
    /// (nothing came).
    coordinator_timeouts: std::sync::atomic::AtomicUsize,
    /// Messages the coordinator sent on its channel (the prepare, every
    /// rule-base share, the stop).
    coord_sends: std::sync::atomic::AtomicUsize,
}

#[derive(Debug, Clone)]
struct MemoryLink {
    bus: Arc<Bus>,
    me: usize,
}

fn key(c: Channel) -> u8 {
    c as u8
}

impl Link for MemoryLink {
    fn send_bytes(&self, channel: Channel, bytes: &[u8]) -> Result<(), RemoteError> {
        // Coordinator and migrants go to every worker, results to the coordinator.
        let to: Vec<usize> = match channel {
            Channel::Coord | Channel::Migrate => (1..=self.bus.workers).collect(),
            Channel::Result => vec![0],
        };
        if channel == Channel::Result
            && self
                .bus
                .result_sends
                .fetch_add(1, std::sync::atomic::Ordering::SeqCst)
                + 1
                == self.bus.lose_result_at
        {
            return Ok(());
        }
        let mut lose_for_1 = false;
        if self.me == 0 && channel == Channel::Coord {
            let n = self
                .bus
                .coord_sends
                .fetch_add(1, std::sync::atomic::Ordering::SeqCst)
                + 1;
            lose_for_1 = n == self.bus.lose_coord_at;
        }
        if channel == Channel::Migrate
            && self
                .bus
                .migrants
                .fetch_add(1, std::sync::atomic::Ordering::SeqCst)
                + 1
                == self.bus.lose_migrant
        {
            if !self.bus.lose_silently {
                self.bus
                    .losses
                    .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            }
            return Ok(());
        }
        let mut q = self.bus.queues.lock().unwrap();
        if self.bus.tamper_migrants && channel == Channel::Migrate {
            let mut sent = self.bus.migrants_sent.lock().unwrap();
            let replayed = sent.len().checked_sub(7).map(|i| sent[i].clone());
            for e in to {
                let waiting = q.entry((key(channel), e)).or_default();
                waiting.push_front(bytes.to_vec());
                waiting.push_front(bytes.to_vec());
                waiting.extend(replayed.clone());
            }
            sent.push(bytes.to_vec());
        } else {
            for e in to {
                if lose_for_1 && e == 1 {
                    continue;
                }
                if channel == Channel::Coord
                    && e == 1
                    && self
                        .bus
                        .lose_first_coord
                        .fetch_update(
                            std::sync::atomic::Ordering::SeqCst,
                            std::sync::atomic::Ordering::SeqCst,
                            |n| n.checked_sub(1),
                        )
                        .is_ok()
                {
                    continue;
                }
                q.entry((key(channel), e))
                    .or_default()
                    .push_back(bytes.to_vec());
            }
        }
        self.bus.arrived.notify_all();
        Ok(())
    }

    fn receive_bytes(&self, channel: Channel) -> Result<Vec<Vec<u8>>, RemoteError> {
        let mut q = self.bus.queues.lock().unwrap();
        Ok(q.entry((key(channel), self.me))
            .or_default()
            .drain(..)
            .collect())
    }

    fn wait(&self, channel: Channel, timeout: Duration) -> Result<(), RemoteError> {
        let q = self.bus.queues.lock().unwrap();
        let (_queues, waited) = self
            .bus
            .arrived
            .wait_timeout_while(q, timeout, |q| {
                q.get(&(key(channel), self.me))
                    .is_none_or(VecDeque::is_empty)
            })
            .unwrap();
        if self.me == 0 && channel == Channel::Result && waited.timed_out() {
            self.bus
                .coordinator_timeouts
                .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        }
        Ok(())
    }
}

impl CoordinatorLink for MemoryLink {
    fn connected_workers(&self) -> usize {
        self.bus.workers
    }
    fn workers_alive(&self, workers: &[WorkerId]) -> Vec<bool> {
        vec![true; workers.len()]
    }
    fn links_lost(&self) -> u64 {
        self.bus.losses.load(std::sync::atomic::Ordering::SeqCst)
    }
}

impl WorkerLink for MemoryLink {
    fn coordinator_alive(&self) -> bool {
        true
    }
}

/// A bus between a coordinator (endpoint 0) and `workers` workers.
fn bus(workers: usize) -> Arc<Bus> {
    Arc::new(Bus {
        workers,
        ..Bus::default()
    })
}

/// Endpoint `me` of `bus`.
/// Workers `0..n` serving endpoints `1..=n` of `bus` with `secret`, on
/// threads of scope `s`.
fn spawn_workers<'s>(
    s: &'s std::thread::Scope<'s, '_>,
    bus: &Arc<Bus>,
    n: usize,
    secret: u64,
) -> Vec<std::thread::ScopedJoinHandle<'s, Result<WorkerExit, RemoteError>>> {
    (1..=n)
        .map(|me| {
            let l = endpoint(bus, me);
            s.spawn(move || worker::serve(&l, me as u32 - 1, secret, Duration::from_secs(30), JOBS))
        })
        .collect()
}

/// Joins `workers`, each of which must have been told to stop.
fn join_stopped(workers: Vec<std::thread::ScopedJoinHandle<'_, Result<WorkerExit, RemoteError>>>) {
    for w in workers {
        assert_eq!(w.join().unwrap().unwrap(), WorkerExit::Stopped);
    }
}

fn endpoint(bus: &Arc<Bus>, me: usize) -> MemoryLink {
    MemoryLink {
        bus: Arc::clone(bus),
        me,
    }
}

/// The learning workload of `config`.
fn learn(config: &crate::config::Config, evaluator: EvaluatorKind) -> Workload {
    Workload::Learn {
        config: Box::new(config.clone()),
        evaluator,
        measured: None,
    }
}

/// The state after `rules` rounds of the same run in this process.
fn in_process(
    eval: &Evaluator,
    config: &crate::config::Config,
    rules: usize,
) -> crate::irl::LearnState {
    let mut l = Learner::new(eval, InProcess::new(eval, config)).max_rules(Some(rules));
    l.run(|_| Ok(())).unwrap();
    l.into_state()
}

#[test]
fn workers_over_bytes_alone_give_the_in_process_rule_base() {
    learn_on_two_workers(bus(2), |_, _, _| {});
}

/// The prepare lost on its way to one worker: the coordinator sends it
/// again until every worker is ready, and the run goes on.
#[test]
fn a_lost_prepare_is_sent_again() {
    let lossy = Arc::new(Bus {
        workers: 2,
        lose_first_coord: 1.into(),
        ..Bus::default()
    });
    learn_on_two_workers(Arc::clone(&lossy), |_, _, _| {});
    assert_eq!(
        lossy
            .lose_first_coord
            .load(std::sync::atomic::Ordering::SeqCst),
        0
    );
}

/// A migrant lost on a link that went down and came back (the backend
/// counts the loss): the coordinator sends the round's start again, the
/// workers send again what they sent for it, and the rule base is the
/// in-process one.
#[test]
fn a_round_with_a_lost_migrant_is_sent_again() {
    let lossy = Arc::new(Bus {
        workers: 2,
        lose_migrant: 15,
        ..Bus::default()
    });
    learn_on_two_workers(Arc::clone(&lossy), |_, _, _| {});
    assert_eq!(lossy.losses.load(std::sync::atomic::Ordering::SeqCst), 1);
    assert!(lossy.migrants.load(std::sync::atomic::Ordering::SeqCst) > 15);
}

/// A migrant lost with no trace at all (no link event, every worker
/// alive): the round stalls, the coordinator's stall watch sends its start
/// again after its floor (short here), the workers send again what they
/// sent, and the rule base is the in-process one. Without the watch the
/// run waited for the 600 s round timeout. With a floor this short a slow
/// round may be sent again for nothing too: that must not change the
/// answer either.
#[test]
fn a_migrant_lost_without_a_trace_is_sent_again_after_a_stall() {
    let lossy = Arc::new(Bus {
        workers: 2,
        lose_migrant: 15,
        lose_silently: true,
        stall_floor: Duration::from_millis(300),
        ..Bus::default()
    });
    learn_on_two_workers(Arc::clone(&lossy), |_, _, _| {});
    assert_eq!(lossy.losses.load(std::sync::atomic::Ordering::SeqCst), 0);
    assert!(lossy.migrants.load(std::sync::atomic::Ordering::SeqCst) > 15);
}

/// A worker's result lost with no trace: the stall watch sends the start
/// again, the worker (done with the round) sends its result again, and the
/// rule base is the in-process one.
#[test]
fn a_result_lost_without_a_trace_is_sent_again_after_a_stall() {
    let lossy = Arc::new(Bus {
        workers: 2,
        // Two readies, then the results of rounds 0 and 1 in some order.
        lose_result_at: 5,
        stall_floor: Duration::from_millis(300),
        ..Bus::default()
    });
    learn_on_two_workers(Arc::clone(&lossy), |_, _, _| {});
    assert!(lossy.result_sends.load(std::sync::atomic::Ordering::SeqCst) > 5);
}

/// Every migrant duplicated, delivered ahead of those still waiting, and
/// followed by a replay of one sent seven migrants before (past boundaries
/// and, across round ends, past rounds): none is used twice or out of
/// place, and the rule base is the in-process one.
#[test]
fn duplicated_reordered_and_replayed_migrants_do_not_change_the_rule_base() {
    let hostile = Arc::new(Bus {
        workers: 2,
        tamper_migrants: true,
        ..Bus::default()
    });
    learn_on_two_workers(Arc::clone(&hostile), |_, _, _| {});
    let sent = hostile.migrants_sent.lock().unwrap();
    let rounds: std::collections::BTreeSet<u32> = sent
        .iter()
        .map(|b| {
            crate::transport::messages::decode::<crate::transport::messages::Migration>(b)
                .unwrap()
                .round
        })
        .collect();
    // Migrants crossed between the workers in several rounds, so replays
    // reached later rounds.
    assert!(
        sent.len() > 20 && rounds.len() > 2,
        "{} {rounds:?}",
        sent.len()
    );
}

/// Six rules of the small config with K = 3 over two workers on an
/// in-memory bus, after `before` (given an extra endpoint on the bus, the
/// config and the evaluator) has sent what it likes: the in-process rule
/// base, messaging measured, both workers stopped.
fn learn_on_two_workers(
    bus: Arc<Bus>,
    before: impl FnOnce(&MemoryLink, &crate::config::Config, &Evaluator),
) {
    let mut config = small_config();
    config.islands.count = 3;
    config.islands.migration_interval = 10;
    let eval = Evaluator::build(config.problem(), config.delta, EvaluatorKind::Grid).unwrap();
    let secret = 0x5eed;
    let link = |me| endpoint(&bus, me);
    let reference = in_process(&eval, &config, 6);
    before(&link(0), &config, &eval);
    let exits = std::thread::scope(|s| {
        let workers = spawn_workers(s, &bus, 2, secret);
        let mut transport =
            RemoteTransport::new(link(0), 2, learn(&config, EvaluatorKind::Grid), secret);
        if !bus.stall_floor.is_zero() {
            transport.set_stall_floor(bus.stall_floor);
        }
        transport.prepare_workers(Duration::from_secs(60)).unwrap();
        let mut l = Learner::new(&eval, transport).max_rules(Some(6));
        l.run(|_| Ok(())).unwrap();
        let (state, mut transport) = l.into_parts();
        assert_eq!(state, reference);
        assert!(crate::transport::Transport::messaging_s_per_round(&transport).is_some());
        crate::transport::Transport::close(&mut transport).unwrap();
        workers
            .into_iter()
            .map(|w| w.join().unwrap().unwrap())
            .collect::<Vec<_>>()
    });
    assert_eq!(exits, vec![WorkerExit::Stopped; 2]);
}

/// Forged migrants for every island, every boundary and the coming
/// rounds, sent before the run starts (so they arrive before the genuine
/// ones) with a tag no start has: none is used, and the rule base is the
/// in-process one.
#[test]
fn forged_migrants_for_later_rounds_are_never_used() {
    use crate::transport::messages::Migration;
    learn_on_two_workers(bus(2), |intruder, config, eval| {
        let k = config.islands.count as u32;
        let forged = eval.seed_genome(0);
        for round in 0..6 {
            for generation in (0..config.ga.generations).step_by(10) {
                for to in 0..k {
                    let m = Migration {
                        round,
                        generation,
                        from: (to + k - 1) % k,
                        to,
                        tag: 0x0bad,
                        genomes: vec![forged.clone(); 2],
                    };
                    intruder.send(Channel::Migrate, &m).unwrap();
                }
            }
        }
    });
}

#[test]
fn a_start_without_the_secret_is_dropped() {
    let config = small_config();
    let bus = bus(1);
    let coordinator = endpoint(&bus, 0);
    let worker_link = endpoint(&bus, 1);
    // A forged prepare (wrong secret), then the real stop.
    coordinator
        .send(
            Channel::Coord,
            &crate::transport::messages::CoordMsg::Prepare {
                workload: learn(&config, EvaluatorKind::Grid),
                secret: 1,
                tables_file: None,
                tables: None,
            },
        )
        .unwrap();
    coordinator
        .send(Channel::Coord, &crate::transport::messages::CoordMsg::Stop)
        .unwrap();
    let exit = worker::serve(&worker_link, 0, 2, Duration::from_secs(30), JOBS).unwrap();
    assert_eq!(exit, WorkerExit::Stopped);
    // The worker never said ready.
    assert!(
        coordinator
            .receive_bytes(Channel::Result)
            .unwrap()
            .is_empty()
    );
}

/// Workers started by hand join with a hello; two in one process (the
/// same process id, as two hosts may have) still get different indices.
#[test]
fn workers_that_join_by_hello_get_distinct_indices_and_the_same_answer() {
    let mut config = small_config();
    config.islands.count = 2;
    let eval = Evaluator::build(config.problem(), config.delta, EvaluatorKind::Scan).unwrap();
    let bus = bus(2);
    let link = |me| endpoint(&bus, me);
    let reference = in_process(&eval, &config, 4);
    std::thread::scope(|s| {
        let workers: Vec<_> = (1..=2)
            .map(|me| {
                let l = link(me);
                s.spawn(move || {
                    worker::join(
                        &l,
                        "test",
                        Duration::from_secs(60),
                        Duration::from_secs(30),
                        JOBS,
                    )
                })
            })
            .collect();
        let mut transport =
            RemoteTransport::new(link(0), 2, learn(&config, EvaluatorKind::Scan), 7);
        transport.admit_workers(Duration::from_secs(60)).unwrap();
        transport.prepare_workers(Duration::from_secs(60)).unwrap();
        let mut l = Learner::new(&eval, transport).max_rules(Some(4));
        l.run(|_| Ok(())).unwrap();
        let (state, mut transport) = l.into_parts();
        assert_eq!(state, reference);
        crate::transport::Transport::close(&mut transport).unwrap();
        for w in workers {
            assert_eq!(w.join().unwrap().unwrap(), WorkerExit::Stopped);
        }
    });
}

mod refine;
mod study;

/// A worker of another build (another protocol) is refused at its hello,
/// naming both protocols, instead of being waited for.
#[test]
fn a_worker_of_another_protocol_is_refused_at_its_hello() {
    let config = small_config();
    let bus = bus(1);
    let worker = endpoint(&bus, 1);
    let hello = WorkerMsg::Hello {
        pid: 77,
        nonce: 5,
        protocol: crate::transport::messages::PROTOCOL + 1,
    };
    worker.send(Channel::Result, &hello).unwrap();
    let mut transport =
        RemoteTransport::new(endpoint(&bus, 0), 1, learn(&config, EvaluatorKind::Scan), 7);
    let e = transport
        .admit_workers(Duration::from_secs(30))
        .unwrap_err()
        .to_string();
    assert!(e.contains("pid 77") && e.contains("protocol"), "{e}");
}
