//! End-to-end tests of the island model across processes: the coordinator
//! (`fuzzy-irl learn --workers N`) and its `fuzzy-irl-worker` children over
//! iceoryx2. Each test uses its own run id, so tests running at the same
//! time never share services.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_fuzzy-irl");

fn worker_bin() -> PathBuf {
    let p = Path::new(BIN).with_file_name("fuzzy-irl-worker");
    assert!(
        p.is_file(),
        "{} is missing: run the tests with `cargo test --release --workspace`",
        p.display()
    );
    p
}

fn run_id(test: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    format!("test-{test}-{}-{nanos}", std::process::id())
}

/// A child process that is killed if the test fails before it ends.
struct Guard(Option<Child>);

impl Guard {
    fn wait(mut self, limit: Duration) -> Output {
        let mut child = self.0.take().unwrap();
        let start = Instant::now();
        while child.try_wait().unwrap().is_none() {
            if start.elapsed() > limit {
                let _ = child.kill();
                panic!("the coordinator did not finish within {limit:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        child.wait_with_output().unwrap()
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(c) = &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn learn(out: &Path, workers: u32, test: &str) -> Vec<u8> {
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small.toml");
    let child = Command::new(BIN)
        .args(["learn", "--quiet", "--islands", "3", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(out)
        .args(["--workers", &workers.to_string(), "--run-id", &run_id(test)])
        .arg("--worker-bin")
        .arg(worker_bin())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = Guard(Some(child)).wait(Duration::from_secs(120));
    assert!(
        o.status.success(),
        "workers {workers}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::read(out.join("rules.json")).unwrap()
}

#[test]
fn one_and_two_worker_processes_give_the_in_process_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let in_process = learn(&dir.path().join("w0"), 0, "same0");
    assert_eq!(learn(&dir.path().join("w1"), 1, "same1"), in_process);
    assert_eq!(learn(&dir.path().join("w2"), 2, "same2"), in_process);
    // More workers than islands: the extra worker simply has no island.
    assert_eq!(learn(&dir.path().join("w4"), 4, "same4"), in_process);
}

#[test]
fn two_runs_at_the_same_time_do_not_mix() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    let (ra, rb) = std::thread::scope(|s| {
        let ha = s.spawn(|| learn(&a, 2, "paraA"));
        let hb = s.spawn(|| learn(&b, 2, "paraB"));
        (ha.join().unwrap(), hb.join().unwrap())
    });
    assert_eq!(ra, rb);
    assert_eq!(ra, learn(&dir.path().join("c"), 0, "paraC"));
}

#[test]
fn a_missing_worker_binary_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(BIN)
        .args([
            "learn",
            "--quiet",
            "--workers",
            "1",
            "--worker-bin",
            "/nonexistent/worker",
            "--out",
        ])
        .arg(dir.path().join("o"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/worker"));
}
