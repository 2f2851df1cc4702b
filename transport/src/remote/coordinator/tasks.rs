//! The coordinator's side of the farm ([`crate::farm::Workers`]): a
//! batch of encoded tasks handed out to the workers in shares
//! ([`Batch`]), answers taken as they come, a dead or silent worker's
//! share handed out again. What the tasks are is the job's business; the
//! transport sees bytes and the job's [`Shares`].

use super::*;
use crate::farm::{Answer, OnAnswer, Payload, Progress, Shares, WireJob, Workers, WorkersError};
use crate::messages::{AnswersMsg, TasksMsg};

/// One batch of tasks handed out to the workers: each free worker gets
/// its share (as many rule bases as it has threads; one study point), the
/// next as soon as it answers, so a fast worker is never left waiting for
/// a slow one's share.
struct Batch {
    /// Indices not yet handed out (or handed back by a dead worker).
    queue: VecDeque<u32>,
    /// Per worker, the indices it is working on.
    busy: Vec<Vec<u32>>,
    /// Per worker, when its share was sent and how often it has been
    /// sent again for a stall ([`StallWatch`]).
    sent: Vec<(Instant, u32)>,
    /// Per worker, every index it has been given in this batch (a late
    /// answer counts only for those).
    given: Vec<Vec<u32>>,
    /// The answers so far.
    out: Vec<Option<Answer>>,
}

/// A study point is never taken for stalled sooner than this (unless
/// [`RemoteTransport::set_stall_floor`] says otherwise): a point takes
/// seconds to minutes, and the stall watch's floor is sized for rule
/// bases. A stalled point is sent again to the same worker, which answers
/// it from what it did (or once it is done), so a point merely slow costs
/// a message, never a second learning.
pub const POINT_STALL_FLOOR: Duration = Duration::from_secs(60);

/// The batch's own: its number, the digest of its workload and how its
/// tasks are shared.
#[derive(Debug, Clone, Copy)]
struct BatchOf {
    id: u64,
    workload: u64,
    shares: Shares,
}

impl<L: CoordinatorLink> Workers for RemoteTransport<L> {
    /// A batch of short tasks ([`Shares::PerThread`]) has the round
    /// timeout (600 s); one of long ones has none (a point's time is not
    /// bounded), only its workers' deaths.
    fn farm(
        &mut self,
        job: &WireJob,
        tasks: &[Payload],
        on_answer: &mut OnAnswer<'_>,
    ) -> Result<(), WorkersError> {
        let workload = Workload::of_job(job);
        if workload.digest() != self.work.digest {
            self.set_workload(workload);
        }
        let farmed = self.farm_tasks(job.shares, tasks, on_answer);
        farmed.map_err(|e| match e {
            RemoteError::NoWorkers => WorkersError::NoWorkers(e.to_string()),
            RemoteError::Interrupted => WorkersError::Interrupted,
            RemoteError::TaskFailed(why) => WorkersError::TaskFailed(why),
            RemoteError::Stopped => WorkersError::Stopped,
            e => WorkersError::Transport(e.to_string()),
        })
    }
}

impl<L: CoordinatorLink> RemoteTransport<L> {
    /// [`Workers::farm`] on the workload set: the workers get ready for
    /// it first if they are not.
    fn farm_tasks(
        &mut self,
        shares: Shares,
        tasks: &[Payload],
        on_answer: &mut OnAnswer<'_>,
    ) -> Result<(), RemoteError> {
        if !matches!(self.work.workload, Workload::Job { .. }) {
            return Err(RemoteError::Setup(
                "tasks on a run prepared for learning".into(),
            ));
        }
        // Every worker died before (getting ready, or in an earlier
        // batch): whoever called falls back at once.
        if self.members.alive().is_empty() {
            return Err(RemoteError::NoWorkers);
        }
        if !self.prepared() {
            self.prepare_workers(Duration::from_secs(600))?;
        }
        self.batches += 1;
        let of = BatchOf {
            id: self.batches,
            workload: self.work.digest,
            shares,
        };
        let began = Instant::now();
        let mut batch = Batch {
            queue: (0..tasks.len() as u32).collect(),
            busy: vec![Vec::new(); self.members.workers as usize],
            sent: vec![(began, 0); self.members.workers as usize],
            given: vec![Vec::new(); self.members.workers as usize],
            out: vec![None; tasks.len()],
        };
        self.farm_batch(tasks, &mut batch, of, on_answer)
    }

    /// The loop of [`Self::farm_tasks`].
    fn farm_batch(
        &mut self,
        tasks: &[Payload],
        batch: &mut Batch,
        of: BatchOf,
        on_answer: &mut OnAnswer<'_>,
    ) -> Result<(), RemoteError> {
        if self.members.alive().is_empty() {
            return Err(RemoteError::NoWorkers);
        }
        let long = of.shares == Shares::OneAtATime;
        let began = Instant::now();
        let mut check = Every::new(LIVENESS_CHECK);
        let mut losses = self.members.link.links_lost();
        loop {
            // Answers first, then the next shares: a worker that just
            // answered gets its next share now, not after the next wait
            // (which, with no other message coming, ran to the next check:
            // a worker of one thread idled about as long as it drove).
            self.take_answers(tasks, batch, of, on_answer)?;
            if batch.out.iter().all(Option::is_some) {
                return Ok(());
            }
            self.hand_out(batch, tasks, of)?;
            if check.due() {
                let died = self.members.notice_dead_workers();
                // After a link went down, any share under way may have lost
                // its request or its answer: every one is handed out again.
                let lost = self.members.link.links_lost() != losses;
                losses = self.members.link.links_lost();
                if died || lost {
                    for w in 0..self.members.workers as usize {
                        if self.members.dead[w] || lost {
                            let lost = std::mem::take(&mut batch.busy[w]);
                            batch.queue.extend(lost);
                        }
                    }
                    if self.members.alive().is_empty() {
                        return Err(RemoteError::NoWorkers);
                    }
                }
            }
            // Stall deadlines (seconds) are looked at on every wake-up, at
            // least at every check.
            self.requeue_stalled(batch, tasks, of)?;
            let mut until = check.next();
            if !long {
                if began.elapsed() > self.stall.timeout {
                    return Err(RemoteError::Timeout {
                        what: format!("the answers of batch {}", of.id),
                        seconds: self.stall.timeout.as_secs_f64(),
                    });
                }
                until = until.min(began + self.stall.timeout);
            }
            self.members.await_results(until)?;
        }
    }

    /// Takes the answers that came, telling `on_answer` of each new one.
    fn take_answers(
        &mut self,
        tasks: &[Payload],
        batch: &mut Batch,
        of: BatchOf,
        on_answer: &mut OnAnswer<'_>,
    ) -> Result<(), RemoteError> {
        for m in self
            .members
            .link
            .drain::<WorkerMsg>(Channel::Result, "coordinator")?
        {
            let WorkerMsg::Answers(m) = m else { continue };
            if self.members.refused(m.worker, "answers") {
                continue;
            }
            let w = m.worker as usize;
            let (whole, took) = Self::take_answer(batch, tasks.len(), m, of.id);
            if whole {
                self.stall.answered(batch.sent[w].0.elapsed());
                batch.sent[w].1 = 0;
            }
            for i in took {
                let progress = Progress {
                    done: batch.out.iter().filter(|o| o.is_some()).count(),
                    running: batch.busy.iter().map(Vec::len).sum(),
                    total: tasks.len(),
                };
                match &batch.out[i as usize] {
                    Some(Answer::Failed(why)) => return Err(RemoteError::TaskFailed(why.clone())),
                    Some(Answer::Done(a)) if on_answer(i, &a.0, progress).is_break() => {
                        return Err(RemoteError::Stopped);
                    }
                    Some(Answer::Done(_)) => {}
                    None => {}
                }
            }
        }
        Ok(())
    }

    /// Gives each live, idle worker its next share of the batch: as many
    /// tasks per thread as the job says, or one long task.
    fn hand_out(
        &self,
        batch: &mut Batch,
        tasks: &[Payload],
        of: BatchOf,
    ) -> Result<(), RemoteError> {
        for w in self.members.alive() {
            let wi = w as usize;
            if !batch.busy[wi].is_empty() || batch.queue.is_empty() {
                continue;
            }
            let share_size = match of.shares {
                Shares::OneAtATime => 1,
                Shares::PerThread(n) => self.members.threads[wi] as usize * n.max(1) as usize,
            };
            let n = share_size.min(batch.queue.len());
            let share: Vec<u32> = batch.queue.drain(..n).collect();
            self.send_share(w, &share, tasks, of)?;
            batch.given[wi].extend(&share);
            batch.busy[wi] = share;
            batch.sent[wi].0 = Instant::now();
        }
        Ok(())
    }

    /// Sends worker `w` the tasks at `share`.
    fn send_share(
        &self,
        w: u32,
        share: &[u32],
        tasks: &[Payload],
        of: BatchOf,
    ) -> Result<(), RemoteError> {
        let msg = TasksMsg {
            worker: w,
            batch: of.id,
            workload: of.workload,
            tasks: share
                .iter()
                .map(|&i| (i, tasks[i as usize].clone()))
                .collect(),
            secret: self.members.secret,
        };
        self.members
            .link
            .send(Channel::Coord, &CoordMsg::Tasks(msg))
    }

    /// Hands out again each share that has gone past its [`StallWatch`]
    /// deadline with no link down and its worker alive (its request or its
    /// answer taken for lost); the next deadline of that worker doubles.
    /// A share of short tasks goes back to the queue, for whoever is free
    /// (shares are small); a long task goes to the same worker again,
    /// which sends the answer it has, or answers once the task is done,
    /// so a point is never learned twice for a stall.
    fn requeue_stalled(
        &self,
        batch: &mut Batch,
        tasks: &[Payload],
        of: BatchOf,
    ) -> Result<(), RemoteError> {
        let long = of.shares == Shares::OneAtATime;
        let watch = StallWatch {
            floor: if long {
                self.stall.point_floor
            } else {
                self.stall.floor
            },
            ..self.stall
        };
        for w in 0..self.members.workers as usize {
            let (since, resends) = batch.sent[w];
            if batch.busy[w].is_empty() || since.elapsed() < watch.deadline(resends) {
                continue;
            }
            batch.sent[w] = (Instant::now(), resends + 1);
            if long {
                crate::say!(
                    "coordinator: worker {w} has gone {:.1} s without the answer to its task \
                     of batch {}, with no link down and the worker alive; the task is \
                     sent to it again (one still under way is answered once done)",
                    since.elapsed().as_secs_f64(),
                    of.id
                );
                self.send_share(w as u32, &batch.busy[w], tasks, of)?;
                continue;
            }
            crate::say!(
                "coordinator: worker {w}'s share of batch {} has gone {:.1} s without \
                 its answer, with no link down and the worker alive; it is taken for lost \
                 and handed out again",
                of.id,
                since.elapsed().as_secs_f64()
            );
            let share = std::mem::take(&mut batch.busy[w]);
            batch.queue.extend(share);
        }
        Ok(())
    }

    /// Records a worker's answers if they are awaited from it: whether
    /// they were its whole share, and the indices newly answered.
    fn take_answer(
        batch: &mut Batch,
        n_tasks: usize,
        m: AnswersMsg,
        batch_id: u64,
    ) -> (bool, Vec<u32>) {
        let Some(busy) = batch.busy.get_mut(m.worker as usize) else {
            return (false, Vec::new());
        };
        if m.batch != batch_id || !m.answers.iter().all(|(i, _)| (*i as usize) < n_tasks) {
            crate::say!(
                "coordinator: dropped answers of worker {} that were not awaited (batch {})",
                m.worker,
                m.batch
            );
            return (false, Vec::new());
        }
        let mut ids: Vec<u32> = m.answers.iter().map(|(i, _)| *i).collect();
        ids.sort_unstable();
        let mut expected = busy.clone();
        expected.sort_unstable();
        if ids == expected {
            busy.clear();
            let mut took = Vec::new();
            for (i, a) in m.answers {
                let slot = &mut batch.out[i as usize];
                if slot.is_none() {
                    *slot = Some(a);
                    took.push(i);
                }
            }
            return (true, took);
        }
        // A share handed out again after a stall, answered late by the
        // worker first given it: its answers are as good as the copy's
        // (each is a function of its task), so those it was given and
        // still missing are taken and no longer handed out.
        let mut took = Vec::new();
        let given = &batch.given[m.worker as usize];
        for (i, a) in m.answers {
            if given.contains(&i)
                && let Some(slot) = batch.out.get_mut(i as usize)
                && slot.is_none()
            {
                *slot = Some(a);
                batch.queue.retain(|&q| q != i);
                took.push(i);
            }
        }
        if took.is_empty() {
            crate::say!(
                "coordinator: dropped answers of worker {} that were not awaited (batch {})",
                m.worker,
                m.batch
            );
        }
        (false, took)
    }
}
