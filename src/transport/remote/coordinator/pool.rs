//! The coordinator's farm: a batch of tasks (a generation's rule bases,
//! a study's points) handed out to the workers in shares ([`Batch`]),
//! answers taken as they come, a dead or silent worker's share handed out
//! again. Refining drives its rule bases through it (an
//! [`EvaluationPool`]); a study its points ([`RemoteTransport::farm`]).

use super::*;
use crate::rules_file::RulesFile;
use crate::survey::{LookaheadStart, MeasureJob, follows_controller};
use crate::transport::messages::{Answer, AnswersMsg, Task, TasksMsg};

/// Look-aheads in a worker's share per thread it has: a look-ahead
/// drives every action of the output grid for a few seconds of simulated
/// time, milliseconds of work, so a share of one per thread would cost
/// a message round trip per few milliseconds; 32 per thread keep an
/// answer under 0.2 MB (697 scores of 4 bytes each) at two threads.
pub const LOOKAHEADS_PER_THREAD: usize = 32;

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

/// Where a batch stands, told with each answer ([`RemoteTransport::farm`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FarmProgress {
    /// Tasks answered.
    pub done: usize,
    /// Tasks a worker holds now.
    pub running: usize,
    /// Tasks in the batch.
    pub total: usize,
}

/// A study point is never taken for stalled sooner than this (unless
/// [`RemoteTransport::set_stall_floor`] says otherwise): a point takes
/// seconds to minutes, and the stall watch's floor is sized for rule
/// bases. A stalled point is sent again to the same worker, which answers
/// it from what it did (or once it is done), so a point merely slow costs
/// a message, never a second learning.
pub const POINT_STALL_FLOOR: Duration = Duration::from_secs(60);

impl<L: CoordinatorLink> RemoteTransport<L> {
    /// Has the workers do `tasks` (of the kind the prepared workload
    /// does); `on_answer` hears each answer as it comes, with the batch's
    /// progress (an error from it ends the batch). The answers in order.
    ///
    /// A refinement's batch has the round timeout (600 s); a study's has
    /// none (a point's time is not bounded), only its workers' deaths.
    pub fn farm(
        &mut self,
        tasks: &[Task],
        mut on_answer: impl FnMut(u32, &Answer, FarmProgress) -> Result<(), RemoteError>,
    ) -> Result<Vec<Answer>, RemoteError> {
        let fits = |t: &Task| {
            matches!(
                (&self.workload, t),
                (Workload::Refine(_), Task::Drive(_))
                    | (Workload::Study(_), Task::Point(_))
                    | (Workload::Measure(_), Task::Lookahead(_))
            )
        };
        if !tasks.iter().all(fits) {
            return Err(RemoteError::Setup(
                "tasks of another kind than the prepared workload".into(),
            ));
        }
        let workload = self.workload_digest;
        self.batches += 1;
        let batch_id = self.batches;
        let began = Instant::now();
        let mut batch = Batch {
            queue: (0..tasks.len() as u32).collect(),
            busy: vec![Vec::new(); self.workers as usize],
            sent: vec![(began, 0); self.workers as usize],
            given: vec![Vec::new(); self.workers as usize],
            out: vec![None; tasks.len()],
        };
        self.farm_batch(tasks, &mut batch, (batch_id, workload), &mut on_answer)?;
        Ok(batch.out.into_iter().flatten().collect())
    }

    /// The loop of [`Self::farm`].
    fn farm_batch(
        &mut self,
        tasks: &[Task],
        batch: &mut Batch,
        (batch_id, workload): (u64, u64),
        on_answer: &mut impl FnMut(u32, &Answer, FarmProgress) -> Result<(), RemoteError>,
    ) -> Result<(), RemoteError> {
        // Every worker died before (getting ready, or in an earlier
        // batch): whoever called falls back at once.
        if self.alive().is_empty() {
            return Err(RemoteError::NoWorkers);
        }
        let study = matches!(self.workload, Workload::Study(_));
        let began = Instant::now();
        let mut check = Every::new(LIVENESS_CHECK);
        let mut losses = self.link.links_lost();
        loop {
            // Answers first, then the next shares: a worker that just
            // answered gets its next share now, not after the next wait
            // (which, with no other message coming, ran to the next check:
            // a worker of one thread idled about as long as it drove).
            for m in self
                .link
                .drain::<WorkerMsg>(Channel::Result, "coordinator")?
            {
                if let WorkerMsg::Answers(m) = m
                    && !self.refused(m.worker, "answers")
                {
                    let w = m.worker as usize;
                    let (whole, took) = Self::take_answer(batch, tasks, m, batch_id);
                    if whole {
                        self.stall.answered(batch.sent[w].0.elapsed());
                        batch.sent[w].1 = 0;
                    }
                    for i in took {
                        let progress = FarmProgress {
                            done: batch.out.iter().filter(|o| o.is_some()).count(),
                            running: batch.busy.iter().map(Vec::len).sum(),
                            total: tasks.len(),
                        };
                        match &batch.out[i as usize] {
                            Some(Answer::Failed(why)) => {
                                return Err(RemoteError::TaskFailed(why.clone()));
                            }
                            Some(a) => on_answer(i, a, progress)?,
                            None => {}
                        }
                    }
                }
            }
            if batch.out.iter().all(Option::is_some) {
                return Ok(());
            }
            self.hand_out(batch, tasks, batch_id, workload)?;
            if check.due() {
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
            // Stall deadlines (seconds) are looked at on every wake-up, at
            // least at every check.
            self.requeue_stalled(batch, tasks, (batch_id, workload))?;
            let mut until = check.next();
            if !study {
                if began.elapsed() > self.round_timeout {
                    return Err(RemoteError::Timeout {
                        what: format!("the answers of batch {batch_id}"),
                        seconds: self.round_timeout.as_secs_f64(),
                    });
                }
                until = until.min(began + self.round_timeout);
            }
            self.await_results(until)?;
        }
    }

    /// Drives `genomes` on the workers; the objectives in order.
    fn evaluate_remote(&mut self, genomes: &[Candidate]) -> Result<Vec<Objectives>, RemoteError> {
        let tasks: Vec<Task> = genomes.iter().cloned().map(Task::Drive).collect();
        self.farm_each(&tasks, "a rule base", |a| match a {
            Answer::Objectives(o) => Some(o),
            _ => None,
        })
    }

    /// Farms `tasks` with nothing to do as each is answered, and takes
    /// each answer's value with `take` (`None`: an answer of another kind
    /// than a task `what` asks for; a failed task ends the batch).
    fn farm_each<T>(
        &mut self,
        tasks: &[Task],
        what: &str,
        take: impl Fn(Answer) -> Option<T>,
    ) -> Result<Vec<T>, RemoteError> {
        self.farm(tasks, |_, _, _| Ok(()))?
            .into_iter()
            .map(|a| match a {
                Answer::Failed(why) => Err(RemoteError::TaskFailed(why)),
                a => {
                    take(a).ok_or_else(|| RemoteError::Setup(format!("another answer for {what}")))
                }
            })
            .collect()
    }

    /// Drives the look-aheads from `starts` on the workers of a table's
    /// build ([`Workload::Measure`]): the scores of every action, in
    /// order. The workers get ready for the job first if they are not (at
    /// the first round, and at each round whose `controller` the
    /// look-aheads follow: the job then carries it).
    pub fn score_lookaheads(
        &mut self,
        controller: &RulesFile,
        starts: &[LookaheadStart],
    ) -> Result<Vec<Vec<f32>>, RemoteError> {
        let Workload::Measure(job) = &self.workload else {
            return Err(RemoteError::Setup(
                "look-aheads on a run prepared for other work".into(),
            ));
        };
        if follows_controller(&job.config) && job.controller.as_ref() != Some(controller) {
            let job = MeasureJob {
                controller: Some(controller.clone()),
                ..(**job).clone()
            };
            self.set_workload(Workload::Measure(Box::new(job)));
        }
        if !self.prepared() {
            self.prepare_workers(Duration::from_secs(600))?;
        }
        let tasks: Vec<Task> = starts.iter().copied().map(Task::Lookahead).collect();
        self.farm_each(&tasks, "a look-ahead", |a| match a {
            Answer::Scores(s) => Some(s),
            _ => None,
        })
    }

    /// Gives each live, idle worker its next share of the batch: as many
    /// rule bases as it has threads, [`LOOKAHEADS_PER_THREAD`] times as
    /// many look-aheads, or one study point (a point's islands take all
    /// the worker's threads).
    fn hand_out(
        &self,
        batch: &mut Batch,
        tasks: &[Task],
        batch_id: u64,
        workload: u64,
    ) -> Result<(), RemoteError> {
        for w in self.alive() {
            let wi = w as usize;
            if !batch.busy[wi].is_empty() || batch.queue.is_empty() {
                continue;
            }
            let share_size = match self.workload {
                Workload::Study(_) => 1,
                // A look-ahead takes milliseconds: shares of many, so that
                // a worker is not mostly waiting for its next message.
                Workload::Measure(_) => self.threads[wi] as usize * LOOKAHEADS_PER_THREAD,
                _ => self.threads[wi] as usize,
            };
            let n = share_size.min(batch.queue.len());
            let share: Vec<u32> = batch.queue.drain(..n).collect();
            let msg = TasksMsg {
                worker: w,
                batch: batch_id,
                workload,
                tasks: share
                    .iter()
                    .map(|&i| (i, tasks[i as usize].clone()))
                    .collect(),
                secret: self.secret,
            };
            self.link.send(Channel::Coord, &CoordMsg::Tasks(msg))?;
            batch.given[wi].extend(&share);
            batch.busy[wi] = share;
            batch.sent[wi].0 = Instant::now();
        }
        Ok(())
    }

    /// Hands out again each share that has gone past its [`StallWatch`]
    /// deadline with no link down and its worker alive (its request or its
    /// answer taken for lost); the next deadline of that worker doubles.
    /// A refinement's share goes back to the queue, for whoever is free
    /// (shares are small); a study's point goes to the same worker again,
    /// which sends the answer it has, or answers once the point is done,
    /// so a point is never learned twice for a stall.
    fn requeue_stalled(
        &self,
        batch: &mut Batch,
        tasks: &[Task],
        (batch_id, workload): (u64, u64),
    ) -> Result<(), RemoteError> {
        let study = matches!(self.workload, Workload::Study(_));
        let watch = StallWatch {
            floor: if study {
                self.point_stall_floor
            } else {
                self.stall.floor
            },
            ..self.stall
        };
        for w in 0..self.workers as usize {
            let (since, resends) = batch.sent[w];
            if batch.busy[w].is_empty() || since.elapsed() < watch.deadline(resends) {
                continue;
            }
            batch.sent[w] = (Instant::now(), resends + 1);
            if study {
                crate::say!(
                    "coordinator: worker {w} has gone {:.1} s without the answer to its point \
                     of batch {batch_id}, with no link down and the worker alive; the point is \
                     sent to it again (one still under way is answered once done)",
                    since.elapsed().as_secs_f64()
                );
                let msg = TasksMsg {
                    worker: w as u32,
                    batch: batch_id,
                    workload,
                    tasks: batch.busy[w]
                        .iter()
                        .map(|&i| (i, tasks[i as usize].clone()))
                        .collect(),
                    secret: self.secret,
                };
                self.link.send(Channel::Coord, &CoordMsg::Tasks(msg))?;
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
        }
        Ok(())
    }

    /// Records a worker's answers if they are awaited from it: whether
    /// they were its whole share, and the indices newly answered.
    fn take_answer(
        batch: &mut Batch,
        tasks: &[Task],
        m: AnswersMsg,
        batch_id: u64,
    ) -> (bool, Vec<u32>) {
        let Some(busy) = batch.busy.get_mut(m.worker as usize) else {
            return (false, Vec::new());
        };
        let fits = |i: u32, a: &Answer| tasks.get(i as usize).is_some_and(|t| t.answered_by(a));
        if m.batch != batch_id || !m.answers.iter().all(|(i, a)| fits(*i, a)) {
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
