//! The coordinator's side of the refine workload: each generation's rule
//! bases handed out to the workers in shares ([`Batch`]), answers taken as
//! they come, a dead or silent worker's share handed out again.

use super::*;

/// One generation's rule bases handed out to the workers: each free
/// worker gets as many as it has threads, the next as soon as it answers,
/// so a fast worker is never left waiting for a slow one's share.
struct Batch {
    /// Indices not yet handed out (or handed back by a dead worker).
    queue: VecDeque<u32>,
    /// Per worker, the indices it is driving.
    busy: Vec<Vec<u32>>,
    /// Per worker, when its share was sent and how often it has been
    /// sent again for a stall ([`StallWatch`]).
    sent: Vec<(Instant, u32)>,
    /// Per worker, every index it has been given in this batch (a late
    /// answer counts only for those).
    given: Vec<Vec<u32>>,
    /// The answers so far.
    out: Vec<Option<Objectives>>,
}

impl<L: CoordinatorLink> RemoteTransport<L> {
    /// Drives `genomes` on the workers; the objectives in order.
    fn evaluate_remote(&mut self, genomes: &[Candidate]) -> Result<Vec<Objectives>, RemoteError> {
        if !matches!(self.workload, Workload::Refine(_)) {
            return Err(RemoteError::Setup("not a refining run".into()));
        }
        let workload = self.workload_digest;
        self.batches += 1;
        let batch_id = self.batches;
        let began = Instant::now();
        let mut batch = Batch {
            queue: (0..genomes.len() as u32).collect(),
            busy: vec![Vec::new(); self.workers as usize],
            sent: vec![(began, 0); self.workers as usize],
            given: vec![Vec::new(); self.workers as usize],
            out: vec![None; genomes.len()],
        };
        let mut last_check = Instant::now();
        let mut losses = self.link.links_lost();
        loop {
            // Answers first, then the next shares: a worker that just
            // answered gets its next share now, not after the next wait
            // (which, with no other message coming, ran out its 100 ms:
            // a worker of one thread idled about as long as it drove).
            for m in self
                .link
                .drain::<WorkerMsg>(Channel::Result, "coordinator")?
            {
                if let WorkerMsg::Evaluated(m) = m
                    && !self.refused(m.worker, "objectives")
                {
                    let w = m.worker as usize;
                    if Self::take_answer(&mut batch, m, batch_id) {
                        self.stall.answered(batch.sent[w].0.elapsed());
                        batch.sent[w].1 = 0;
                    }
                }
            }
            if batch.out.iter().all(Option::is_some) {
                break;
            }
            self.hand_out(&mut batch, genomes, batch_id, workload)?;
            if last_check.elapsed() >= Duration::from_millis(200) {
                last_check = Instant::now();
                let died = self.notice_dead_workers();
                // After a link went down, any share under way may have lost
                // its request or its answer: every one is handed out again.
                let lost = self.link.links_lost() != losses;
                losses = self.link.links_lost();
                if died || lost {
                    for w in 0..self.workers as usize {
                        if self.dead[w] || lost {
                            let lost = std::mem::take(&mut batch.busy[w]);
                            batch.queue.extend(lost);
                        }
                    }
                    if self.alive().is_empty() {
                        return Err(RemoteError::NoWorkers);
                    }
                }
            }
            self.requeue_stalled(&mut batch, batch_id);
            if began.elapsed() > self.round_timeout {
                return Err(RemoteError::Timeout {
                    what: format!("the objectives of batch {batch_id}"),
                    seconds: self.round_timeout.as_secs_f64(),
                });
            }
            self.await_results()?;
        }
        Ok(batch.out.into_iter().flatten().collect())
    }

    /// Gives each live, idle worker its next share of the batch.
    fn hand_out(
        &self,
        batch: &mut Batch,
        genomes: &[Candidate],
        batch_id: u64,
        workload: u64,
    ) -> Result<(), RemoteError> {
        for w in self.alive() {
            let wi = w as usize;
            if !batch.busy[wi].is_empty() || batch.queue.is_empty() {
                continue;
            }
            let n = (self.threads[wi] as usize).min(batch.queue.len());
            let share: Vec<u32> = batch.queue.drain(..n).collect();
            let msg = EvaluateMsg {
                worker: w,
                batch: batch_id,
                workload,
                genomes: share
                    .iter()
                    .map(|&i| (i, genomes[i as usize].clone()))
                    .collect(),
                secret: self.secret,
            };
            self.link.send(Channel::Coord, &CoordMsg::Evaluate(msg))?;
            batch.given[wi].extend(&share);
            batch.busy[wi] = share;
            batch.sent[wi].0 = Instant::now();
        }
        Ok(())
    }

    /// Hands out again each share that has gone past its [`StallWatch`]
    /// deadline with no link down and its worker alive (its request or its
    /// answer taken for lost); the next deadline of that worker doubles.
    fn requeue_stalled(&self, batch: &mut Batch, batch_id: u64) {
        for w in 0..self.workers as usize {
            let (since, resends) = batch.sent[w];
            if batch.busy[w].is_empty() || since.elapsed() < self.stall.deadline(resends) {
                continue;
            }
            crate::say!(
                "coordinator: worker {w}'s share of batch {batch_id} has gone {:.1} s without \
                 its answer, with no link down and the worker alive; it is taken for lost \
                 and handed out again",
                since.elapsed().as_secs_f64()
            );
            let share = std::mem::take(&mut batch.busy[w]);
            batch.queue.extend(share);
            batch.sent[w].1 = resends + 1;
        }
    }

    /// Records a worker's answer if it is the one awaited from it; true
    /// if it was.
    fn take_answer(batch: &mut Batch, m: EvaluatedMsg, batch_id: u64) -> bool {
        let Some(busy) = batch.busy.get_mut(m.worker as usize) else {
            return false;
        };
        let mut ids: Vec<u32> = m.objectives.iter().map(|(i, _)| *i).collect();
        ids.sort_unstable();
        let mut expected = busy.clone();
        expected.sort_unstable();
        if m.batch == batch_id && ids == expected {
            busy.clear();
            for (i, o) in m.objectives {
                batch.out[i as usize] = Some(o);
            }
            return true;
        }
        // A share handed out again after a stall, answered late by the
        // worker first given it: its objectives are as good as the copy's
        // (each is a function of its rule base), so those it was given and
        // still missing are taken and no longer handed out.
        let mut took = false;
        if m.batch == batch_id {
            let given = &batch.given[m.worker as usize];
            for (i, o) in m.objectives {
                if given.contains(&i)
                    && let Some(slot) = batch.out.get_mut(i as usize)
                    && slot.is_none()
                {
                    *slot = Some(o);
                    batch.queue.retain(|&q| q != i);
                    took = true;
                }
            }
        }
        if !took {
            crate::say!(
                "coordinator: dropped objectives of worker {} that were not awaited (batch {})",
                m.worker,
                m.batch
            );
        }
        false
    }
}

impl<L: CoordinatorLink> EvaluationPool for RemoteTransport<L> {
    fn evaluate(
        &mut self,
        _refiner: &Refiner<'_>,
        genomes: &[Candidate],
    ) -> Result<Vec<Objectives>, RefineError> {
        self.evaluate_remote(genomes).map_err(|e| match e {
            RemoteError::NoWorkers => RefineError::NoWorkers(e.to_string()),
            other => RefineError::Workers(other.to_string()),
        })
    }
}
