//! Exit 130 for each stop signal the binary handles (SIGINT, SIGTERM,
//! SIGHUP) in a process that hosts no workers: `learn` and `refine`
//! stopped mid-write of their checkpoint (a fault point stalls them
//! there, so the signal lands mid-run without any timing guess) end at
//! once with 130, leave no rule base, and say in one line how to resume,
//! a command that then runs to the end. The same three signals to a
//! coordinator with workers are in `tests/worker_faults.rs`
//! (`a_stop_signal_mid_run_ends_the_run_and_its_workers_cleanly`).

use std::io::BufRead;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

mod common;

use common::{BIN, Guard, exit_within, signal, small, small_rules};

/// The signals, as `kill` names them.
const SIGNALS: [&str; 3] = ["-INT", "-TERM", "-HUP"];

/// Runs `args` (writing into `out`) with a stall at the second write of
/// checkpoint.bin, sends `sig` once it stalls, and checks the exit: 130,
/// no rules.json, no checkpoint that does not load, and one line that says
/// how to resume, which is then run to its end.
fn stopped_mid_run(args: &[&str], out: &Path, sig: &str) {
    let mut child = Command::new(BIN)
        .args(args)
        .arg("--out")
        .arg(out)
        .env(fuzzy_irl::fault::FAULT_ENV, "write:checkpoint.bin:2")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let mut guard = Guard(Some(child));
    let mut said = String::new();
    let mut lines = std::io::BufReader::new(stderr).lines();
    for line in lines.by_ref() {
        let line = line.unwrap();
        said.push_str(&line);
        said.push('\n');
        if line.contains("fault: pid ") && line.contains("stalls at write:checkpoint.bin:2") {
            break;
        }
    }
    assert!(
        said.contains("stalls at"),
        "{args:?}: never stalled: {said}"
    );
    let mut c = guard.0.take().unwrap();
    signal(sig, c.id());
    let status = exit_within(&mut c, Duration::from_secs(30), "no exit after the signal");
    assert_eq!(status.code(), Some(130), "{args:?} {sig}: {said}");
    assert!(!out.join("rules.json").exists(), "{args:?} {sig}");
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    let prefix = format!(
        "interrupted; resume with: fuzzy-irl {} --resume {}",
        args[0],
        out.display()
    );
    let hint: Vec<&String> = rest
        .iter()
        .filter(|l| l.starts_with("interrupted"))
        .collect();
    assert_eq!(hint.len(), 1, "{args:?} {sig}: {rest:?}");
    assert!(hint[0].starts_with(&prefix), "{args:?} {sig}: {rest:?}");
    // The line is a command that goes on to the end.
    let words: Vec<&str> = hint[0]["interrupted; resume with: fuzzy-irl ".len()..]
        .split(' ')
        .collect();
    let o = Command::new(BIN).args(&words).output().unwrap();
    assert!(
        o.status.success(),
        "{words:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.join("rules.json").is_file(), "{words:?}");
}

#[test]
fn learn_without_workers_exits_130_on_each_stop_signal() {
    let dir = tempfile::tempdir().unwrap();
    let config = small();
    let config = config.to_str().unwrap();
    for sig in SIGNALS {
        let out = dir.path().join(format!("learn{sig}"));
        let args = [
            "learn",
            "--quiet",
            "--config",
            config,
            "--checkpoint-interval-s",
            "0",
        ];
        stopped_mid_run(&args, &out, sig);
        // The first checkpoint (the empty state) is whole: the run resumes.
        fuzzy_irl::irl::checkpoint::Checkpoint::load(&out.join("checkpoint.bin"))
            .unwrap_or_else(|e| panic!("{sig}: {e}"));
    }
}

#[test]
fn refine_without_workers_exits_130_on_each_stop_signal() {
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let rules = rules.to_str().unwrap();
    for sig in SIGNALS {
        let out = dir.path().join(format!("refine{sig}"));
        let args = [
            "refine",
            "--quiet",
            "--rules",
            rules,
            "--generations",
            "3",
            "--population",
            "4",
            "--runs",
            "1",
            "--suite",
            "training",
        ];
        stopped_mid_run(&args, &out, sig);
        fuzzy_irl::refine::RefineCheckpoint::load(&out.join("checkpoint.bin"))
            .unwrap_or_else(|e| panic!("{sig}: {e}"));
    }
}
