//! Who is in a run, as its coordinator knows it ([`Members`]): each
//! worker's id, whether it is taken for dead, since when it has been seen
//! stopped, how many threads it has, and the link that reaches them all.

use std::time::{Duration, Instant};

use super::super::{Channel, CoordinatorLink, RemoteError, WorkerId};
use super::STOPPED_LIMIT;
use crate::messages::{CoordMsg, PROTOCOL, WorkerMsg};

/// The workers of a run, and the link to them.
#[derive(Debug)]
pub(super) struct Members<L> {
    /// The backend's end of the channels.
    pub(super) link: L,
    /// The run's secret, in every message to a worker.
    pub(super) secret: u64,
    /// How many workers the run has.
    pub(super) workers: u32,
    /// Who each is (once started or admitted).
    pub(super) ids: Vec<WorkerId>,
    /// Whether each is taken for dead.
    pub(super) dead: Vec<bool>,
    /// Since when each worker's process has been seen stopped.
    pub(super) stopped_since: Vec<Option<Instant>>,
    /// Threads of each worker, from its ready.
    pub(super) threads: Vec<u32>,
}

impl<L: CoordinatorLink> Members<L> {
    /// `workers` workers over `link`, none known yet.
    pub(super) fn new(link: L, workers: u32, secret: u64) -> Self {
        let n = workers as usize;
        Self {
            link,
            secret,
            workers,
            ids: Vec::new(),
            dead: vec![false; n],
            stopped_since: vec![None; n],
            threads: vec![1; n],
        }
    }

    /// Waits for a message on the result channel until `until` at the
    /// latest (a loop's next check or deadline), unless a stop was asked
    /// for (then [`RemoteError::Interrupted`]): every wait of the
    /// coordinator's loops. The backends' waits are a crossbeam `select!`
    /// over the arrivals, the stop signal and `after` the time left
    /// ([`super::select_arrival`]), so a loop wakes when a message comes,
    /// at a stop, or when something of its own is due, never to poll.
    pub(super) fn await_results(&self, until: Instant) -> Result<(), RemoteError> {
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

    /// The workers not known to be dead.
    pub(super) fn alive(&self) -> Vec<u32> {
        (0..self.workers)
            .filter(|&w| !self.dead[w as usize])
            .collect()
    }

    /// Marks workers whose process is no longer alive, or has been stopped
    /// for [`STOPPED_LIMIT`], and dismisses them; true if one newly died.
    pub(super) fn notice_dead_workers(&mut self) -> bool {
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
    pub(super) fn dismiss(&self, w: u32) {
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
    pub(super) fn refused(&self, w: u32, what: &str) -> bool {
        if self.dead.get(w as usize) != Some(&true) {
            return false;
        }
        crate::say!("coordinator: refused {what} of worker {w}, taken for dead; dismissed it");
        self.dismiss(w);
        true
    }

    /// Admits the workers started by hand: answers each new
    /// [`WorkerMsg::Hello`] of this build's protocol with its index, until
    /// all have joined or `timeout` passes. Prints each admission.
    pub(super) fn admit(&mut self, timeout: Duration) -> Result<(), RemoteError> {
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
}
