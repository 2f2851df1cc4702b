//! What a failed run says and leaves: a Zenoh worker with no coordinator
//! says only this program's words, and a run whose workers never come
//! leaves nothing it made (docs/dev/testing.md, "What a failed run
//! leaves"). Stops by signal are in `tests/signals.rs` and
//! `tests/worker_faults.rs`.

#![cfg(feature = "iceoryx2")]

use std::process::Command;

mod common;

use common::BIN;
use common::workers::{free_port, run_id};

/// A Zenoh worker started by hand with no coordinator at its endpoint
/// says so in this program's words alone, once its join timeout is up:
/// its first line and one error naming the endpoint and the wait, exit 1;
/// nothing of Zenoh's own (its "Unable to connect" line, a path into the
/// build machine's crate registry).
#[cfg(feature = "zenoh")]
#[test]
fn a_zenoh_worker_with_no_coordinator_says_so_in_its_own_words() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("run.key");
    std::fs::write(&key, format!("{}\n", "ab".repeat(32))).unwrap();
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let o = Command::new(BIN)
        .args(["worker", "--run-id", "nocoord", "--transport", "zenoh"])
        .args(["--connect", &endpoint, "--key-file"])
        .arg(&key)
        .args(["--join-timeout-s", "1", "--threads", "1"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 2, "{err}");
    assert!(
        lines[0].starts_with("fuzzy-irl-worker asking to join run nocoord (pid "),
        "{err}"
    );
    assert!(
        lines[1].contains("error: timed out after 1.0 s waiting for the coordinator's endpoint")
            && lines[1].contains(&endpoint),
        "{err}"
    );
    for leak in [".rs:", ".cargo", "registry", "Unable to connect"] {
        assert!(!err.contains(leak), "`{leak}` reached stderr: {err}");
    }
}

/// A run that ends with exit 1 before any work leaves nothing it made: a
/// coordinator whose workers never join (over iceoryx2 and Zenoh) removes
/// its empty checkpoint and the folder it made (an existing folder stays,
/// empty), and `refine` and `study` whose workers cannot start make no
/// folder (docs/dev/testing.md, "What a failed run leaves").
#[test]
fn a_run_whose_workers_never_come_leaves_nothing_it_made() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("run.key");
    let mut transports = vec![vec!["--transport", "iceoryx2"]];
    if cfg!(feature = "zenoh") {
        transports.push(vec![
            "--transport",
            "zenoh",
            "--key-file",
            key.to_str().unwrap(),
        ]);
    }
    for (t, flags) in transports.iter().enumerate() {
        for existing in [false, true] {
            let out = dir.path().join(format!("c{t}{existing}"));
            if existing {
                std::fs::create_dir(&out).unwrap();
            }
            let id = run_id(&format!("never{t}{existing}"));
            let o = Command::new(BIN)
                .args(["coordinator", "--quiet", "--workers", "1", "--run-id", &id])
                .args(["--connect-timeout-s", "1", "--out"])
                .arg(&out)
                .args(flags)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{flags:?}: {err}");
            assert!(err.contains("did not join"), "{flags:?}: {err}");
            assert_eq!(out.exists(), existing, "{flags:?}: {err}");
            if existing {
                assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0, "{flags:?}");
            }
        }
    }
    let rules = common::small_rules(dir.path());
    let no_worker = ["--workers", "1", "--worker-bin", "/bin/false"];
    for (name, args) in [
        (
            "refine",
            vec![
                "refine",
                "--quiet",
                "--rules",
                rules.to_str().unwrap(),
                "--suite",
                "training:2",
            ],
        ),
        (
            "study",
            vec![
                "study", "--quiet", "--deltas", "0.5", "--seeds", "1", "--runs", "1",
            ],
        ),
    ] {
        let out = dir.path().join(name);
        let o = Command::new(BIN)
            .args(&args)
            .args(no_worker)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains("before connecting"), "{name}: {err}");
        assert!(!out.exists(), "{name} left its folder: {err}");
    }
}
