//! End-to-end tests of a study farmed over worker processes (`study
//! --workers N`, `coordinator --study FILE`): whole points handed out, the
//! in-process study's bytes whatever the workers do (16 on a 2-core host,
//! one killed mid-point, workers started by hand, a coordinator killed
//! and the study run again), and the flags a study
//! coordinator refuses.
#![cfg(feature = "iceoryx2")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

mod common;

use common::workers::{assert_nothing_left, run_id, spawn_logged, wait_for_pids, wait_until_gone};
use common::{BIN, Guard, exit_within, signal, small, worker_bin};

/// The three points every test here studies.
const DELTAS: &str = "0.3,0.6,0.9";

/// `study` of [`DELTAS`], one seed, one run per environment, with the
/// small learner config, into `out`, with `extra` flags.
fn study(out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(["study", "--seeds", "1", "--runs", "1", "--deltas", DELTAS])
        .arg("--config")
        .arg(small())
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn output(c: &mut Command) -> Output {
    let o = Guard(Some(c.spawn().unwrap())).wait(Duration::from_secs(300));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// What a study's bytes are, timing aside: `study.json` with every
/// point's `learn_wall_s` zeroed, and each point's `rules.json`.
fn study_bytes(out: &Path) -> (serde_json::Value, Vec<(String, Vec<u8>)>) {
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("study.json")).unwrap()).unwrap();
    for p in json["points"].as_array_mut().unwrap() {
        p["learn_wall_s"] = 0.into();
    }
    let mut rules: Vec<(String, Vec<u8>)> = std::fs::read_dir(out.join("points"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|d| {
            let name = d.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(d.join("rules.json")).unwrap())
        })
        .collect();
    rules.sort();
    (json, rules)
}

/// The in-process study's bytes, in `dir/in`.
fn in_process(dir: &Path) -> (serde_json::Value, Vec<(String, Vec<u8>)>) {
    let out = dir.join("in");
    output(&mut study(&out, &["--quiet"]));
    let bytes = study_bytes(&out);
    assert_eq!(bytes.1.len(), 3, "three points");
    bytes
}

/// Sixteen workers on a 2-core host (13 of them never get a point) finish
/// with the in-process bytes.
#[test]
fn sixteen_workers_oversubscribed_give_the_in_process_study() {
    let dir = tempfile::tempdir().unwrap();
    let clean = in_process(dir.path());
    let out = dir.path().join("w16");
    let id = run_id("study16");
    output(&mut study(
        &out,
        &["--quiet", "--workers", "16", "--run-id", &id],
    ));
    assert_eq!(study_bytes(&out), clean);
    assert_nothing_left(&id);
}

/// A worker SIGKILLed in the middle of a point (fault point
/// `worker-mid-study`, after the point's first rule): its point is learned
/// again by the other worker, and the study is the in-process one.
#[test]
fn a_worker_killed_mid_point_costs_its_point_not_the_study() {
    let dir = tempfile::tempdir().unwrap();
    let clean = in_process(dir.path());
    let out = dir.path().join("killed");
    let id = run_id("studykill");
    let mut c = study(&out, &["--workers", "2", "--run-id", &id]);
    c.env("FUZZY_IRL_FAULT", "worker-mid-study:1")
        .arg("--worker-bin")
        .arg(worker_bin());
    let (mut guard, lines, log) = spawn_logged(c);
    let pid = wait_for_pids(&lines, "fault: pid ", 1)
        .unwrap_or_else(|e| panic!("worker 1 reaches the fault: {e}"))[0];
    signal("-9", pid);
    let mut child = guard.0.take().unwrap();
    let status = exit_within(
        &mut child,
        Duration::from_secs(300),
        "the study did not finish after its worker was killed",
    );
    let log = log.join().unwrap();
    assert!(status.success(), "{log}");
    assert!(log.contains("worker 1 is gone"), "{log}");
    assert_eq!(study_bytes(&out), clean);
    assert_nothing_left(&id);
}

/// `coordinator --study FILE` with two workers started by hand: the
/// in-process study, into `--out`.
#[test]
fn a_study_coordinator_farms_its_points_to_workers_started_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let clean = in_process(dir.path());
    std::fs::copy(small(), dir.path().join("small.toml")).unwrap();
    let file = dir.path().join("study.toml");
    std::fs::write(
        &file,
        "deltas = [0.3, 0.6, 0.9]\nseeds = 1\nruns_per_env = 1\nconfig = \"small.toml\"\n",
    )
    .unwrap();
    let out = dir.path().join("coordinated");
    let id = run_id("studycoord");
    let mut c = Command::new(BIN);
    c.arg("coordinator")
        .arg("--study")
        .arg(&file)
        .args(["--workers", "2", "--run-id", &id, "--quiet", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let coordinator = Guard(Some(c.spawn().unwrap()));
    let workers: Vec<Guard> = (0..2)
        .map(|_| {
            let w = Command::new(BIN)
                .args(["worker", "--run-id", &id, "--threads", "1"])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            Guard(Some(w))
        })
        .collect();
    let o = coordinator.wait(Duration::from_secs(300));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for w in workers {
        let o = w.wait(Duration::from_secs(60));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(study_bytes(&out), clean);
    assert_nothing_left(&id);
}

/// What `coordinator --study` refuses before anything is written (exit 2):
/// the flags of one learning run, and a study file that is not there.
#[test]
fn a_study_coordinator_refuses_the_flags_of_one_run() {
    let dir = tempfile::tempdir().unwrap();
    let file: PathBuf = dir.path().join("study.toml");
    std::fs::write(&file, "deltas = [0.6]\nseeds = 1\nruns_per_env = 1\n").unwrap();
    let out = dir.path().join("o");
    let run = |extra: &[&str], study: &Path| {
        Command::new(BIN)
            .arg("coordinator")
            .arg("--study")
            .arg(study)
            .args(["--workers", "1", "--run-id", "refused", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    for (extra, says) in [
        (&["--delta", "0.3"][..], "--delta: not with --study"),
        (&["--seed", "4"][..], "--seed: not with --study"),
        (&["--islands", "3"][..], "--islands: not with --study"),
    ] {
        let o = run(extra, &file);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(says), "{extra:?}: {err}");
    }
    let o = run(&[], &dir.path().join("missing.toml"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("missing.toml"), "{err}");
    assert!(!out.exists(), "nothing is written");
}

/// A study coordinator SIGKILLed while it rewrites `study.json` after its
/// second point (fault point `write:study.json:3`: the first write is the
/// empty study's): the file on disk is the one after the first point,
/// whole; the workers exit by themselves; the same command again skips
/// that point and ends with the in-process bytes.
#[test]
fn a_study_coordinator_killed_mid_write_resumes_to_the_same_study() {
    let dir = tempfile::tempdir().unwrap();
    let clean = in_process(dir.path());
    let out = dir.path().join("resumed");
    let id = run_id("studyresume");
    let workers = ["--workers", "2", "--run-id", id.as_str()];
    let mut c = study(&out, &workers);
    c.env("FUZZY_IRL_FAULT", "write:study.json:3")
        .arg("--worker-bin")
        .arg(worker_bin());
    let (mut guard, lines, log) = spawn_logged(c);
    let pids = wait_for_pids(&lines, "is pid ", 2)
        .unwrap_or_else(|e| panic!("the coordinator names its workers: {e}"));
    let at_fault = wait_for_pids(&lines, "fault: pid ", 1)
        .unwrap_or_else(|e| panic!("the coordinator reaches its fault: {e}"))[0];
    let mut child = guard.0.take().unwrap();
    assert_eq!(at_fault, child.id());
    child.kill().unwrap();
    child.wait().unwrap();
    drop(log);
    wait_until_gone(
        &pids,
        Duration::from_secs(30),
        "workers that outlived their coordinator",
    );
    let on_disk: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("study.json")).unwrap()).unwrap();
    assert_eq!(on_disk["points"].as_array().unwrap().len(), 1, "{on_disk}");
    let o = output(&mut study(&out, &["--workers", "2"]));
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("1 of 3 point(s) already in"), "{said}");
    assert_eq!(study_bytes(&out), clean);
    assert_nothing_left(&id);
}

/// A point that cannot be recorded (its folder taken by a file) ends a
/// farmed study with its error (exit 1), the workers stopped, as it ends
/// one in this process.
#[test]
fn a_point_that_cannot_be_recorded_ends_the_farmed_study() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("failed");
    std::fs::create_dir_all(out.join("points")).unwrap();
    std::fs::write(out.join("points/delta-0.9-seed-1"), "not a folder").unwrap();
    let id = run_id("studyfail");
    let o = Guard(Some(
        study(&out, &["--quiet", "--workers", "2", "--run-id", &id])
            .spawn()
            .unwrap(),
    ))
    .wait(Duration::from_secs(300));
    let said = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{said}");
    assert!(said.contains("delta-0.9-seed-1"), "{said}");
    assert_nothing_left(&id);
}
