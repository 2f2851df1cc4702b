//! Helpers shared by the end-to-end tests: the binaries and the small test
//! configuration.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

pub mod netns;
pub mod privileged;
pub mod refine;
#[cfg(feature = "iceoryx2")]
pub mod workers;

/// The `fuzzy-irl` binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_fuzzy-irl");

/// `tests/data/small.toml`: Table 1's universes on a coarser grid (840
/// examples, 81 actions), the paper's GA.
pub fn small() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small.toml")
}

/// The `fuzzy-irl-worker` binary beside `fuzzy-irl` (built by
/// `cargo test --release --workspace`).
pub fn worker_bin() -> PathBuf {
    let p = Path::new(BIN).with_file_name("fuzzy-irl-worker");
    assert!(
        p.is_file(),
        "{} is missing: run the tests with `cargo test --release --workspace`",
        p.display()
    );
    p
}

/// Runs `fuzzy-irl` with `args`.
pub fn run(args: &[&str]) -> std::process::Output {
    std::process::Command::new(BIN)
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Runs `fuzzy-irl` with `args` and asserts that it succeeded.
pub fn ok(args: &[&str]) -> std::process::Output {
    let o = run(args);
    assert!(
        o.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Learns a rule base with the small configuration into `dir/learn`;
/// returns its `rules.json`.
pub fn small_rules(dir: &Path) -> PathBuf {
    let out = dir.join("learn");
    ok(&[
        "learn",
        "--quiet",
        "--config",
        small().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    out.join("rules.json")
}

/// Whether `out/checkpoint.bin` is there and holds some progress: for a
/// learning run (which checkpoints its empty state first) at least one
/// rule; for a refinement run (a file `learn` cannot read), its first
/// generation.
pub fn checkpoint_shows_progress(out: &Path) -> bool {
    let path = out.join("checkpoint.bin");
    if !path.exists() {
        return false;
    }
    match fuzzy_irl::irl::checkpoint::Checkpoint::load(&path) {
        Ok(cp) => !cp.state.rules.is_empty(),
        Err(_) => fuzzy_irl::refine::RefineCheckpoint::load(&path).is_ok(),
    }
}

/// Waits (polling) until [`checkpoint_shows_progress`] for `out`; fails
/// after a minute.
pub fn wait_for_progress(out: &Path) {
    let start = std::time::Instant::now();
    while !checkpoint_shows_progress(out) {
        assert!(
            start.elapsed() < std::time::Duration::from_secs(60),
            "no checkpoint with progress appeared in {}",
            out.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// Sends `signal` (`-9`, `-STOP`, `-CONT`, …) to process `pid`.
pub fn signal(signal: &str, pid: u32) {
    let s = std::process::Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .expect("kill runs");
    assert!(s.success(), "kill {signal} {pid}");
}

/// Waits (at most `limit`) for `path` to exist; fails naming it.
pub fn wait_for_file(path: &Path, limit: std::time::Duration) {
    let began = std::time::Instant::now();
    while !path.exists() {
        assert!(began.elapsed() < limit, "no {}", path.display());
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// The exit status of `child` once it ends; kills it and fails, saying
/// `what` did not happen, after `limit`.
pub fn exit_within(
    child: &mut std::process::Child,
    limit: std::time::Duration,
    what: &str,
) -> std::process::ExitStatus {
    let began = std::time::Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if began.elapsed() > limit {
            let _ = child.kill();
            panic!("{what} within {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// The value at `path` in `v`: keys and array indices joined by dots
/// (`chosen.completed`, `rules.0.inputs.1.a`). Fails, naming the path and
/// what is there, when a key or index is missing: a renamed field is a
/// failure, never a `None` that compares equal to another `None`.
pub fn at<'a>(v: &'a serde_json::Value, path: &str) -> &'a serde_json::Value {
    let mut here = v;
    for (depth, step) in path.split('.').enumerate() {
        let next = match step.parse::<usize>() {
            Ok(i) => here.get(i),
            Err(_) => here.get(step),
        };
        here = next.unwrap_or_else(|| {
            let walked: Vec<&str> = path.split('.').take(depth).collect();
            let keys: Vec<&String> = here
                .as_object()
                .map(|o| o.keys().collect())
                .unwrap_or_default();
            panic!(
                "no `{step}` at `{}` (looking for `{path}`); there: {keys:?}",
                walked.join(".")
            )
        });
    }
    here
}

/// [`at`], an unsigned integer (fails otherwise).
pub fn u64_at(v: &serde_json::Value, path: &str) -> u64 {
    let x = at(v, path);
    x.as_u64()
        .unwrap_or_else(|| panic!("`{path}` is {x}, not an unsigned integer"))
}

/// [`at`], a number (fails otherwise).
pub fn f64_at(v: &serde_json::Value, path: &str) -> f64 {
    let x = at(v, path);
    x.as_f64()
        .unwrap_or_else(|| panic!("`{path}` is {x}, not a number"))
}

/// [`at`], an array (fails otherwise).
pub fn array_at<'a>(v: &'a serde_json::Value, path: &str) -> &'a Vec<serde_json::Value> {
    let x = at(v, path);
    x.as_array()
        .unwrap_or_else(|| panic!("`{path}` is {x}, not an array"))
}

/// [`at`], an array of unsigned integers (fails on anything else in it).
pub fn u64s_at(v: &serde_json::Value, path: &str) -> Vec<u64> {
    (0..array_at(v, path).len())
        .map(|i| u64_at(v, &format!("{path}.{i}")))
        .collect()
}

/// A JSON file, parsed.
pub fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// A child process that is killed (by pid) and reaped if the test ends,
/// or fails, before it does.
pub struct Guard(pub Option<std::process::Child>);

impl Guard {
    /// Its output once it ends; kills it and fails after `limit`.
    pub fn wait(mut self, limit: std::time::Duration) -> std::process::Output {
        let mut child = self.0.take().unwrap();
        let start = std::time::Instant::now();
        while child.try_wait().unwrap().is_none() {
            if start.elapsed() > limit {
                let _ = child.kill();
                let said = child
                    .wait_with_output()
                    .map(|o| String::from_utf8_lossy(&o.stderr).into_owned())
                    .unwrap_or_default();
                panic!("a process did not finish within {limit:?}; its stderr:\n{said}");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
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
