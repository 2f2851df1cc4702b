//! Fault injection for the end-to-end tests: a process started with
//! `FUZZY_IRL_FAULT=<point>` (or `<point>:<worker index>`, for one worker
//! only) stops for good at that named point of its work, after saying so on
//! stderr with its pid (`fault: pid P stalls at POINT`). The test then
//! kills it (SIGKILL) or stops it (SIGSTOP) by that pid, at exactly that
//! phase, with no timing guesswork. Without the variable a point costs one
//! environment lookup.
//!
//! The points: `worker-start` (a worker started by its coordinator, before
//! it opens its link), `worker-hello` (a worker started by hand, before its
//! first hello), `worker-prepare` (a worker that received the prepare,
//! before it answers ready), `worker-between-rounds` (a worker that sent
//! its results of a round, before it reads the next start),
//! `worker-mid-<kind>` (a worker at the first step of a share of a farmed
//! job of that kind: `worker-mid-study`, a study's worker that learned
//! the first rule of a point, before the point is done;
//! `worker-mid-measure`, a worker given a share of a measured table's
//! look-aheads, before it drives the first; `worker-mid-refine` is not
//! reached, a rule base having no steps),
//! `coordinator-hello` (a coordinator that started its workers, before any
//! says hello), `coordinator-prepare` (a coordinator that sent the
//! prepare, before the workers' ready), `coordinator-mid-round` (a
//! coordinator that sent a round's start, before its results) and
//! `coordinator-between-rounds` (a coordinator that committed a round,
//! and checkpointed it if `--checkpoint-interval-s` said so, before it
//! sends the next start): for the two round points the number
//! after the colon is the round, not a worker (`coordinator-mid-round:2`);
//! `worker-crash-on-drop` (a worker that drops a message, any message it
//! cannot use: undecodable, unauthenticated, replayed, without the run's
//! secret, implausible; the process aborts, SIGABRT, as a worker with a
//! bug in its message handling would: the tests of forged messages must
//! then fail, see `tests/workers.rs`);
//! `write:<file name>` (the first atomic write of a file
//! of that name, with half its bytes in the temporary file, before the
//! rename: `write:rules.json`, `write:checkpoint.bin`; `write:NAME:N`, its
//! N-th write; `pause-write:NAME[:N]` stops the process there instead,
//! until a SIGCONT).

/// The environment variable naming the fault point.
pub const FAULT_ENV: &str = "FUZZY_IRL_FAULT";

/// Whether `spec` (the variable's value) names `point` for `worker`.
fn matches(spec: &str, point: &str, worker: Option<u32>) -> bool {
    match spec.split_once(':') {
        None => spec == point,
        Some((p, w)) => p == point && worker.is_some_and(|i| w.parse() == Ok(i)),
    }
}

/// Stalls this process forever if [`FAULT_ENV`] names `point` (for
/// `worker`, this process's worker index, if it has one).
pub fn stall_if_named(point: &str, worker: Option<u32>) {
    let Ok(spec) = std::env::var(FAULT_ENV) else {
        return;
    };
    if matches(&spec, point, worker) {
        stall(point);
    }
}

/// Whether this process runs a worker ([`mark_worker`]).
static WORKER: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Marks this process as a worker's, for `worker-crash-on-drop`.
pub fn mark_worker() {
    WORKER.store(true, std::sync::atomic::Ordering::Relaxed);
}

/// Aborts this process, after saying so, if it runs a worker and
/// [`FAULT_ENV`] is `worker-crash-on-drop`: called wherever a message is
/// dropped.
pub fn crash_if_worker_drops() {
    if !WORKER.load(std::sync::atomic::Ordering::Relaxed) {
        return;
    }
    if std::env::var(FAULT_ENV).is_ok_and(|s| s == "worker-crash-on-drop") {
        crate::say!(
            "fault: pid {} crashes on a dropped message",
            std::process::id()
        );
        std::process::abort();
    }
}

/// Says where this process stalls, and stalls there for good.
fn stall(point: &str) -> ! {
    crate::say!("fault: pid {} stalls at {point}", std::process::id());
    loop {
        std::thread::park();
    }
}

/// Midway through its `n`-th write of a file named `file_name`: stalls
/// this process forever if [`FAULT_ENV`] is `write:<file_name>` (`n` = 1)
/// or `write:<file_name>:<n>`; stops it (SIGSTOP, until a SIGCONT) if it
/// is `pause-write:<file_name>[:<n>]`, saying `fault: pid P pauses at …`.
pub fn stall_if_writing(file_name: &str) {
    use std::sync::atomic::{AtomicU32, Ordering};
    static WRITES: AtomicU32 = AtomicU32::new(0);
    let Ok(spec) = std::env::var(FAULT_ENV) else {
        return;
    };
    let (rest, pausing) = match (
        spec.strip_prefix("write:"),
        spec.strip_prefix("pause-write:"),
    ) {
        (Some(rest), _) => (rest, false),
        (None, Some(rest)) => (rest, true),
        (None, None) => return,
    };
    let (name, n) = match rest.rsplit_once(':') {
        Some((name, n)) => (name, n.parse::<u32>().unwrap_or(0)),
        None => (rest, 1),
    };
    if name == file_name && WRITES.fetch_add(1, Ordering::Relaxed) + 1 == n {
        if pausing {
            pause(&spec);
        } else {
            stall(&spec);
        }
    }
}

/// Says where this process pauses, and stops itself there (SIGSTOP) until
/// it is continued.
fn pause(point: &str) {
    let pid = std::process::id();
    crate::say!("fault: pid {pid} pauses at {point}");
    let _ = std::process::Command::new("kill")
        .args(["-STOP", &pid.to_string()])
        .status();
}

#[cfg(test)]
mod tests {
    use super::matches;

    #[test]
    fn a_fault_names_its_point_and_optionally_one_worker() {
        assert!(matches("worker-prepare", "worker-prepare", Some(3)));
        assert!(matches("worker-prepare", "worker-prepare", None));
        assert!(matches("worker-prepare:1", "worker-prepare", Some(1)));
        assert!(!matches("worker-prepare:1", "worker-prepare", Some(0)));
        assert!(!matches("worker-prepare:1", "worker-prepare", None));
        assert!(!matches("worker-prepare:x", "worker-prepare", Some(0)));
        assert!(!matches("worker-hello", "worker-prepare", Some(0)));
        assert!(!matches("", "worker-prepare", Some(0)));
    }
}
