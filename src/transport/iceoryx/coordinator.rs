//! The coordinator's side of the iceoryx2 transport: [`IceoryxTransport`]
//! sends each round's start, collects the workers' results, notices dead
//! workers and re-runs the round on the survivors.

use std::time::{Duration, Instant};

use iceoryx2::prelude::*;

use super::channel::{Services, node, peers};
use super::cleanup::{Cleanup, alive_node_names, clean_dead_nodes, worker_node_name};
use super::{IpcError, TransportError};
use crate::config::Config;
use crate::fitness::EvaluatorKind;
use crate::ga::archipelago::IslandResult;
use crate::transport::messages::{CoordMsg, StartMsg, WorkerMsg};
use crate::transport::{RoundStart, Transport};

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

    fn close(&mut self) -> Result<(), TransportError> {
        Ok(self.stop()?)
    }

    fn messaging_s_per_round(&self) -> Option<f64> {
        Some(self.messaging_per_round_s())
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
