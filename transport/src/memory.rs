//! An in-memory backend: a coordinator and worker threads of one process
//! that share nothing but bytes on a [`Bus`], which can lose, repeat,
//! reorder and replay messages on demand. Any backend that carries bytes
//! faithfully keeps the promises the tests over this one pin (the
//! library's tests of learning, refining and studies on workers).
//! Compiled for this crate's tests and with the `memory` feature.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use crate::remote::worker::Skills;
use crate::remote::worker::{self, WorkerExit};
use crate::remote::{Channel, CoordinatorLink, Link, RemoteError, WorkerId, WorkerLink};

/// Waiting messages per (channel, endpoint); endpoint 0 is the coordinator.
pub type Queues = HashMap<(u8, usize), VecDeque<Vec<u8>>>;

/// A bus between a coordinator (endpoint 0) and its workers (endpoints
/// `1..=workers`), with the faults a test may ask of it.
#[derive(Debug, Default)]
pub struct Bus {
    pub queues: Mutex<Queues>,
    pub arrived: Condvar,
    pub workers: usize,
    /// A hostile network for migrants: each is delivered twice, ahead of
    /// those still waiting (reordered), together with a replay of a
    /// migrant sent long before (a past boundary or round).
    pub tamper_migrants: bool,
    /// Every migrant sent so far, when tampering.
    pub migrants_sent: Mutex<Vec<Vec<u8>>>,
    /// The first this many messages of the coordinator's channel never
    /// reach worker endpoint 1 (a message lost before a link settled).
    pub lose_first_coord: std::sync::atomic::AtomicUsize,
    /// The migrant message of this number (from 1; 0: none) is lost, as
    /// on a link that went down and came back: counted in `losses`.
    pub lose_migrant: usize,
    /// The loss of `lose_migrant` leaves no trace: no link event is
    /// counted (a loss nothing reported), so only the coordinator's stall
    /// watch can see it.
    pub lose_silently: bool,
    /// The coordinator's message of this number on its channel (from 1;
    /// 0: none) never reaches worker endpoint 1, and nothing reports it.
    pub lose_coord_at: usize,
    /// The message of this number on the results channel (from 1; 0:
    /// none: the readies count) is lost, and nothing reports it.
    pub lose_result_at: usize,
    /// Messages sent on the results channel so far.
    pub result_sends: std::sync::atomic::AtomicUsize,
    /// Least stall before a round is sent again (see
    /// `RemoteTransport::set_stall_floor`); zero: the default.
    pub stall_floor: Duration,
    /// Migrant messages sent so far.
    pub migrants: std::sync::atomic::AtomicUsize,
    /// Links lost so far (see [`CoordinatorLink::links_lost`]).
    pub losses: std::sync::atomic::AtomicU64,
    /// The coordinator's waits for results that ran out their timeout
    /// (nothing came).
    pub coordinator_timeouts: std::sync::atomic::AtomicUsize,
    /// Messages the coordinator sent on its channel (the prepare, every
    /// rule-base share, the stop).
    pub coord_sends: std::sync::atomic::AtomicUsize,
}

/// One endpoint of a [`Bus`].
#[derive(Debug, Clone)]
pub struct MemoryLink {
    /// The bus.
    pub bus: Arc<Bus>,
    /// The endpoint: 0 is the coordinator, `1..=workers` the workers.
    pub me: usize,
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
pub fn bus(workers: usize) -> Arc<Bus> {
    Arc::new(Bus {
        workers,
        ..Bus::default()
    })
}

/// Workers `0..n` serving endpoints `1..=n` of `bus` with `secret`, able
/// to do `skills`, on threads of scope `s`.
pub fn spawn_workers<'s>(
    s: &'s std::thread::Scope<'s, '_>,
    bus: &Arc<Bus>,
    n: usize,
    secret: u64,
    skills: Skills,
) -> Vec<std::thread::ScopedJoinHandle<'s, Result<WorkerExit, RemoteError>>> {
    (1..=n)
        .map(|me| {
            let l = endpoint(bus, me);
            s.spawn(move || {
                worker::serve(&l, me as u32 - 1, secret, Duration::from_secs(30), skills)
            })
        })
        .collect()
}

/// Joins `workers`, each of which must have been told to stop (panics
/// otherwise: this is for tests).
pub fn join_stopped(
    workers: Vec<std::thread::ScopedJoinHandle<'_, Result<WorkerExit, RemoteError>>>,
) {
    for w in workers {
        assert_eq!(w.join().unwrap().unwrap(), WorkerExit::Stopped);
    }
}

/// Endpoint `me` of `bus`.
pub fn endpoint(bus: &Arc<Bus>, me: usize) -> MemoryLink {
    MemoryLink {
        bus: Arc::clone(bus),
        me,
    }
}
