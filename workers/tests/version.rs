//! The worker binary builds and answers.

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
fn worker_rejects_unknown_arguments_with_code_2() {
    let o = Command::new(env!("CARGO_BIN_EXE_fuzzy-irl-worker"))
        .arg("--bogus")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
