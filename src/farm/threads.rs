//! A job's tasks on this process's threads: every thread of the current
//! rayon pool takes the next task left as it becomes free.

use std::ops::ControlFlow;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::{CarryOn, Job, Progress};

/// Runs the tasks of `job` at the indices `which` of `tasks` on every
/// thread of the current rayon pool ([`rayon::broadcast`]: one driver per
/// thread, each taking the next index left, so a long task holds one
/// thread and never more tasks run than the pool has threads; a task's
/// own parallel work is shared among the threads as they wait). `sink`
/// hears each task's answer (or its failure) with its index, one call at
/// a time; once it says `Break`, no task is started, and those under way
/// are still heard.
pub fn on_threads<J: Job>(
    job: &J,
    ready: &J::Ready<'_>,
    tasks: &[J::Task],
    which: &[usize],
    carry_on: &CarryOn<'_>,
    sink: impl FnMut(usize, Result<J::Answer, String>, Progress) -> ControlFlow<()> + Send,
) {
    if which.is_empty() {
        return;
    }
    let next = AtomicUsize::new(0);
    let running = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    // The sink and the count of answers heard.
    let heard = Mutex::new((sink, 0usize));
    rayon::broadcast(|_| {
        let mut scratch = J::scratch(ready);
        while !stop.load(Ordering::Acquire) {
            let n = next.fetch_add(1, Ordering::AcqRel);
            let Some(&i) = which.get(n) else { break };
            running.fetch_add(1, Ordering::AcqRel);
            let answer = job.run(ready, &mut scratch, &tasks[i], carry_on);
            let mut guard = heard.lock().unwrap_or_else(|e| e.into_inner());
            let (sink, done) = &mut *guard;
            *done += 1;
            let progress = Progress {
                done: *done,
                running: running.fetch_sub(1, Ordering::AcqRel) - 1,
                total: which.len(),
            };
            if sink(i, answer, progress).is_break() {
                stop.store(true, Ordering::Release);
            }
        }
    });
}
