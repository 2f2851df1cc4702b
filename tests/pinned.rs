//! Pins the exact bytes of `rules.json` for three fixed runs (different δ,
//! seed, island count and evaluator; one through two worker processes), so
//! a refactor or a rework of hot code that changes a single draw or a
//! single digit fails here. The hashes were taken before the layout move
//! of issue 9; change them only with a stated reason (a deliberate change
//! of draw order or of the file format). Changed once since, for the
//! format: the file's `config` gained `"examples": null` (issue 30; the
//! rules themselves were checked equal).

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
        "e4a76886d4c7a3bf2722940951a1c749e38c7b0eed666bd66c4409091875df63"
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
        "f95d049ecc8cb971f1c10f50db4054730870f5a413d6e812915ce90bdeb0916c"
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

const SCAN_RUN_SHA256: &str = "01d7e14353eefffa6ae146d70d08211b79aa038f99763d7e4593e75ed3c1bd18";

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

/// The SHA-256 of `simulate`'s `paths.json` (every control step's
/// position, full precision) and `metrics.json` (its `rules` path left
/// out) for the shipped 85-rule base on the 12 validation maps and two
/// evaluation maps, 2 runs each: a faster simulator, perception or
/// inference must drive exactly these trajectories. Taken at commit
/// 3d6bec5.
#[test]
fn simulated_trajectories_are_pinned() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = dir.path().join("sim");
    let eval = |m: &str| root.join("configs/suites/evaluation").join(m);
    let o = Command::new(BIN)
        .args(["simulate", "--quiet", "--runs", "2", "--rules"])
        .arg(root.join("examples/refined-rules.json"))
        .args(["--suite", "validation"])
        .arg("--env")
        .arg(eval("eval-00.toml"))
        .arg("--env")
        .arg(eval("eval-10.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .expect("the binary runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sha = |bytes: &[u8]| -> String {
        Sha256::digest(bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    };
    let paths = std::fs::read(out.join("paths.json")).unwrap();
    let mut metrics = common::json(&out.join("metrics.json"));
    metrics.as_object_mut().unwrap().remove("rules");
    let metrics = serde_json::to_vec(&metrics).unwrap();
    assert_eq!(
        (sha(&paths), sha(&metrics)),
        (
            String::from("099bf4596ff6f949b5c6e9a7b7b49b74987c841eb3cf022a1d02ab9cce3d9a84"),
            String::from("df4890f96da9e009c6703403b0d9dfc54db80e2b521d7bd642211e2a5ec826dd")
        )
    );
}
