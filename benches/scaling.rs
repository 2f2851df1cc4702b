//! Scaling of the island model on this machine: the paper's configuration
//! with K = 2 islands, in-process and with 1 and 2 worker processes (over
//! iceoryx2, then over Zenoh on loopback, then over Zenoh across a veth
//! pair between two network namespaces when run as root: the
//! coordinator in one, its workers in the other, as on two hosts), with
//! the `grid` evaluator (a whole run) and the `scan` evaluator (6 rules,
//! `--max-rules`, as in issue 11's measurement; a real `scan` run learns
//! hundreds, so its one-off costs weigh less than here). Each worker runs one thread (`--threads 1`), so N
//! workers use N cores; the in-process run uses every core. Prints a
//! table: learning wall time (rounds only, from `learn.json`), speedup
//! against 1 worker, parallel efficiency, the mean time per round spent in
//! messaging, the whole process's wall time and speedup, and the peak PSS of
//! the process tree (coordinator and workers, sampled every 20 ms from
//! `/proc/<pid>/smaps_rollup`: pages shared between them, such as the
//! mapped score tables, counted once in all). Each time is the median of
//! three runs that nothing watches: the process is spawned and waited
//! for, as from a shell. The PSS comes from a fourth run of its own,
//! since reading `smaps_rollup` walks each process's page tables under its
//! memory lock, on cores the workers already fill (sampled during the
//! timed runs, it made 2 workers 1.46× faster than 1 where bare runs gave
//! 1.93×). After the `grid` rows, a check: the 2-worker row's speedup
//! over 1 worker against the same two commands run bare, interleaved, by
//! `sh -c` (see [`bare_check`]).
//!
//! Then the refine stage: the default learned rule base refined with
//! `--generations 10` (the default search otherwise), in-process and with 1
//! and 2 workers of one thread each; wall time from `refine.json`, one run
//! each (a run is minutes long).
//!
//! `cargo bench --bench scaling [-- learn|refine] [grid|scan]` (needs the
//! worker: `cargo build --release --workspace`; `grid` or `scan` keeps the
//! learn rows of that evaluator only).
//!
//! `cargo bench --bench scaling -- pairs [grid|scan]` measures the 2-worker
//! speedup alone, for each transport, the way this noisy machine allows:
//! [`PAIRS`] pairs of runs, 1 worker then 2 workers back to back, a ratio
//! per pair (so a slow minute slows both runs of a pair, not one row), and
//! the median and the range of those ratios, rounds and whole process.
//! Its first row, `independent`, is the machine's own ceiling: one
//! island (`--islands 1 --threads 1`, half the work of a K = 2 run) alone,
//! then two such processes at once, with no coordination at all; its
//! speedup is 2 × the time alone over the time of the pair. Its second
//! row, `threads`, is the same pair in one process (`--threads 1` then
//! `--threads 2`): the islands' lockstep without any messaging.

use std::path::Path;
use std::process::Command;

#[path = "../tests/common/netns.rs"]
mod netns;

const BIN: &str = env!("CARGO_BIN_EXE_fuzzy-irl");

/// Pairs of runs per transport in the `pairs` stage.
const PAIRS: usize = 7;

/// Rules learned in the `scan` rows (`--max-rules`).
const SCAN_RULES: u32 = 6;

/// Learning wall time (s), messaging per round (s), rules, whole process
/// wall time (s: problem, score tables, workers' start and their own
/// tables, rounds, outputs), peak PSS of the process tree (MB).
type Figures = (f64, Option<f64>, u64, f64, f64);

/// What a run measures: its times (nothing else watches it), or the peak
/// PSS of its process tree (sampled, which slows it: its times are not
/// kept).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Measure {
    Time,
    Memory,
}

/// Median of three timed runs (this machine's timings vary by ±20 % run
/// to run), by learning wall time; the whole-process time is its own
/// median; the peak PSS from a fourth run, sampled.
fn run(
    out: &Path,
    evaluator: &str,
    workers: u32,
    transport: &str,
    hosts: Option<&netns::Hosts>,
) -> Figures {
    let once = |measure| match (transport, hosts) {
        ("zenoh-veth", Some(h)) => run_across(h, out, evaluator, workers, measure),
        _ => run_once(out, evaluator, workers, transport, measure),
    };
    let mut runs: Vec<Figures> = (0..3).map(|_| once(Measure::Time)).collect();
    let pss = once(Measure::Memory).4;
    let mut process: Vec<f64> = runs.iter().map(|r| r.3).collect();
    process.sort_by(f64::total_cmp);
    runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    (runs[1].0, runs[1].1, runs[1].2, process[1], pss)
}

/// The learn flags of every row: K = 2, `evaluator`, into `out` (`SCAN_RULES` rules
/// with `scan`).
fn learn_flags(out: &Path, evaluator: &str) -> Vec<String> {
    let mut v: Vec<String> = ["--quiet", "--islands", "2", "--evaluator", evaluator]
        .map(String::from)
        .to_vec();
    v.push("--out".into());
    v.push(out.display().to_string());
    if evaluator == "scan" {
        v.extend(["--max-rules".to_string(), SCAN_RULES.to_string()]);
    }
    v
}

/// The `learn` command of a row: `workers` workers over `transport`
/// (`threads`: in-process on `workers` threads).
fn learn_command(out: &Path, evaluator: &str, workers: u32, transport: &str) -> Command {
    let mut c = Command::new(BIN);
    c.arg("learn").args(learn_flags(out, evaluator));
    if transport != "threads" {
        c.args(["--workers", &workers.to_string()]);
    }
    if transport == "threads" {
        // In-process on `workers` threads (the `pairs` stage's yardstick:
        // the lockstep of the islands without any messaging).
        c.args(["--workers", "0", "--threads", &workers.to_string()]);
    } else if workers > 0 {
        // A worker is one core: N workers use N of them.
        c.args(["--threads", "1", "--transport", transport]);
    }
    c
}

fn run_once(
    out: &Path,
    evaluator: &str,
    workers: u32,
    transport: &str,
    measure: Measure,
) -> Figures {
    let mut c = learn_command(out, evaluator, workers, transport);
    let t0 = std::time::Instant::now();
    let child = c
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("fuzzy-irl runs");
    let pss_mb = to_success(child, &[], measure);
    figures(out, t0.elapsed().as_secs_f64(), pss_mb)
}

/// `count` processes at once, each learning one island on one thread
/// (the `pairs` stage's ceiling: no coordination between them). The
/// slowest's learning time, the whole pair's wall time, their summed peak
/// PSS.
fn run_independent(out: &Path, evaluator: &str, count: u32) -> Figures {
    let t0 = std::time::Instant::now();
    let children: Vec<(std::path::PathBuf, std::process::Child)> = (0..count)
        .map(|i| {
            let dir = out.join(format!("alone-{i}"));
            let mut flags = learn_flags(&dir, evaluator);
            // `learn_flags` asks for K = 2: one island here.
            if let Some(k) = flags.iter().position(|f| f == "--islands") {
                flags[k + 1] = "1".into();
            }
            let child = Command::new(BIN)
                .arg("learn")
                .args(flags)
                .args(["--workers", "0", "--threads", "1"])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("fuzzy-irl runs");
            (dir, child)
        })
        .collect();
    // Those not waited for yet are killed if one fails.
    struct Reap(Vec<(std::path::PathBuf, std::process::Child)>);
    impl Drop for Reap {
        fn drop(&mut self) {
            for (_, c) in &mut self.0 {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
    let mut children = Reap(children);
    let mut rounds_s: f64 = 0.0;
    let mut rules = 0;
    let mut pss_mb = 0.0;
    while let Some((dir, child)) = children.0.pop() {
        pss_mb += to_success(child, &[], Measure::Time);
        let f = figures(&dir, 0.0, 0.0);
        rounds_s = rounds_s.max(f.0);
        rules = f.2;
    }
    let process_s = t0.elapsed().as_secs_f64();
    (rounds_s, None, rules, process_s, pss_mb)
}

/// A row's figures from the `learn.json` in `out`, with the whole
/// process's wall time and peak PSS measured outside.
fn figures(out: &Path, process_s: f64, pss_mb: f64) -> Figures {
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("learn.json")).expect("the report"))
            .expect("JSON");
    (
        report["wall_s"].as_f64().unwrap_or(f64::NAN),
        report["messaging_s_per_round"].as_f64(),
        report["rules"].as_u64().unwrap_or(0),
        process_s,
        pss_mb,
    )
}

/// One run across the veth: `fuzzy-irl coordinator` in host a listening
/// on its end of the link, `workers` workers of one thread each in host b
/// (their own `/dev/shm`: they build their own `grid` tables, and copy
/// the `scan` ones the coordinator sends), over Zenoh
/// with a run key. The whole-process time runs from the coordinator's
/// start to its end; the PSS is the coordinator's and the workers'.
fn run_across(
    hosts: &netns::Hosts,
    out: &Path,
    evaluator: &str,
    workers: u32,
    measure: Measure,
) -> Figures {
    use std::sync::atomic::{AtomicU32, Ordering};
    static RUNS: AtomicU32 = AtomicU32::new(0);
    let n = RUNS.fetch_add(1, Ordering::Relaxed);
    let key = out.with_extension(format!("{n}.key"));
    let _ = std::fs::remove_file(&key);
    let run_id = format!("veth-{}-{n}", std::process::id());
    // A fresh port per run: the last run's socket may linger.
    let endpoint = format!("tcp/{}:{}", hosts.a_ip, 7500 + n);
    let mut args: Vec<String> = ["coordinator", "--run-id", &run_id, "--workers"]
        .map(String::from)
        .to_vec();
    args.push(workers.to_string());
    args.extend(["--transport", "zenoh", "--listen", &endpoint, "--key-file"].map(String::from));
    args.push(key.display().to_string());
    args.extend(learn_flags(out, evaluator));
    let t0 = std::time::Instant::now();
    let coordinator = netns::Hosts::command(&hosts.a, Path::new(BIN), &args)
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("the coordinator runs");
    while !key.exists() {
        assert!(t0.elapsed().as_secs() < 30, "the coordinator wrote no key");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let worker_bin = Path::new(BIN).with_file_name("fuzzy-irl-worker");
    let worker_args = netns::zenoh_worker_args(&run_id, &endpoint, &key);
    let mut remote: Vec<std::process::Child> = (0..workers)
        .map(|_| {
            netns::Hosts::command(&hosts.b, &worker_bin, &worker_args)
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .expect("a worker runs")
        })
        .collect();
    let remote_pids: Vec<u32> = remote.iter().map(std::process::Child::id).collect();
    let pss_mb = to_success(coordinator, &remote_pids, measure);
    let process_s = t0.elapsed().as_secs_f64();
    for w in &mut remote {
        let _ = w.wait();
    }
    let _ = std::fs::remove_file(&key);
    figures(out, process_s, pss_mb)
}

/// Proportional set size of process `pid`, kB (0 once it is gone): its
/// shared pages (a mapped tables file, shared memory) counted in shares.
fn pss_kb(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/smaps_rollup"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Pss:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        })
        .unwrap_or(0)
}

/// PSS of `pid` and its children (the workers it started), kB: shared
/// pages counted once in all.
fn tree_pss_kb(pid: u32) -> u64 {
    let mut children = Vec::new();
    if let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) {
        for t in tasks.flatten() {
            if let Ok(s) = std::fs::read_to_string(t.path().join("children")) {
                children.extend(s.split_whitespace().filter_map(|c| c.parse::<u32>().ok()));
            }
        }
    }
    pss_kb(pid) + children.into_iter().map(pss_kb).sum::<u64>()
}

/// Waits for `child` (its stderr piped) to exit; fails with its stderr
/// unless it succeeded. With [`Measure::Memory`], samples every 20 ms the
/// PSS of its process tree plus that of the processes `others` (workers it
/// did not start) and returns the peak, MB; otherwise only waits (0).
fn to_success(mut child: std::process::Child, others: &[u32], measure: Measure) -> f64 {
    use std::io::Read;
    let mut stderr = child.stderr.take().expect("piped stderr");
    let drain = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let mut peak_kb = 0u64;
    let status = loop {
        if measure == Measure::Time {
            break child.wait().expect("wait");
        }
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        let now = tree_pss_kb(child.id()) + others.iter().map(|&p| pss_kb(p)).sum::<u64>();
        peak_kb = peak_kb.max(now);
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let err = drain.join().unwrap_or_default();
    assert!(status.success(), "{err}");
    peak_kb as f64 / 1e3
}

/// Runs `command` to success and reads the JSON report it wrote.
fn run_for_report(command: &mut Command, report: &Path) -> serde_json::Value {
    let o = command.output().expect("fuzzy-irl runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&std::fs::read(report).expect("the report")).expect("JSON")
}

/// Refine wall time (s) and rule bases driven, with `workers` workers.
fn refine_once(rules: &Path, out: &Path, workers: u32) -> (f64, u64) {
    let mut c = Command::new(BIN);
    c.args(["refine", "--quiet", "--generations", "10", "--rules"])
        .arg(rules)
        .arg("--out")
        .arg(out)
        .args(["--workers", &workers.to_string()]);
    if workers > 0 {
        c.args(["--threads", "1"]);
    }
    let report = run_for_report(&mut c, &out.join("refine.json"));
    (
        report["wall_s"].as_f64().unwrap_or(f64::NAN),
        report["evaluations"].as_u64().unwrap_or(0),
    )
}

/// The refine rows of the table.
fn refine_rows(dir: &Path) {
    let learned = dir.join("learn-default");
    let mut learn = Command::new(BIN);
    learn.args(["learn", "--quiet", "--out"]).arg(&learned);
    run_for_report(&mut learn, &learned.join("learn.json"));
    let rules = learned.join("rules.json");
    println!();
    println!("| stage | mode | rule bases | wall s | speedup vs 1 worker | efficiency |");
    println!("|---|---|---|---|---|---|");
    let rows: Vec<(&str, u32, (f64, u64))> =
        [(0u32, "in-process"), (1, "1 worker"), (2, "2 workers")]
            .iter()
            .map(|&(w, name)| {
                (
                    name,
                    w,
                    refine_once(&rules, &dir.join(format!("refine-{w}")), w),
                )
            })
            .collect();
    let one = rows[1].2.0;
    for (name, w, (wall, evaluations)) in &rows {
        let speedup = one / wall;
        let efficiency = if *w > 0 {
            format!("{:.2}", speedup / f64::from(*w))
        } else {
            "–".into()
        };
        println!("| refine | {name} | {evaluations} | {wall:.1} | {speedup:.2} | {efficiency} |");
    }
}

fn main() {
    let worker = Path::new(BIN).with_file_name("fuzzy-irl-worker");
    if !worker.is_file() {
        eprintln!("build the worker first: cargo build --release --workspace");
        std::process::exit(1);
    }
    let dir = std::env::temp_dir().join(format!("fuzzy-irl-scaling-{}", std::process::id()));
    // `cargo bench` passes `--bench`; a word picks one stage.
    let only: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let evaluators: Vec<&str> = ["grid", "scan"]
        .into_iter()
        .filter(|e| !only.iter().any(|a| a == "grid" || a == "scan") || only.iter().any(|a| a == e))
        .collect();
    if only.iter().any(|a| a == "pairs") {
        pair_rows(&dir, &evaluators);
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    let staged = only.iter().any(|a| a == "learn" || a == "refine");
    if !staged || only.iter().any(|a| a == "learn") {
        learn_rows(&dir, &evaluators);
    }
    if !staged || only.iter().any(|a| a == "refine") {
        refine_rows(&dir);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The `pairs` stage: per evaluator and transport, [`PAIRS`] pairs of (1
/// worker, 2 workers) runs back to back; the speedup of each pair, then
/// their median and range.
fn pair_rows(dir: &Path, evaluators: &[&str]) {
    let hosts = match netns::Hosts::make("bp") {
        Ok(h) => Some(h),
        Err(why) => {
            println!("(no pairs across the veth: cannot make network namespaces here: {why})");
            None
        }
    };
    println!(
        "| evaluator | transport | pairs | rounds speedup, median (range) | process speedup, median (range) | pairs with process ≥ 1.8× |"
    );
    println!("|---|---|---|---|---|---|");
    // First two processes that share nothing: what this machine's two
    // cores allow at all. Then the islands in one process on 1 and 2
    // threads: what lockstep alone allows, messaging aside.
    let mut transports = vec!["independent", "threads", "iceoryx2", "zenoh"];
    if hosts.is_some() {
        transports.push("zenoh-veth");
    }
    for &evaluator in evaluators {
        for &transport in &transports {
            let once = |w: u32| {
                let out = dir.join(format!("pair-{evaluator}-{w}-{transport}"));
                match (transport, hosts.as_ref()) {
                    ("zenoh-veth", Some(h)) => run_across(h, &out, evaluator, w, Measure::Time),
                    ("independent", _) => run_independent(&out, evaluator, w),
                    _ => run_once(&out, evaluator, w, transport, Measure::Time),
                }
            };
            // Two independent runs do twice the work of one.
            let work = if transport == "independent" { 2.0 } else { 1.0 };
            let mut rounds = Vec::new();
            let mut process = Vec::new();
            for _ in 0..PAIRS {
                let one = once(1);
                let two = once(2);
                rounds.push(work * one.0 / two.0);
                process.push(work * one.3 / two.3);
            }
            let met = process.iter().filter(|&&r| r >= 1.8).count();
            let summary = |v: &mut Vec<f64>| {
                v.sort_by(f64::total_cmp);
                format!("{:.2} ({:.2}–{:.2})", v[v.len() / 2], v[0], v[v.len() - 1])
            };
            println!(
                "| {evaluator} | {transport} | {PAIRS} | {} | {} | {met} of {PAIRS} |",
                summary(&mut rounds),
                summary(&mut process)
            );
        }
    }
}

/// Pairs of bare runs in [`bare_check`].
const BARE_PAIRS: usize = 3;

/// Checks the table against the CLI as a user runs it: [`BARE_PAIRS`]
/// pairs of the `grid` 1-worker and 2-worker commands, each run by
/// `sh -c` with its output to /dev/null and nothing watching it, the
/// speedup of each pair (rounds from `learn.json`, whole process from the
/// clock), their median against the table's (`rounds`, `process`). Says
/// whether they agree within 10 %: the lines to print after the table.
fn bare_check(dir: &Path, rounds: f64, process: f64) -> Vec<String> {
    let once = |workers: u32| {
        let out = dir.join(format!("bare-{workers}"));
        let c = learn_command(&out, "grid", workers, "iceoryx2");
        let line: Vec<String> = std::iter::once(c.get_program())
            .chain(c.get_args())
            .map(|a| format!("'{}'", a.to_string_lossy()))
            .collect();
        let t0 = std::time::Instant::now();
        let status = Command::new("sh")
            .args(["-c", &format!("exec {} >/dev/null 2>&1", line.join(" "))])
            .status()
            .expect("sh runs");
        assert!(status.success(), "{line:?} failed");
        figures(&out, t0.elapsed().as_secs_f64(), 0.0)
    };
    let (mut bare_rounds, mut bare_process) = (Vec::new(), Vec::new());
    for _ in 0..BARE_PAIRS {
        let (one, two) = (once(1), once(2));
        bare_rounds.push(one.0 / two.0);
        bare_process.push(one.3 / two.3);
    }
    let mut lines = Vec::new();
    for (what, table, mut bare) in [
        ("rounds", rounds, bare_rounds),
        ("process", process, bare_process),
    ] {
        bare.sort_by(f64::total_cmp);
        let median = bare[bare.len() / 2];
        let off = table / median - 1.0;
        lines.push(format!(
            "check: grid 2 workers vs 1, {what}: {table:.2}× in the table, {median:.2}× bare (median of {BARE_PAIRS} pairs, {:.2}–{:.2}): {:+.0} %{}",
            bare[0],
            bare[bare.len() - 1],
            off * 100.0,
            if off.abs() <= 0.10 {
                ", within 10 %"
            } else {
                ": MORE THAN 10 % APART, the table is not to be trusted"
            }
        ));
    }
    lines
}

/// The learn rows of the table.
fn learn_rows(dir: &Path, evaluators: &[&str]) {
    println!(
        "| evaluator | mode | rules | rounds s | speedup vs 1 worker | efficiency | messaging ms/round | process s | process speedup vs 1 worker | peak PSS MB |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    // Two network namespaces for the rows across the veth (root only).
    let hosts = match netns::Hosts::make("bn") {
        Ok(h) => Some(h),
        Err(why) => {
            println!("(no rows across the veth: cannot make network namespaces here: {why})");
            None
        }
    };
    let mut checks = Vec::new();
    for &evaluator in evaluators {
        let mut modes = vec![
            (0u32, "iceoryx2", "in-process"),
            (1, "iceoryx2", "1 worker"),
            (2, "iceoryx2", "2 workers"),
            (1, "zenoh", "1 worker, Zenoh loopback"),
            (2, "zenoh", "2 workers, Zenoh loopback"),
        ];
        if hosts.is_some() {
            modes.push((1, "zenoh-veth", "1 worker, Zenoh across the veth"));
            modes.push((2, "zenoh-veth", "2 workers, Zenoh across the veth"));
        }
        let rows: Vec<(String, u32, &str, Figures)> = modes
            .iter()
            .map(|&(w, transport, name)| {
                let out = dir.join(format!("{evaluator}-{w}-{transport}"));
                (
                    name.to_string(),
                    w,
                    transport,
                    run(&out, evaluator, w, transport, hosts.as_ref()),
                )
            })
            .collect();
        for (name, w, transport, (wall, msg, rules, process, pss)) in &rows {
            // Speedups against 1 worker of the same transport.
            let Some((_, _, _, one)) = rows
                .iter()
                .find(|r| r.1 == 1 && (r.2 == *transport || *w == 0))
            else {
                continue;
            };
            let (one, one_process) = (one.0, one.3);
            let speedup = one / wall;
            let efficiency = if *w > 0 {
                format!("{:.2}", speedup / f64::from(*w))
            } else {
                "–".into()
            };
            let msg = msg.map_or("–".into(), |m| format!("{:.3}", m * 1e3));
            println!(
                "| {evaluator} | {name} | {rules} | {wall:.2} | {speedup:.2} | {efficiency} | {msg} | {process:.2} | {:.2} | {pss:.0} |",
                one_process / process
            );
        }
        let rows: Vec<(String, u32, Figures)> =
            rows.into_iter().map(|(n, w, _, f)| (n, w, f)).collect();
        let zenoh_extra_ms = match (rows[4].2.1, rows[2].2.1) {
            (Some(z), Some(i)) => format!("{:+.3}", (z - i) * 1e3),
            _ => "–".into(),
        };
        println!(
            "| {evaluator} | 2 workers, Zenoh vs iceoryx2 | | {:+.0} % | | | {zenoh_extra_ms} | {:+.0} % | | |",
            (rows[4].2.0 / rows[2].2.0 - 1.0) * 100.0,
            (rows[4].2.3 / rows[2].2.3 - 1.0) * 100.0
        );
        if let Some(veth) = rows.get(6) {
            let extra_ms = match (veth.2.1, rows[2].2.1) {
                (Some(z), Some(i)) => format!("{:+.3}", (z - i) * 1e3),
                _ => "–".into(),
            };
            println!(
                "| {evaluator} | 2 workers, Zenoh across the veth vs iceoryx2 | | {:+.0} % | | | {extra_ms} | {:+.0} % | | |",
                (veth.2.0 / rows[2].2.0 - 1.0) * 100.0,
                (veth.2.3 / rows[2].2.3 - 1.0) * 100.0
            );
        }
        if evaluator == "grid" {
            checks = bare_check(dir, rows[1].2.0 / rows[2].2.0, rows[1].2.3 / rows[2].2.3);
        }
        let overhead = rows[2].2.0 / rows[0].2.0 - 1.0;
        let process_overhead = rows[2].2.3 / rows[0].2.3 - 1.0;
        println!(
            "| {evaluator} | 2 workers vs in-process | | {:+.0} % | | | | {:+.0} % | | {:.2}× |",
            overhead * 100.0,
            process_overhead * 100.0,
            rows[2].2.4 / rows[0].2.4
        );
    }
    println!();
    for line in checks {
        println!("{line}");
    }
}
