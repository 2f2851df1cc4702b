//! Scaling of a δ study farmed over worker processes: the shipped study's
//! 11 δ values with one seed (the embedded learner config, 10 runs per
//! environment a, b, c), whole process, with 1 and then 2 workers of one
//! thread each, as [`PAIRS`] pairs run back to back (a ratio per pair, so
//! a slow minute slows both runs of a pair, not one row); the median and
//! the range of the ratios. Rows:
//! - `in-process`: `study --threads 1` then `--threads 2`, no workers
//!   (the points share one pool: the ceiling of this machine);
//! - `iceoryx2` and `zenoh`: `study --workers 1|2 --threads 1`, workers
//!   started by the study on this host;
//! - `veth` (as root): `coordinator --study` in one network namespace, its
//!   workers started by hand in another, over Zenoh across a veth pair,
//!   as on two hosts.
//!
//! Then the coordinator's own cost, for the estimate of how many workers
//! one coordinator could keep busy: its CPU time (user + system, read from
//! `/proc/<pid>/stat` every 50 ms while it runs, its children not
//! counted) per point, the largest answer's size (a point's rules), and
//! the mean time a worker spends on a point.
//!
//! `cargo bench --bench study_farm [-- in-process|iceoryx2|zenoh|veth]`
//! (needs the worker: `cargo build --release --workspace`);
//! `cargo bench --bench study_farm -- sizes DIR` prints the sizes of the
//! study in DIR alone.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[path = "../tests/common/netns.rs"]
mod netns;

const BIN: &str = env!("CARGO_BIN_EXE_fuzzy-irl");

/// Pairs of runs per row.
const PAIRS: usize = 5;

/// The study: the shipped δ values, one seed.
const STUDY: &str = "deltas = [0.06, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]\nseeds = 1\nruns_per_env = 10\n";

/// A run's whole-process wall time (s) and the coordinator's CPU time (s).
type Run = (f64, f64);

/// CPU time (user + system) of process `pid` so far, s; `None` once it
/// is gone.
fn cpu_s(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name (which may hold spaces) in parentheses.
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Starts `c`, its output kept from the terminal (stderr read at the end).
fn spawn(mut c: Command) -> std::process::Child {
    c.stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the study runs")
}

/// Waits for `child`, started at `t0`, to succeed; its wall time since
/// `t0` and its own CPU time (the last sample before it ended).
fn timed(mut child: std::process::Child, t0: Instant) -> Run {
    let pid = child.id();
    let mut cpu = 0.0;
    let status = loop {
        if let Some(s) = cpu_s(pid) {
            cpu = s;
        }
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let wall = t0.elapsed().as_secs_f64();
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    assert!(status.success(), "{err}");
    (wall, cpu)
}

/// The study of row `row` with `n` workers (or threads, in-process) into
/// a fresh `out`.
fn study_run(row: &str, n: u32, dir: &Path, hosts: Option<&netns::Hosts>) -> Run {
    use std::sync::atomic::{AtomicU32, Ordering};
    static RUNS: AtomicU32 = AtomicU32::new(0);
    let k = RUNS.fetch_add(1, Ordering::Relaxed);
    let out = dir.join(format!("{row}-{n}-{k}"));
    let study = dir.join("study.toml");
    let base = |c: &mut Command| {
        c.arg("--study")
            .arg(&study)
            .arg("--quiet")
            .arg("--out")
            .arg(&out);
    };
    match (row, hosts) {
        ("in-process", _) => {
            let mut c = Command::new(BIN);
            c.arg("study");
            base(&mut c);
            c.args(["--threads", &n.to_string()]);
            timed(spawn(c), Instant::now())
        }
        ("veth", Some(hosts)) => veth_run(hosts, n, &study, &out, k),
        (transport, _) => {
            let mut c = Command::new(BIN);
            c.arg("study");
            base(&mut c);
            c.args(["--workers", &n.to_string(), "--threads", "1"])
                .args(["--transport", transport]);
            timed(spawn(c), Instant::now())
        }
    }
}

/// `coordinator --study` in namespace `a`, `n` workers by hand in `b`.
fn veth_run(hosts: &netns::Hosts, n: u32, study: &Path, out: &Path, k: u32) -> Run {
    let key = out.with_extension("key");
    let _ = std::fs::remove_file(&key);
    let run_id = format!("studyveth-{}-{k}", std::process::id());
    // A fresh port per run: the last run's socket may linger.
    let endpoint = format!("tcp/{}:{}", hosts.a_ip, 7600 + k);
    let args: Vec<String> = vec![
        "coordinator".into(),
        "--study".into(),
        study.display().to_string(),
        "--run-id".into(),
        run_id.clone(),
        "--workers".into(),
        n.to_string(),
        "--transport".into(),
        "zenoh".into(),
        "--listen".into(),
        endpoint.clone(),
        "--key-file".into(),
        key.display().to_string(),
        "--quiet".into(),
        "--out".into(),
        out.display().to_string(),
    ];
    let t0 = Instant::now();
    let coordinator = spawn(netns::Hosts::command(&hosts.a, Path::new(BIN), &args));
    // The coordinator writes the key; the workers start once it is there.
    while !key.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "the coordinator wrote no key"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let worker_bin = Path::new(BIN).with_file_name("fuzzy-irl-worker");
    let worker_args = netns::zenoh_worker_args(&run_id, &endpoint, &key);
    let workers: Vec<std::process::Child> = (0..n)
        .map(|_| {
            netns::Hosts::command(&hosts.b, &worker_bin, &worker_args)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("a worker runs")
        })
        .collect();
    let run = timed(coordinator, t0);
    for mut w in workers {
        let _ = w.wait();
    }
    let _ = std::fs::remove_file(&key);
    run
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The largest `rules.json` of a study in `out` and its point's answer
/// message, bytes, and the mean `learn_wall_s` of its points.
fn point_sizes(out: &Path) -> (u64, u64, f64) {
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("study.json")).expect("study.json"))
            .expect("JSON");
    let points = json["points"].as_array().expect("points");
    let learn: f64 = points
        .iter()
        .map(|p| p["learn_wall_s"].as_f64().unwrap_or(0.0))
        .sum::<f64>()
        / points.len() as f64;
    let largest = std::fs::read_dir(out.join("points"))
        .expect("points/")
        .filter_map(|e| {
            let path = e.ok()?.path().join("rules.json");
            Some((std::fs::metadata(&path).ok()?.len(), path))
        })
        .max();
    // The answer a worker sends for that point: its rules and figures, as
    // bincode (what crosses the link), not JSON.
    let answer_bytes = largest.as_ref().map_or(0, |(_, path)| {
        use fuzzy_irl::farm::{Answer, Payload};
        use fuzzy_irl::study::{PointOutcome, StudyPoint};
        use fuzzy_irl::transport::messages::encode;
        let rules = fuzzy_irl::rules_file::RulesFile::load(path).expect("rules.json");
        let point: StudyPoint = serde_json::from_value(points[0].clone()).expect("a point");
        let outcome = encode(&PointOutcome { rules, point }).expect("encodes");
        let answer = Answer::Done(Payload(outcome));
        encode(&answer).expect("encodes").len() as u64
    });
    (largest.map_or(0, |(n, _)| n), answer_bytes, learn)
}

fn main() {
    let only: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    // `sizes DIR`: the sizes of the study already in DIR, nothing run.
    if let [what, dir] = &only[..]
        && what == "sizes"
    {
        let (largest, answer, learn) = point_sizes(Path::new(dir));
        println!(
            "largest point: rules.json {:.2} MB, its answer message {:.2} MB; mean learn time per point: {learn:.2} s",
            largest as f64 / 1e6,
            answer as f64 / 1e6
        );
        return;
    }
    let dir: PathBuf =
        std::env::temp_dir().join(format!("fuzzy-irl-studybench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    std::fs::write(dir.join("study.toml"), STUDY).expect("study file");
    let root = is_root();
    let hosts = if root && (only.is_empty() || only.iter().any(|a| a == "veth")) {
        match netns::Hosts::make("sf") {
            Ok(h) => Some(h),
            Err(e) => {
                println!("veth: skipped ({e})");
                None
            }
        }
    } else {
        None
    };
    println!(
        "study of 11 points (δ 0.06 … 0.9, one seed, 10 runs per environment), whole process, {PAIRS} pairs 1 → 2"
    );
    println!(
        "{:<11} {:>9} {:>9} {:>8} {:>15} {:>14}",
        "row", "1 (s)", "2 (s)", "speedup", "range", "coord CPU/pt"
    );
    let mut rows = vec!["in-process", "iceoryx2", "zenoh"];
    if hosts.is_some() {
        rows.push("veth");
    }
    for row in rows {
        if !only.is_empty() && !only.iter().any(|a| a == row) {
            continue;
        }
        let mut ones = Vec::new();
        let mut twos = Vec::new();
        let mut ratios = Vec::new();
        let mut cpu = Vec::new();
        for _ in 0..PAIRS {
            let (a, _) = study_run(row, 1, &dir, hosts.as_ref());
            let (b, c) = study_run(row, 2, &dir, hosts.as_ref());
            ones.push(a);
            twos.push(b);
            ratios.push(a / b);
            cpu.push(c / 11.0);
        }
        let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ratios.iter().copied().fold(0.0, f64::max);
        let cpu_per_point = median(cpu);
        println!(
            "{:<11} {:>9.1} {:>9.1} {:>7.2}× {:>7.2}–{:<6.2} {:>11.3} s",
            row,
            median(ones),
            median(twos),
            median(ratios),
            lo,
            hi,
            cpu_per_point
        );
    }
    // A finished study of the last row, for the sizes.
    if let Some(out) = std::fs::read_dir(&dir).ok().and_then(|d| {
        d.filter_map(Result::ok)
            .map(|e| e.path())
            .find(|p| p.join("study.json").is_file())
    }) {
        let (largest, answer, learn) = point_sizes(&out);
        println!(
            "largest point: rules.json {:.2} MB, its answer message {:.2} MB; mean learn time per point: {learn:.2} s",
            largest as f64 / 1e6,
            answer as f64 / 1e6
        );
    }
    drop(hosts);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Whether this process runs as root (the veth row needs it).
fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .map(|l| l.split_whitespace().nth(1) == Some("0"))
        })
        .unwrap_or(false)
}
