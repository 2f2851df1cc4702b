//! Workers for tests: a job's tasks run as a worker process runs them
//! (got ready from the job's bytes by a [`JobKinds`], in shares, answers
//! as bytes), in this process, the last share first.

use super::{Answer, JobKinds, OnAnswer, Payload, Progress, WireJob, Workers, WorkersError};

/// Runs each batch in shares of `share` tasks, the last first; after
/// `dies_after` answers (if given), every worker is gone.
#[derive(Debug)]
pub(crate) struct Elsewhere {
    pub share: usize,
    pub dies_after: Option<usize>,
    /// Answers given so far, in all batches.
    pub answered: usize,
    /// Jobs got ready (a job whose bytes did not change is kept).
    pub prepared: usize,
    /// The jobs its workers can do.
    pub kinds: JobKinds,
    /// The job its workers hold.
    pub spec: Option<Payload>,
}

impl Elsewhere {
    /// Shares of `share` tasks of the jobs of `kinds`, workers that
    /// never die.
    pub fn new(share: usize, kinds: JobKinds) -> Self {
        Self {
            share,
            dies_after: None,
            answered: 0,
            prepared: 0,
            kinds,
            spec: None,
        }
    }
}

impl Workers for Elsewhere {
    fn farm(
        &mut self,
        job: &WireJob,
        tasks: &[Payload],
        on_answer: &mut OnAnswer<'_>,
    ) -> Result<(), WorkersError> {
        if self.spec.as_ref() != Some(&job.spec) {
            self.prepared += 1;
            self.spec = Some(job.spec.clone());
        }
        let prepared = (self.kinds)(job.kind, &job.spec.0).map_err(WorkersError::Transport)?;
        let order: Vec<u32> = (0..tasks.len() as u32).rev().collect();
        let mut done = 0;
        for share in order.chunks(self.share.max(1)) {
            let given: Vec<(u32, &Payload)> =
                share.iter().map(|&i| (i, &tasks[i as usize])).collect();
            let answers = prepared
                .run_share(&given, &|| Ok(()))
                .map_err(WorkersError::Transport)?;
            for (i, a) in answers {
                if self.dies_after.is_some_and(|n| self.answered >= n) {
                    return Err(WorkersError::NoWorkers("every worker has died".into()));
                }
                let bytes = match a {
                    Answer::Done(p) => p.0,
                    Answer::Failed(why) => return Err(WorkersError::TaskFailed(why)),
                };
                self.answered += 1;
                done += 1;
                let progress = Progress {
                    done,
                    running: 0,
                    total: tasks.len(),
                };
                if on_answer(i, &bytes, progress).is_break() {
                    return Err(WorkersError::Stopped);
                }
            }
        }
        Ok(())
    }
}
