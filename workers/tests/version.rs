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
    assert!(s.starts_with("fuzzy-irl-worker "), "{s}");
}

#[test]
fn worker_rejects_bad_arguments_with_code_2() {
    let bin = env!("CARGO_BIN_EXE_fuzzy-irl-worker");
    for args in [
        &["--bogus"][..],
        &["--run-id", "x", "--index", "2", "--workers", "2"][..],
        &["--run-id", "a/b", "--index", "0", "--workers", "1"][..],
    ] {
        let o = Command::new(bin).args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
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
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("coordinator is gone"));
}
