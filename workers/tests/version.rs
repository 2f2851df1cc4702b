//! The worker binary builds, answers and checks its arguments.

use std::process::Command;

#[test]
fn worker_reports_its_version() {
    let o = Command::new(env!("CARGO_BIN_EXE_fuzzy-irl-worker"))
        .arg("--version")
        .output()
        .unwrap();
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        s.trim_end(),
        format!("fuzzy-irl-worker {}", env!("CARGO_PKG_VERSION"))
    );
}

#[test]
fn worker_rejects_bad_arguments_with_code_2() {
    let bin = env!("CARGO_BIN_EXE_fuzzy-irl-worker");
    // Each refused for its own reason, named in the message.
    for (args, said) in [
        (&["--bogus"][..], "unexpected argument '--bogus'"),
        (
            &["--run-id", "x", "--index", "2", "--workers", "2"][..],
            "--index: expected 0 <= index < workers, got index 2 of 2 workers",
        ),
        (
            &["--run-id", "a/b", "--index", "0", "--workers", "1"][..],
            "--run-id: expected 1 to 64 ASCII letters",
        ),
        (
            &["--run-id", "x", "--threads", "0"][..],
            "--threads: expected at least 1 thread, got 0",
        ),
    ] {
        let o = Command::new(bin).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(said), "{args:?}: {err}");
    }
}

#[test]
fn worker_without_a_coordinator_exits_on_its_own() {
    let id = format!("orphan-{}", std::process::id());
    let o = Command::new(env!("CARGO_BIN_EXE_fuzzy-irl-worker"))
        .args([
            "--run-id",
            &id,
            "--index",
            "0",
            "--workers",
            "1",
            "--orphan-timeout-s",
            "0.5",
            "--threads",
            "3",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("coordinator is gone"), "{err}");
    // Its thread pool has the size it was given.
    assert!(
        err.contains("(pid ") && err.contains(", 3 threads)"),
        "{err}"
    );
}
