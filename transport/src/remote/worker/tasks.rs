//! A worker's tasks ([`TasksMsg`]): a share of a farmed job's tasks run
//! on this process's threads by the job this worker got ready for
//! ([`PreparedJob`]), each answer kept for the batch, so a share the
//! coordinator sends again (it took a message for lost) is answered from
//! what was done, not done twice.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};

use super::*;
use crate::farm::{Payload, PreparedJob};

/// The answers a worker sent in one batch, by index.
#[derive(Debug, Default)]
pub(super) struct Answered {
    batch: u64,
    workload: u64,
    answers: HashMap<u32, Answer>,
}

impl<L: WorkerLink> Worker<'_, L> {
    /// Does the tasks of `m` and sends their answers; `Some` ends the
    /// worker (told to stop, or its coordinator gone, mid-task).
    pub(super) fn do_tasks(&mut self, m: &TasksMsg) -> Result<Option<WorkerExit>, RemoteError> {
        let who = self.who.clone();
        if (self.answered.batch, self.answered.workload) != (m.batch, m.workload) {
            self.answered = Answered {
                batch: m.batch,
                workload: m.workload,
                answers: HashMap::new(),
            };
        }
        let job = self.job.take();
        let result = match &job {
            None => Err(RemoteError::Setup("no job was prepared".into())),
            Some((digest, _)) if *digest != m.workload => {
                Err(RemoteError::Setup("they belong to another job".into()))
            }
            Some((_, prepared)) => self.answers(prepared.as_ref(), m),
        };
        self.job = job;
        match result {
            Ok(answers) => {
                self.link.send(
                    Channel::Result,
                    &WorkerMsg::Answers(AnswersMsg {
                        worker: self.index,
                        batch: m.batch,
                        answers,
                    }),
                )?;
                // The same tasks sent again while these were done (the
                // coordinator took a message for lost) are answered by
                // what was just sent.
                self.inbox
                    .retain(|x| !matches!(x, CoordMsg::Tasks(t) if t == m));
                Ok(None)
            }
            Err(RemoteError::CoordinatorGone) => Ok(Some(WorkerExit::CoordinatorGone)),
            Err(RemoteError::Superseded) => Ok(self.inbox_ends()),
            Err(RemoteError::Interrupted) => Err(RemoteError::Interrupted),
            Err(e) => {
                crate::fault::crash_if_worker_drops();
                crate::say!("{who}: dropped the tasks of batch {}: {e}", m.batch);
                Ok(None)
            }
        }
    }

    /// The answers to `m`'s tasks: those given before from what was
    /// done, the others done now, on a thread of their own, while this
    /// one watches the coordinator: gone, or telling this worker to stop
    /// (or dismissing it), the share is abandoned at the job's next step
    /// (a point's next rule, the next look-ahead).
    fn answers(
        &mut self,
        prepared: &dyn PreparedJob,
        m: &TasksMsg,
    ) -> Result<Vec<(u32, Answer)>, RemoteError> {
        let todo: Vec<(u32, &Payload)> = m
            .tasks
            .iter()
            .filter(|(i, _)| !self.answered.answers.contains_key(i))
            .map(|(i, t)| (*i, t))
            .collect();
        let fault = format!("worker-mid-{}", prepared.kind());
        let index = self.index;
        let abandon = AtomicBool::new(false);
        let carry_on = || -> Result<(), String> {
            crate::fault::stall_if_named(&fault, Some(index));
            if abandon.load(Ordering::Acquire) {
                Err("the share was abandoned".into())
            } else {
                Ok(())
            }
        };
        let (done_tx, done) = crossbeam_channel::bounded(1);
        let mut ended = None;
        let fresh = std::thread::scope(|s| {
            let share = s.spawn(|| {
                let r = prepared.run_share(&todo, &carry_on);
                // The receiver lives until the share is joined.
                let _ = done_tx.send(());
                r
            });
            // Until the share says it is done (or its thread ended without
            // saying so: a panic), or this worker is to end.
            while ended.is_none()
                && matches!(
                    done.recv_timeout(WATCH_INTERVAL),
                    Err(crossbeam_channel::RecvTimeoutError::Timeout)
                )
            {
                ended = self.share_ends();
                if ended.is_some() {
                    abandon.store(true, Ordering::Release);
                }
            }
            share.join()
        });
        if let Some(e) = ended {
            return Err(e);
        }
        let fresh = fresh
            .map_err(|_| RemoteError::Setup("a task panicked".into()))?
            .map_err(RemoteError::Setup)?;
        for (i, a) in &fresh {
            if let Answer::Failed(why) = a {
                crate::say!("{}: task {i} of batch {} failed: {why}", self.who, m.batch);
            }
        }
        self.answered.answers.extend(fresh);
        Ok(m.tasks
            .iter()
            .filter_map(|(i, _)| self.answered.answers.get(i).map(|a| (*i, a.clone())))
            .collect())
    }

    /// Why a share under way ends, if it does: the coordinator gone, a
    /// stop signal, or a stop or this worker's dismissal in its inbox.
    fn share_ends(&mut self) -> Option<RemoteError> {
        if self.watch.gone(self.link) {
            return Some(RemoteError::CoordinatorGone);
        }
        if crate::interrupt::requested() {
            return Some(RemoteError::Interrupted);
        }
        match self.link.drain::<CoordMsg>(Channel::Coord, &self.who) {
            Ok(fresh) => self.inbox.extend(fresh),
            Err(e) => return Some(e),
        }
        ends(&self.inbox, self.index, self.secret).map(|_| RemoteError::Superseded)
    }

    /// How this worker ends if its inbox holds a stop or its dismissal.
    pub(super) fn inbox_ends(&self) -> Option<WorkerExit> {
        let exit = ends(&self.inbox, self.index, self.secret);
        if exit == Some(WorkerExit::Dismissed) {
            crate::say!(
                "{}: dismissed: the coordinator took this worker for dead (stopped or silent too long) and gave its work to others",
                self.who
            );
        }
        exit
    }
}

/// How worker `index` ends if `inbox` holds a stop or its dismissal.
fn ends(inbox: &VecDeque<CoordMsg>, index: u32, secret: u64) -> Option<WorkerExit> {
    inbox.iter().find_map(|m| match m {
        CoordMsg::Stop => Some(WorkerExit::Stopped),
        CoordMsg::Dismiss { worker, secret: s } if *worker == index && *s == secret => {
            Some(WorkerExit::Dismissed)
        }
        _ => None,
    })
}
