//! A job on a worker: got ready from its kind and bytes, its type known
//! only here ([`prepare`]), then run a share of encoded tasks at a time
//! on the worker's threads ([`PreparedJob::run_share`]).

use std::ops::ControlFlow;

use super::{Answer, CarryOn, Job, Payload, PreparedJob, on_threads};
use crate::wire::{decode, encode};

/// The job `J` in `spec`, checked ([`Job::ready`]) and ready for shares.
pub fn prepare<J: Job + Send + 'static>(spec: &[u8]) -> Result<Box<dyn PreparedJob>, String> {
    let job: J = decode(spec).map_err(|e| format!("{} job: {e}", J::KIND))?;
    job.ready()?;
    Ok(Box::new(Prepared(job)))
}

/// A decoded job.
struct Prepared<J>(J);

impl<J: Job + Send> PreparedJob for Prepared<J> {
    fn kind(&self) -> &'static str {
        J::KIND
    }

    fn run_share(
        &self,
        tasks: &[(u32, &Payload)],
        carry_on: &CarryOn<'_>,
    ) -> Result<Vec<(u32, Answer)>, String> {
        let ready = self.0.ready()?;
        let decoded = tasks
            .iter()
            .map(|(_, p)| decode::<J::Task>(&p.0))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| format!("a task of another kind than {}: {e}", J::TASKS))?;
        let all: Vec<usize> = (0..decoded.len()).collect();
        let mut out: Vec<(u32, Answer)> = Vec::with_capacity(tasks.len());
        let mut unencodable = None;
        on_threads(&self.0, &ready, &decoded, &all, carry_on, |i, answer, _| {
            let answer = match answer.map(|a| encode(&a)) {
                Ok(Ok(bytes)) => Answer::Done(Payload(bytes)),
                Ok(Err(e)) => {
                    unencodable = Some(e.to_string());
                    return ControlFlow::Break(());
                }
                Err(why) => Answer::Failed(why),
            };
            out.push((tasks[i].0, answer));
            ControlFlow::Continue(())
        });
        match unencodable {
            Some(e) => Err(e),
            None => Ok(out),
        }
    }
}
