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

/// Waiting messages per (channel, endpoint); endpoint 0 is the coordinator.
type Queues = HashMap<(u8, usize), VecDeque<Vec<u8>>>;

#[derive(Debug, Default)]
struct Bus {
    queues: Mutex<Queues>,
    arrived: Condvar,
    workers: usize,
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
        let mut q = self.bus.queues.lock().unwrap();
        for e in to {
            q.entry((key(channel), e))
                .or_default()
                .push_back(bytes.to_vec());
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
        let _ = self
            .bus
            .arrived
            .wait_timeout_while(q, timeout, |q| {
                q.get(&(key(channel), self.me))
                    .is_none_or(VecDeque::is_empty)
            })
            .unwrap();
        Ok(())
    }
}

impl CoordinatorLink for MemoryLink {
    fn connected_workers(&self) -> usize {
        self.bus.workers
    }
    fn workers_alive(&self, pids: &[u32]) -> Vec<bool> {
        vec![true; pids.len()]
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
fn endpoint(bus: &Arc<Bus>, me: usize) -> MemoryLink {
    MemoryLink {
        bus: Arc::clone(bus),
        me,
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
    let mut config = small_config();
    config.islands.count = 3;
    config.islands.migration_interval = 10;
    let eval = Evaluator::build(&config.problem(), config.delta, EvaluatorKind::Grid).unwrap();
    let bus = bus(2);
    let secret = 0x5eed;
    let link = |me| endpoint(&bus, me);
    let reference = in_process(&eval, &config, 6);
    let exits = std::thread::scope(|s| {
        let workers: Vec<_> = (1..=2)
            .map(|me| {
                let l = link(me);
                s.spawn(move || worker::serve(&l, me as u32 - 1, secret, Duration::from_secs(30)))
            })
            .collect();
        let transport =
            RemoteTransport::new(link(0), 2, config.clone(), EvaluatorKind::Grid, secret);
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
                config,
                evaluator: EvaluatorKind::Grid,
                secret: 1,
            },
        )
        .unwrap();
    coordinator
        .send(Channel::Coord, &crate::transport::messages::CoordMsg::Stop)
        .unwrap();
    let exit = worker::serve(&worker_link, 0, 2, Duration::from_secs(30)).unwrap();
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
    let eval = Evaluator::build(&config.problem(), config.delta, EvaluatorKind::Scan).unwrap();
    let bus = bus(2);
    let link = |me| endpoint(&bus, me);
    let reference = in_process(&eval, &config, 4);
    std::thread::scope(|s| {
        let workers: Vec<_> = (1..=2)
            .map(|me| {
                let l = link(me);
                s.spawn(move || {
                    worker::join(&l, "test", Duration::from_secs(60), Duration::from_secs(30))
                })
            })
            .collect();
        let mut transport =
            RemoteTransport::new(link(0), 2, config.clone(), EvaluatorKind::Scan, 7);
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
