//! The coordinator's side of the island model across processes:
//! [`RemoteTransport`] admits or waits for the workers, has them build
//! their score tables, sends each round's start, collects the results,
//! notices dead workers and re-runs the round on the survivors.

use std::time::{Duration, Instant};

use super::{Channel, CoordinatorLink, RemoteError};
use crate::config::Config;
use crate::fitness::EvaluatorKind;
use crate::ga::archipelago::IslandResult;
use crate::transport::messages::{CoordMsg, StartMsg, WorkerMsg};
use crate::transport::{RoundStart, Transport, TransportError};

/// The coordinator's side: runs rounds on worker processes reached
/// through `L`.
#[derive(Debug)]
pub struct RemoteTransport<L> {
    link: L,
    config: Config,
    evaluator: EvaluatorKind,
    workers: u32,
    secret: u64,
    round_timeout: Duration,
    rounds: u64,
    messaging_s: f64,
    dead: Vec<bool>,
    pids: Vec<u32>,
}

impl<L: CoordinatorLink> RemoteTransport<L> {
    /// The coordinator of a run of `workers` workers over `link`; the
    /// starts carry `secret`.
    pub fn new(
        link: L,
        workers: u32,
        config: Config,
        evaluator: EvaluatorKind,
        secret: u64,
    ) -> Self {
        Self {
            link,
            config,
            evaluator,
            workers,
            secret,
            round_timeout: Duration::from_secs(600),
            rounds: 0,
            messaging_s: 0.0,
            dead: vec![false; workers as usize],
            pids: Vec::new(),
        }
    }

    /// The backend's end of the channels.
    pub fn link(&self) -> &L {
        &self.link
    }

    /// Records the process ids of the workers started for this run (worker
    /// `i` is `pids[i]`), so their deaths can be noticed.
    pub fn set_worker_pids(&mut self, pids: Vec<u32>) {
        self.pids = pids;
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
                let WorkerMsg::Hello { pid, nonce } = m else {
                    continue;
                };
                let index = match nonces.iter().position(|&n| n == nonce) {
                    Some(i) => i as u32,
                    None if pids.len() < self.workers as usize => {
                        nonces.push(nonce);
                        pids.push(pid);
                        eprintln!("coordinator: worker {} is pid {pid}", pids.len() - 1);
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
            self.link
                .wait(Channel::Result, Duration::from_millis(100))?;
        }
        self.pids = pids;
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

    /// Has every worker build its score tables, and waits until all say
    /// they are ready (or `timeout` passes).
    pub fn prepare_workers(&self, timeout: Duration) -> Result<(), RemoteError> {
        self.link.send(
            Channel::Coord,
            &CoordMsg::Prepare {
                config: self.config.clone(),
                evaluator: self.evaluator,
                secret: self.secret,
            },
        )?;
        let began = Instant::now();
        let mut ready = vec![false; self.workers as usize];
        while ready.iter().any(|r| !r) {
            for m in self
                .link
                .drain::<WorkerMsg>(Channel::Result, "coordinator")?
            {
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
                return Err(RemoteError::Timeout {
                    what: format!(
                        "the workers to build their score tables ({} of {} ready)",
                        ready.iter().filter(|r| **r).count(),
                        self.workers
                    ),
                    seconds: timeout.as_secs_f64(),
                });
            }
            self.link
                .wait(Channel::Result, Duration::from_millis(100))?;
        }
        Ok(())
    }

    /// Tells every worker to exit.
    pub fn stop(&self) -> Result<(), RemoteError> {
        self.link.send(Channel::Coord, &CoordMsg::Stop)
    }
}

impl<L: CoordinatorLink> Transport for RemoteTransport<L> {
    fn run_round(&mut self, start: &RoundStart) -> Result<Vec<IslandResult>, TransportError> {
        let k = self.config.islands.count as u32;
        let began = Instant::now();
        let mut compute_s = 0.0f64;
        let (mut assignment, mut digest) = self.send_start(start)?;
        let mut results: Vec<Option<IslandResult>> = vec![None; k as usize];
        let mut last_check = Instant::now();
        while results.iter().any(Option::is_none) {
            for m in self
                .link
                .drain::<WorkerMsg>(Channel::Result, "coordinator")?
            {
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
                return Err(RemoteError::Timeout {
                    what: format!("the results of round {}", start.round),
                    seconds: self.round_timeout.as_secs_f64(),
                }
                .into());
            }
            self.link
                .wait(Channel::Result, Duration::from_millis(100))?;
        }
        self.rounds += 1;
        self.messaging_s += (began.elapsed().as_secs_f64() - compute_s).max(0.0);
        Ok(results.into_iter().flatten().collect())
    }

    fn close(&mut self) -> Result<(), TransportError> {
        Ok(self.stop()?)
    }

    fn messaging_s_per_round(&self) -> Option<f64> {
        Some(self.messaging_per_round_s())
    }
}

impl<L: CoordinatorLink> RemoteTransport<L> {
    /// Sends the round's start with islands spread over the live workers;
    /// returns the assignment and the start's digest.
    fn send_start(&self, start: &RoundStart) -> Result<(Vec<u32>, u64), RemoteError> {
        let k = self.config.islands.count as u32;
        let alive: Vec<u32> = (0..self.workers)
            .filter(|&w| !self.dead[w as usize])
            .collect();
        if alive.is_empty() {
            return Err(RemoteError::NoWorkers);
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
        self.link.send(Channel::Coord, &CoordMsg::Start(msg))?;
        Ok((workers, digest))
    }

    /// Marks workers whose process is no longer alive; true if one newly died.
    fn notice_dead_workers(&mut self) -> bool {
        let alive = self.link.workers_alive(&self.pids);
        let mut newly = false;
        for w in 0..self.workers {
            if !self.dead[w as usize] && alive.get(w as usize) == Some(&false) {
                eprintln!("coordinator: worker {w} is gone; its islands move to the others");
                self.dead[w as usize] = true;
                newly = true;
            }
        }
        if newly {
            self.link.worker_died();
        }
        newly
    }
}
