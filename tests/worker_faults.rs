//! End-to-end tests of faults in the island model across processes: the
//! coordinator or a worker killed (SIGKILL) or stopped (SIGSTOP) at every
//! phase, a stop signal mid-run, a full /dev/shm; every run ends with the
//! in-process bytes (after `--resume` where the coordinator died) and
//! leaves nothing behind. Each test uses its own run id.

#![cfg(feature = "iceoryx2")]

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

mod common;

use common::workers::*;
use common::{BIN, Guard, exit_within, signal, worker_bin};

/// A running coordinator with 2 workers, after its first checkpoint: the
/// guard, the workers' pids, and a thread collecting its stderr (which is
/// drained all along: the progress bar writes there).
fn running_after_first_rule(
    out: &Path,
    id: &str,
) -> (Guard, Vec<u32>, std::thread::JoinHandle<String>) {
    running_after_first_checkpoint(coordinator(out, 2, id, &["--delta", "0.9"]), out, id)
}

/// A coordinator killed with SIGKILL leaves no worker running, and
/// `learn --resume` finishes the run with the uninterrupted bytes.
#[test]
fn workers_outlive_no_dead_coordinator_and_resume_finishes_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let clean = learn_with(&dir.path().join("clean"), 0, "kclean", &["--delta", "0.9"]);
    let out = dir.path().join("killed");
    let id = run_id("kill");
    let (guard, pids, _log) = running_after_first_rule(&out, &id);
    resume_after_killing_the_coordinator(guard, &pids, &out, &id, &clean);
}

/// Kills the coordinator `guard` holds, waits for its workers `pids` to
/// exit by themselves, and resumes the run in `out` to the `clean` bytes.
fn resume_after_killing_the_coordinator(
    mut guard: Guard,
    pids: &[u32],
    out: &Path,
    id: &str,
    clean: &[u8],
) {
    let mut c = guard.0.take().unwrap();
    c.kill().unwrap();
    c.wait().unwrap();
    wait_until_gone(
        pids,
        Duration::from_secs(20),
        "workers that outlived the coordinator",
    );
    let o = Command::new(BIN)
        .args(["learn", "--quiet", "--workers", "2", "--resume"])
        .arg(out)
        .arg("--worker-bin")
        .arg(worker_bin())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(out.join("rules.json")).unwrap(), clean);
    // The resumed run's coordinator removed the dead coordinator's node.
    assert_nothing_left(id);
}

/// The pids of the 2 workers of the coordinator `guard` holds, and its
/// own, once its stderr `lines` say it reached its fault point.
fn workers_and_faulty_coordinator(
    lines: &std::sync::mpsc::Receiver<String>,
    guard: &Guard,
) -> (Vec<u32>, u32) {
    let pids = wait_for_pids(lines, "is pid ", 2)
        .unwrap_or_else(|e| panic!("the coordinator names its workers: {e}"));
    let at_fault = wait_for_pids(lines, "fault: pid ", 1)
        .unwrap_or_else(|e| panic!("the coordinator reaches its fault: {e}"))[0];
    assert_eq!(
        Some(at_fault),
        guard.0.as_ref().map(std::process::Child::id)
    );
    (pids, at_fault)
}

/// A coordinator SIGKILLed in the middle of writing the checkpoint of its
/// third rule (fault point `write:checkpoint.bin:4`: the first write is
/// the empty state's): the checkpoint on disk is the one after the second
/// rule, whole; the workers exit; `--resume` finishes with the fault-free
/// bytes.
#[test]
fn a_coordinator_killed_while_it_writes_a_checkpoint_resumes_to_the_same_bytes() {
    coordinator_killed_at("write:checkpoint.bin:4", "ckkill", |out| {
        let cp = fuzzy_irl::irl::checkpoint::Checkpoint::load(&out.join("checkpoint.bin"))
            .expect("the second rule's checkpoint, whole");
        assert_eq!(cp.state.rules.len(), 2);
    });
}

/// A coordinator of 2 workers SIGKILLed where it stalls at `fault`, once
/// `at_fault` has looked at its output folder: its workers exit by
/// themselves within seconds, and `learn --resume` finishes the run with
/// the fault-free bytes and leaves nothing behind.
fn coordinator_killed_at(fault: &str, test: &str, at_fault: impl FnOnce(&Path)) {
    let FaultyRun {
        dir: _dir,
        clean,
        out,
        id,
        guard,
        lines,
        ..
    } = faulty_run(test, Some(fault));
    let (pids, _) = workers_and_faulty_coordinator(&lines, &guard);
    at_fault(&out);
    resume_after_killing_the_coordinator(guard, &pids, &out, &id, &clean);
}

/// The coordinator SIGKILLed after it started its workers, before any
/// says hello: `--resume` starts from the empty state's checkpoint.
#[test]
fn a_coordinator_killed_before_its_workers_say_hello_resumes_to_the_same_bytes() {
    coordinator_killed_at("coordinator-hello", "chello", |_| {});
}

/// The coordinator SIGKILLed after it sent the prepare, before the
/// workers' ready.
#[test]
fn a_coordinator_killed_while_its_workers_prepare_resumes_to_the_same_bytes() {
    coordinator_killed_at("coordinator-prepare", "cprep", |_| {});
}

/// The coordinator SIGKILLed after it sent round 2's start, while the
/// workers compute it.
#[test]
fn a_coordinator_killed_mid_round_resumes_to_the_same_bytes() {
    coordinator_killed_at("coordinator-mid-round:2", "cmid", |_| {});
}

/// The coordinator SIGKILLed between rounds: round 1 checkpointed, round
/// 2's start not sent.
#[test]
fn a_coordinator_killed_between_rounds_resumes_to_the_same_bytes() {
    coordinator_killed_at("coordinator-between-rounds:2", "cbetween", |_| {});
}

/// A worker killed with SIGKILL in the middle of the run: the coordinator
/// notices, re-runs the round on the surviving worker, and the rule base is
/// the one of a run without the fault.
#[test]
fn a_killed_worker_does_not_change_the_result() {
    let log = kill_workers_mid_run("wkill", &[1]);
    assert!(log.contains("worker 1 is gone"), "{log}");
    assert!(!log.contains("run in the coordinator"), "{log}");
}

/// Both workers killed: the coordinator runs the islands itself, with the
/// same rule base.
#[test]
fn with_every_worker_killed_the_coordinator_finishes_the_run() {
    let log = kill_workers_mid_run("wall", &[0, 1]);
    assert!(
        log.contains("the islands now run in the coordinator"),
        "{log}"
    );
}

/// Kills the workers `which` with SIGKILL after the first rule of a 2-worker
/// run; checks that the run finishes with the bytes of a fault-free run and
/// leaves nothing behind; returns the coordinator's log.
fn kill_workers_mid_run(test: &str, which: &[usize]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let clean = learn_with(
        &dir.path().join("clean"),
        0,
        &format!("{test}clean"),
        &["--delta", "0.9"],
    );
    let out = dir.path().join("faulty");
    let id = run_id(test);
    let running = running_after_first_rule(&out, &id);
    finish_after_killing(running, which, &out, &id, &clean)
}

/// Waits (at most 30 s) for a line of `lines` holding `marker`.
fn wait_for_line(lines: &std::sync::mpsc::Receiver<String>, marker: &str) -> Option<String> {
    let began = Instant::now();
    loop {
        let left = Duration::from_secs(30).checked_sub(began.elapsed())?;
        let line = lines.recv_timeout(left).ok()?;
        if line.contains(marker) {
            return Some(line);
        }
    }
}

/// A worker stopped with SIGSTOP (not killed) mid-run is taken for dead
/// once it has been stopped for `STOPPED_LIMIT`: its islands move to the other
/// worker. Woken with SIGCONT, it is dismissed and exits, saying so;
/// nothing it computed is applied: the run ends with the fault-free bytes
/// and leaves nothing behind.
#[test]
fn a_stopped_worker_is_taken_for_dead_and_dismissed_when_it_wakes() {
    let FaultyRun {
        dir: _dir,
        clean,
        out,
        id,
        guard,
        lines,
        log,
        ..
    } = faulty_run("stop", None);
    let pids = wait_for_pids(&lines, "is pid ", 2)
        .unwrap_or_else(|e| panic!("the coordinator names its workers: {e}"));
    // Mid-run: once the first rule is committed.
    common::wait_for_progress(&out);
    signal("-STOP", pids[1]);
    let stopped = Instant::now();
    let line = wait_for_line(&lines, "taken for dead").expect("the coordinator gives up on it");
    assert!(line.contains("worker 1"), "{line}");
    assert!(stopped.elapsed() >= fuzzy_irl::transport::remote::coordinator::STOPPED_LIMIT);
    signal("-CONT", pids[1]);
    let log = finish_after_killing_pids((guard, log), &[], &out, &id, &clean);
    assert!(
        log.contains("worker 1: dismissed"),
        "the woken worker was not told: {log}"
    );
    assert!(
        !Path::new(&format!("/proc/{}", pids[1])).exists(),
        "the stopped worker {} is still there",
        pids[1]
    );
}

/// A run of 2 workers (`--delta 0.9`) with fault point `fault` set (none:
/// `None`), its stderr followed: the scratch folder, the fault-free bytes
/// (learned in this process first), the output folder, the run id, the
/// coordinator and its stderr (lines as they come, and all of it at the
/// end).
struct FaultyRun {
    dir: tempfile::TempDir,
    clean: Vec<u8>,
    out: std::path::PathBuf,
    id: String,
    guard: Guard,
    lines: std::sync::mpsc::Receiver<String>,
    log: std::thread::JoinHandle<String>,
}

fn faulty_run(test: &str, fault: Option<&str>) -> FaultyRun {
    let dir = tempfile::tempdir().unwrap();
    let clean = learn_with(
        &dir.path().join("clean"),
        0,
        &format!("{test}clean"),
        &["--delta", "0.9"],
    );
    let out = dir.path().join("faulty");
    let id = run_id(test);
    let mut command = coordinator(&out, 2, &id, &["--delta", "0.9"]);
    if let Some(f) = fault {
        command.env(fuzzy_irl::fault::FAULT_ENV, f);
    }
    let (guard, lines, log) = spawn_logged(command);
    FaultyRun {
        dir,
        clean,
        out,
        id,
        guard,
        lines,
        log,
    }
}

/// A coordinator of 2 workers with `fault` set, until the fault line's
/// pid: a worker stalled at that point, killed there; the run must end
/// within a minute with the fault-free bytes and leave nothing behind.
fn worker_killed_at(fault: &str, test: &str) {
    workers_killed_at(fault, test, 1);
}

/// [`worker_killed_at`] with the `n` workers that reach the fault.
fn workers_killed_at(fault: &str, test: &str, n: usize) -> String {
    let FaultyRun {
        dir: _dir,
        clean,
        out,
        id,
        guard,
        lines,
        log,
        ..
    } = faulty_run(test, Some(fault));
    let pids = wait_for_pids(&lines, "fault: pid ", n)
        .unwrap_or_else(|e| panic!("the worker reaches the fault: {e}"));
    let killed = Instant::now();
    let log = finish_after_killing_pids((guard, log), &pids, &out, &id, &clean);
    assert!(
        killed.elapsed() < Duration::from_secs(60),
        "{fault}: the run took {:?} after the kill",
        killed.elapsed()
    );
    for pid in pids {
        assert!(
            !Path::new(&format!("/proc/{pid}")).exists(),
            "{fault}: the killed worker {pid} is still there (a zombie?)"
        );
    }
    log
}

/// A worker SIGKILLed before it connects (fault point `worker-start`):
/// the run goes on with the other.
#[test]
fn a_worker_killed_before_it_connects_does_not_stop_the_run() {
    worker_killed_at("worker-start:1", "startkill");
}

/// A worker SIGKILLed between rounds (after it sent a round's results,
/// before it reads the next start).
#[test]
fn a_worker_killed_between_rounds_does_not_stop_the_run() {
    worker_killed_at("worker-between-rounds:1", "betweenkill");
}

/// A worker SIGKILLed while it prepares (after the prepare, before it
/// answers ready) does not hang the coordinator: the run goes on with the
/// other worker, ends within seconds with the fault-free bytes, and leaves
/// no process, zombie or resource behind.
#[test]
fn a_worker_killed_while_preparing_does_not_hang_the_run() {
    worker_killed_at("worker-prepare:1", "prepkill");
}

/// Both workers SIGKILLed while they prepare: the coordinator says so and
/// learns in this process (as when every worker dies in a round), with
/// the fault-free bytes.
#[test]
fn every_worker_killed_while_preparing_leaves_the_run_to_the_coordinator() {
    let log = workers_killed_at("worker-prepare", "prepkillall", 2);
    assert!(
        log.contains("every worker died while getting ready"),
        "{log}"
    );
    assert!(
        log.contains("the islands now run in the coordinator"),
        "{log}"
    );
}

/// A coordinator SIGKILLed while its workers prepare (both stalled at
/// `worker-prepare`) leaves its score-tables file in `/dev/shm`; the next
/// coordinator on the host removes it (its pid is dead), and its own run
/// gives the in-process bytes.
#[test]
fn a_coordinator_killed_while_workers_prepare_leaves_no_tables_file_for_long() {
    let FaultyRun {
        dir,
        clean,
        id,
        mut guard,
        lines,
        ..
    } = faulty_run("tabkill", Some("worker-prepare"));
    let pids = wait_for_pids(&lines, "is pid ", 2)
        .unwrap_or_else(|e| panic!("the coordinator names its workers: {e}"));
    wait_for_pids(&lines, "fault: pid ", 2)
        .unwrap_or_else(|e| panic!("both workers stall in their prepare: {e}"));
    let coordinator_pid = guard.0.as_ref().map(std::process::Child::id).unwrap();
    let left = Path::new("/dev/shm").join(format!("fuzzy-irl-{id}.{coordinator_pid}.tables"));
    assert!(left.exists(), "{} is not there", left.display());
    let mut c = guard.0.take().unwrap();
    c.kill().unwrap();
    c.wait().unwrap();
    // The stalled workers never read again: end them here.
    for pid in &pids {
        signal("-9", *pid);
    }
    assert!(
        left.exists(),
        "the killed coordinator's file went away by itself"
    );
    let again = learn_with(
        &dir.path().join("again"),
        2,
        "tabagain",
        &["--delta", "0.9"],
    );
    assert_eq!(again, clean);
    assert!(!left.exists(), "{} outlived the next run", left.display());
}

/// A worker SIGKILLed while the coordinator is in the middle of writing
/// its third checkpoint (paused there by `pause-write:checkpoint.bin:3`,
/// then continued): the coordinator finishes the write, finds the worker
/// dead in the next round, and the run gives the fault-free bytes.
#[test]
fn a_worker_killed_while_the_coordinator_writes_a_checkpoint_does_not_change_the_result() {
    let FaultyRun {
        dir: _dir,
        clean,
        out,
        id,
        guard,
        lines,
        log,
        ..
    } = faulty_run("cpwkill", Some("pause-write:checkpoint.bin:3"));
    let (pids, paused) = workers_and_faulty_coordinator(&lines, &guard);
    let began = Instant::now();
    while !fuzzy_irl::transport::supervise::process_stopped(paused) {
        assert!(
            began.elapsed() < Duration::from_secs(10),
            "it never stopped"
        );
        std::thread::yield_now();
    }
    signal("-9", pids[1]);
    signal("-CONT", paused);
    let log = finish_after_killing_pids((guard, log), &[], &out, &id, &clean);
    assert!(log.contains("worker 1 is gone"), "{log}");
}

/// A stop signal mid-run (SIGINT, SIGTERM and SIGHUP in turn, to the
/// coordinator while it waits for a round of a worker stalled at a fault
/// point): the coordinator exits 130 within seconds, saying it was
/// interrupted, writes no rule base, and leaves no worker process,
/// iceoryx2 resource or tables file behind, the stalled worker included.
#[test]
fn a_stop_signal_mid_run_ends_the_run_and_its_workers_cleanly() {
    for sig in ["-INT", "-TERM", "-HUP"] {
        let FaultyRun {
            dir: _dir,
            out,
            id,
            mut guard,
            lines,
            log,
            ..
        } = faulty_run(
            &format!("sig{}", &sig[1..]),
            Some("worker-between-rounds:1"),
        );
        let workers = wait_for_pids(&lines, "is pid ", 2)
            .unwrap_or_else(|e| panic!("the coordinator names its workers: {e}"));
        let stalled = wait_for_pids(&lines, "fault: pid ", 1)
            .unwrap_or_else(|e| panic!("the worker reaches the fault: {e}"))[0];
        signal(sig, guard.0.as_ref().unwrap().id());
        let mut c = guard.0.take().unwrap();
        let status = exit_within(
            &mut c,
            Duration::from_secs(60),
            "the coordinator did not end after the signal",
        );
        let log = log.join().unwrap();
        assert_eq!(status.code(), Some(130), "{sig}: {log}");
        // One line says how to go on, with the worker flags given and
        // without those the checkpoint holds (--config, --islands, --delta).
        let resume = format!(
            "interrupted; resume with: fuzzy-irl learn --resume {} --workers 2 --worker-bin {} --run-id {id} --checkpoint-interval-s 0",
            out.display(),
            worker_bin().display()
        );
        assert!(log.contains(&resume), "{sig}: {log}");
        assert!(!log.contains("transport failure"), "{sig}: {log}");
        assert!(!out.join("rules.json").exists(), "{sig}: {log}");
        for pid in workers.iter().chain([&stalled]) {
            assert!(
                !Path::new(&format!("/proc/{pid}")).exists(),
                "{sig}: worker {pid} is still there: {log}"
            );
        }
        assert_nothing_left(&id);
    }
}

/// `/dev/shm` too small for the score tables (a 16 MB tmpfs mounted over
/// it in a mount namespace of the run's own: root only, skipped
/// otherwise, see `common::privileged`; the mount goes with the namespace): the coordinator says it
/// cannot build them there instead of dying of a SIGBUS on a write through
/// the map, builds them in memory, each worker builds its own, and the
/// rule base is the in-process one.
#[test]
fn a_full_dev_shm_is_said_and_the_run_gives_the_in_process_bytes() {
    // Root only: a skip said on stdout, a failure in CI (common::privileged).
    if !common::privileged::can_run(common::privileged::Need::Mounts) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = |name: &str| dir.path().join(name).display().to_string();
    let flags = ["learn", "--islands", "2", "--max-rules", "2"];
    let o = Command::new(BIN)
        .args(flags)
        .args(["--quiet", "--out", &out("w0")])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let id = run_id("fullshm");
    let script = format!(
        "mount -t tmpfs -o size=16m tmpfs /dev/shm && exec {BIN} {} --workers 2 --threads 1 --worker-bin {} --run-id {id} --out {}",
        flags.join(" "),
        worker_bin().display(),
        out("w2")
    );
    let o = Command::new("unshare")
        .args(["-m", "sh", "-c", &script])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("cannot build the score tables in") && stderr.contains("No space left"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(dir.path().join("w2/rules.json")).unwrap(),
        std::fs::read(dir.path().join("w0/rules.json")).unwrap()
    );
}

/// A worker started for a coordinator of another message protocol (a
/// binary of another build) ends at once, saying both.
#[test]
fn a_worker_of_another_protocol_ends_at_once_saying_so() {
    let o = Command::new(worker_bin())
        .args([
            "--run-id",
            "test-protocol",
            "--index",
            "0",
            "--workers",
            "1",
        ])
        .args(["--protocol", "999"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("protocol") && err.contains("999"), "{err}");
}
