//! Pins the exact bytes of `rules.json` for three fixed runs (different δ,
//! seed, island count and evaluator; one through two worker processes), so
//! a refactor or a rework of hot code that changes a single draw or a
//! single digit fails here. The hashes were taken before the layout move
//! of issue 9; change them only with a stated reason (a deliberate change
//! of draw order or of the file format).

use std::path::Path;
use std::process::Command;

use sha2::{Digest, Sha256};

mod common;

#[cfg(feature = "iceoryx2")]
use common::worker_bin;
use common::{BIN, small};

/// Runs `learn` into a fresh directory and returns the SHA-256 of its
/// `rules.json`, in hex.
fn rules_sha256(args: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = Command::new(BIN)
        .arg("learn")
        .arg("--quiet")
        .arg("--out")
        .arg(&out)
        .args(args)
        .output()
        .expect("the binary runs");
    assert!(
        o.status.success(),
        "learn {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let bytes = std::fs::read(out.join("rules.json")).unwrap();
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn paper_grid_one_island_first_40_rules() {
    assert_eq!(
        rules_sha256(&[
            "--delta",
            "0.3",
            "--seed",
            "3",
            "--islands",
            "1",
            "--max-rules",
            "40"
        ]),
        "bdcc60e608785c8dea00d89acda62950a24d8978abcac4b9fe8ad10d517cec2c"
    );
}

#[test]
fn small_grid_three_islands_complete() {
    let cfg = small();
    assert_eq!(
        rules_sha256(&[
            "--config",
            cfg.to_str().unwrap(),
            "--delta",
            "0.5",
            "--seed",
            "5",
            "--islands",
            "3"
        ]),
        "166d94090f66dd813a1e620990fc9238705eb5ebc1850170c0fa953e968e6695"
    );
}

/// The run pinned in-process and through two workers: small grid, δ = 0.4,
/// seed 11, K = 2, the `scan` evaluator.
fn scan_run(cfg: &Path) -> Vec<&str> {
    vec![
        "--config",
        cfg.to_str().unwrap(),
        "--delta",
        "0.4",
        "--seed",
        "11",
        "--islands",
        "2",
        "--evaluator",
        "scan",
    ]
}

const SCAN_RUN_SHA256: &str = "739805fd5d72660e59d177892e79e80b7d6fdf930d19a02bbecfd204430bed2b";

#[cfg(feature = "iceoryx2")]
#[test]
fn small_grid_two_islands_scan_two_workers() {
    let cfg = small();
    let worker = worker_bin();
    let id = format!("test-pinned-{}", std::process::id());
    let mut args = scan_run(&cfg);
    args.extend([
        "--workers",
        "2",
        "--run-id",
        &id,
        "--worker-bin",
        worker.to_str().unwrap(),
    ]);
    assert_eq!(rules_sha256(&args), SCAN_RUN_SHA256);
}

/// The same run in-process gives the same bytes as through the workers.
#[test]
fn small_grid_two_islands_scan_in_process() {
    let cfg = small();
    let args = scan_run(&cfg);
    assert_eq!(rules_sha256(&args), SCAN_RUN_SHA256);
}
