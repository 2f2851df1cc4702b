//! End-to-end tests of the island model across processes: the coordinator
//! (`fuzzy-irl learn --workers N`) and its `fuzzy-irl-worker` children over
//! iceoryx2. Each test uses its own run id, so tests running at the same
//! time never share services.

#![cfg(feature = "iceoryx2")]

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::{BIN, Guard, exit_within, signal, small, wait_for_file, worker_bin};

fn run_id(test: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    format!("test-{test}-{}-{nanos}", std::process::id())
}

fn coordinator(out: &Path, workers: u32, id: &str, extra: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    // A checkpoint after every rule: the tests watch it for progress, and
    // a fault point naming the N-th write of checkpoint.bin names the
    // N-th rule's.
    c.args([
        "learn",
        "--checkpoint-interval-s",
        "0",
        "--islands",
        "3",
        "--config",
    ])
    .arg(small())
    .arg("--out")
    .arg(out)
    .args(["--workers", &workers.to_string(), "--run-id", id])
    .arg("--worker-bin")
    .arg(worker_bin())
    .args(extra)
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    c
}

fn learn(out: &Path, workers: u32, test: &str) -> Vec<u8> {
    learn_with(out, workers, test, &[])
}

fn learn_with(out: &Path, workers: u32, test: &str, extra: &[&str]) -> Vec<u8> {
    let mut args = vec!["--quiet"];
    args.extend(extra);
    let id = run_id(test);
    let child = coordinator(out, workers, &id, &args).spawn().unwrap();
    let o = Guard(Some(child)).wait(Duration::from_secs(120));
    assert!(
        o.status.success(),
        "workers {workers}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    // The workers mapped the coordinator's score tables (a worker that
    // cannot says it builds its own).
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        !stderr.contains("building the score tables here"),
        "workers {workers}: {stderr}"
    );
    // iceoryx2 runs on its defaults without a word.
    assert!(
        !stderr.contains("No config file was loaded"),
        "workers {workers}: {stderr}"
    );
    assert_nothing_left(&id);
    std::fs::read(out.join("rules.json")).unwrap()
}

/// No iceoryx2 node (alive or dead) or service of run `id` remains: no
/// node files, ports or shared-memory segments are left behind.
fn assert_nothing_left(id: &str) {
    let left = fuzzy_irl::transport::iceoryx::leftovers(id).unwrap();
    assert!(left.is_empty(), "run {id} left {left:?}");
    let prefix = format!("fuzzy-irl-{id}.");
    let tables: Vec<String> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| {
                    n.starts_with(&prefix) && (n.ends_with(".tables") || n.ends_with(".tables.tmp"))
                })
                .collect()
        })
        .unwrap_or_default();
    assert!(tables.is_empty(), "run {id} left {tables:?}");
}

#[test]
fn one_and_two_worker_processes_give_the_in_process_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let in_process = learn(&dir.path().join("w0"), 0, "same0");
    let w1 = dir.path().join("w1");
    assert_eq!(learn_with(&w1, 1, "same1", &["--threads", "1"]), in_process);
    assert_eq!(learn(&dir.path().join("w2"), 2, "same2"), in_process);
    // `--threads` is each worker's (by default its share of the cores);
    // the coordinator builds the score tables on every core, since its
    // workers can only wait for them.
    let report = |dir: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.join("learn.json")).unwrap()).unwrap()
    };
    let cores = std::thread::available_parallelism().unwrap().get() as u64;
    let (one, two) = (report(&w1), report(&dir.path().join("w2")));
    assert_eq!(one["threads"], 1, "{one}");
    assert_eq!(one["precompute_threads"], cores, "{one}");
    assert_eq!(two["threads"], (cores / 2).max(1), "{two}");
    assert_eq!(two["precompute_threads"], cores, "{two}");
    // More workers than islands: the extra worker simply has no island.
    assert_eq!(learn(&dir.path().join("w4"), 4, "same4"), in_process);
}

/// `learn --workers N` without `--worker-bin` starts this executable's
/// `worker` subcommand (no second binary to build first) and gives the
/// in-process bytes; more workers than islands is said, not silent.
#[test]
fn the_default_worker_is_this_executables_worker_subcommand() {
    let dir = tempfile::tempdir().unwrap();
    let in_process = learn(&dir.path().join("w0"), 0, "sub0");
    for (workers, idle) in [(2, None), (4, Some("1 worker(s) will idle"))] {
        let out = dir.path().join(format!("w{workers}"));
        let id = run_id(&format!("sub{workers}"));
        let child = Command::new(BIN)
            .args(["learn", "--islands", "3", "--config"])
            .arg(small())
            .arg("--out")
            .arg(&out)
            .args(["--workers", &workers.to_string(), "--run-id", &id])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let o = Guard(Some(child)).wait(Duration::from_secs(120));
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{stderr}");
        let from = stderr
            .lines()
            .find(|l| l.contains("starting"))
            .unwrap_or_else(|| panic!("no start line: {stderr}"));
        assert!(from.ends_with("fuzzy-irl worker"), "{from}");
        assert_eq!(
            stderr.matches("stopped by the coordinator").count(),
            workers,
            "{stderr}"
        );
        assert!(!stderr.contains("is gone"), "{stderr}");
        match idle {
            Some(said) => assert!(stderr.contains(said), "{stderr}"),
            None => assert!(!stderr.contains("will idle"), "{stderr}"),
        }
        assert_eq!(std::fs::read(out.join("rules.json")).unwrap(), in_process);
        assert_nothing_left(&id);
    }
}

/// Over Zenoh on loopback (`--transport zenoh`: the coordinator a router
/// on 127.0.0.1, its workers clients) the rule base is the in-process one.
#[cfg(feature = "zenoh")]
#[test]
fn zenoh_workers_on_loopback_give_the_in_process_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let in_process = learn(&dir.path().join("w0"), 0, "zsame0");
    for n in [1, 2] {
        let out = dir.path().join(format!("z{n}"));
        let got = learn_with(&out, n, &format!("zsame{n}"), &["--transport", "zenoh"]);
        assert_eq!(got, in_process, "{n} worker(s) over zenoh");
    }
}

/// A Zenoh configuration file alone (no `--listen`) that says where to
/// listen, in either of Zenoh's forms (a list, or per mode): the
/// coordinator listens there and the workers it starts connect there
/// (they do not try to listen on the same port: they listen nowhere), and
/// the rule base is the in-process one.
#[cfg(feature = "zenoh")]
#[test]
fn a_zenoh_config_file_alone_says_where_to_listen() {
    let dir = tempfile::tempdir().unwrap();
    let in_process = learn(&dir.path().join("w0"), 0, "zfile0");
    for (i, form) in [
        "[\"tcp/127.0.0.1:PORT\"]",
        "{ router: [\"tcp/127.0.0.1:PORT\"] }",
    ]
    .iter()
    .enumerate()
    {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let file = dir.path().join(format!("z{i}.json5"));
        std::fs::write(
            &file,
            format!(
                "{{ scouting: {{ multicast: {{ enabled: false }} }}, listen: {{ endpoints: {} }} }}",
                form.replace("PORT", &port.to_string())
            ),
        )
        .unwrap();
        let out = dir.path().join(format!("z{i}"));
        let got = learn_with(
            &out,
            2,
            &format!("zfile{}", i + 1),
            &[
                "--transport",
                "zenoh",
                "--zenoh-config",
                file.to_str().unwrap(),
            ],
        );
        assert_eq!(got, in_process, "{form}");
    }
}

/// Over Zenoh, a process on the network without the run's key copies
/// every message it sees and sends it again, as it was (a replay), with a
/// byte flipped and sealed under its own key (forgeries): each is dropped
/// and logged, and the rule base is the in-process one.
#[cfg(feature = "zenoh")]
#[test]
fn replayed_and_forged_zenoh_messages_are_dropped() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let dir = tempfile::tempdir().unwrap();
    let clean = learn_with(&dir.path().join("clean"), 0, "zrclean", &["--delta", "0.9"]);
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let id = run_id("zreplay");
    let out = dir.path().join("attacked");
    let command = coordinator(
        &out,
        2,
        &id,
        &[
            "--quiet",
            "--delta",
            "0.9",
            "--transport",
            "zenoh",
            "--listen",
            &endpoint,
        ],
    );
    let (guard, _lines, log) = spawn_logged(command);
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let intruder = {
        let (id, endpoint, stop) = (id.clone(), endpoint.clone(), stop.clone());
        std::thread::spawn(move || {
            let began = Instant::now();
            // The coordinator may not listen yet.
            loop {
                match fuzzy_irl::transport::zenoh::replay_and_forge(&id, &endpoint, &stop) {
                    Ok(n) => return n,
                    Err(_) if began.elapsed() < Duration::from_secs(30) => {
                        std::thread::sleep(Duration::from_millis(50));
                    }
                    Err(e) => panic!("the intruder could not connect: {e}"),
                }
            }
        })
    };
    let o = guard.wait(Duration::from_secs(120));
    stop.store(true, Ordering::Relaxed);
    let replayed = intruder.join().unwrap();
    let err = log.join().unwrap();
    assert!(o.status.success(), "{err}");
    assert!(replayed > 0, "the intruder saw no message");
    assert!(err.contains("replayed"), "no replay was reported: {err}");
    assert!(err.contains("bad tag"), "no forgery was reported: {err}");
    assert_eq!(std::fs::read(out.join("rules.json")).unwrap(), clean);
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
    for (flag, value) in [
        ("--worker-bin", "/nonexistent/worker"),
        ("--run-id", "no spaces"),
    ] {
        let o = Command::new(BIN)
            .args(["learn", "--quiet", "--workers", "1", flag, value, "--out"])
            .arg(dir.path().join("o"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flag}: {err}");
        assert!(err.contains(flag) && err.contains(value), "{flag}: {err}");
    }
    assert!(
        !dir.path().join("o").exists(),
        "a usage error wrote the output directory"
    );
}

#[test]
fn a_worker_that_never_connects_fails_the_run_after_the_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("silent-worker");
    std::fs::write(&fake, "#!/bin/sh\nexec sleep 30\n").unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let id = run_id("silent");
    let o = Command::new(BIN)
        .args([
            "learn",
            "--quiet",
            "--workers",
            "1",
            "--run-id",
            &id,
            "--connect-timeout-s",
            "0.5",
            "--worker-bin",
        ])
        .arg(&fake)
        .arg("--out")
        .arg(dir.path().join("o"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("0 of 1 worker(s) connected within 0.5 s"),
        "{err}"
    );
    assert_nothing_left(&id);
}

/// Publishes garbage and plausible-but-wrong messages on a running run's
/// services until it ends; the rule base must not change.
#[test]
fn garbage_on_the_services_does_not_change_the_result() {
    use fuzzy_irl::transport::iceoryx::publish_raw;
    use fuzzy_irl::transport::messages::{CoordMsg, ResultMsg, StartMsg, WorkerMsg};
    use fuzzy_irl::transport::messages::{Migration, encode};
    let dir = tempfile::tempdir().unwrap();
    let clean = learn_with(&dir.path().join("clean"), 0, "gclean", &["--delta", "0.9"]);
    let id = run_id("garbage");
    let out = dir.path().join("dirty");
    let (mut guard, _lines, log) =
        spawn_logged(coordinator(&out, 2, &id, &["--quiet", "--delta", "0.9"]));
    let mut config = fuzzy_irl::Config::load(&small()).unwrap();
    config.islands.count = 3;
    let covered = fuzzy_irl::CoverageMask::new(840);
    let messages = vec![
        vec![0xff; 7],
        vec![],
        encode(&CoordMsg::Stop).unwrap()[..0].to_vec(),
        encode(&Migration {
            round: 0,
            generation: 10,
            from: 0,
            to: 1,
            tag: 1,
            genomes: vec![vec![999; 12]],
        })
        .unwrap(),
        encode(&Migration {
            round: 3,
            generation: 10,
            from: 2,
            to: 0,
            tag: 7,
            genomes: vec![vec![0; 12]],
        })
        .unwrap(),
        encode(&WorkerMsg::Result(ResultMsg {
            worker: 0,
            round: 1,
            digest: 42,
            compute_s: 0.0,
            results: vec![],
        }))
        .unwrap(),
        encode(&WorkerMsg::Ready {
            worker: 7,
            threads: 1,
        })
        .unwrap(),
        encode(&CoordMsg::Start(Box::new(StartMsg {
            round: 5,
            covered,
            config,
            evaluator: fuzzy_irl::EvaluatorKind::Grid,
            workers: vec![0, 1, 0],
            secret: 0,
        })))
        .unwrap(),
    ];
    let mut injected_while_running = 0;
    let start = Instant::now();
    loop {
        let running = guard.0.as_mut().unwrap().try_wait().unwrap().is_none();
        if !running {
            break;
        }
        // Services exist once the coordinator has opened them; until then opening may fail.
        if publish_raw(&id, &messages).is_ok() {
            injected_while_running += 1;
        }
        if start.elapsed() > Duration::from_secs(120) {
            drop(guard);
            panic!("the run did not end: {}", log.join().unwrap());
        }
        std::thread::sleep(Duration::from_millis(30));
    }
    let o = guard.wait(Duration::from_secs(10));
    let err = log.join().unwrap();
    assert!(o.status.success(), "{err}");
    assert!(injected_while_running > 0, "no garbage reached the run");
    assert!(
        err.contains("dropped"),
        "nothing was reported dropped: {err}"
    );
    // One by one at most DROPS_REPORTED times per process (the
    // coordinator and its 2 workers), however much garbage came.
    let one_by_one = err.matches("dropped a bad message").count() as u64;
    assert!(
        one_by_one <= 3 * fuzzy_irl::transport::remote::DROPS_REPORTED,
        "{one_by_one} drop lines"
    );
    assert_eq!(std::fs::read(out.join("rules.json")).unwrap(), clean);
}

/// `command` spawned, with a thread collecting its stderr (drained all
/// along: the progress bar writes there) that also passes on each line.
fn spawn_logged(
    mut command: Command,
) -> (
    Guard,
    std::sync::mpsc::Receiver<String>,
    std::thread::JoinHandle<String>,
) {
    use std::io::BufRead;
    let mut child = command.spawn().unwrap();
    let stderr = child.stderr.take().unwrap();
    let guard = Guard(Some(child));
    let (tx, rx) = std::sync::mpsc::channel();
    let log = std::thread::spawn(move || {
        let mut all = String::new();
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            let _ = tx.send(line.clone());
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    (guard, rx, log)
}

/// The first `n` pids that follow `marker` in `lines`, however the lines
/// run together (a progress bar or another process's output may share a
/// line with one or more of them: every occurrence counts, digits only).
/// An error, with every line seen, after 120 s (a loaded machine: the
/// other tests of the binary run beside this one) or when the log ends
/// first.
fn wait_for_pids(
    lines: &std::sync::mpsc::Receiver<String>,
    marker: &str,
    n: usize,
) -> Result<Vec<u32>, String> {
    let began = Instant::now();
    let mut pids = Vec::new();
    let mut seen = String::new();
    while pids.len() < n {
        let left = Duration::from_secs(120).saturating_sub(began.elapsed());
        let line = lines.recv_timeout(left).map_err(|e| {
            format!(
                "{} of {n} pids after \"{marker}\" ({e} after {:?}); the log so far:\n{seen}",
                pids.len(),
                began.elapsed()
            )
        })?;
        pids.extend(line.split(marker).skip(1).filter_map(|p| {
            let digits: String = p.chars().take_while(char::is_ascii_digit).collect();
            digits.parse::<u32>().ok()
        }));
        seen.push_str(&line);
        seen.push('\n');
    }
    pids.truncate(n);
    Ok(pids)
}

/// A running coordinator with 2 workers, after its first checkpoint: the
/// guard, the workers' pids, and a thread collecting its stderr (which is
/// drained all along: the progress bar writes there).
fn running_after_first_rule(
    out: &Path,
    id: &str,
) -> (Guard, Vec<u32>, std::thread::JoinHandle<String>) {
    running_after_first_checkpoint(coordinator(out, 2, id, &["--delta", "0.9"]), out, id)
}

/// `command` (a coordinator of 2 workers writing into `out`) running,
/// after its first checkpoint.
fn running_after_first_checkpoint(
    command: Command,
    out: &Path,
    id: &str,
) -> (Guard, Vec<u32>, std::thread::JoinHandle<String>) {
    let (guard, lines, log) = spawn_logged(command);
    let pids = wait_for_pids(&lines, "is pid ", 2)
        .unwrap_or_else(|e| panic!("the coordinator names its workers: {e}"));
    common::wait_for_progress(out);
    // The check that nothing is left behind can see a live run.
    let live = fuzzy_irl::transport::iceoryx::leftovers(id).unwrap();
    assert!(
        live.iter().any(|l| l.starts_with("alive node"))
            && live.iter().any(|l| l.starts_with("service")),
        "{live:?}"
    );
    (guard, pids, log)
}

/// A coordinator killed with SIGKILL leaves no worker running, and
/// `learn --resume` finishes the run with the uninterrupted bytes.
#[test]
fn workers_outlive_no_dead_coordinator_and_resume_finishes_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let clean = learn_with(&dir.path().join("clean"), 0, "kclean", &["--delta", "0.9"]);
    let out = dir.path().join("killed");
    let id = run_id("kill");
    let (guard, pids, _log) = running_after_first_rule(&out, &id);
    resume_after_killing_the_coordinator(guard, &pids, &out, &id, &clean);
}

/// Kills the coordinator `guard` holds, waits for its workers `pids` to
/// exit by themselves, and resumes the run in `out` to the `clean` bytes.
fn resume_after_killing_the_coordinator(
    mut guard: Guard,
    pids: &[u32],
    out: &Path,
    id: &str,
    clean: &[u8],
) {
    let mut c = guard.0.take().unwrap();
    c.kill().unwrap();
    c.wait().unwrap();
    let alive = |pid: u32| {
        std::fs::read_to_string(format!("/proc/{pid}/stat"))
            .map(|s| !s.split(") ").nth(1).unwrap_or("").starts_with('Z'))
            .unwrap_or(false)
    };
    let start = Instant::now();
    while pids.iter().any(|&p| alive(p)) {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "workers {pids:?} outlived the coordinator"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let o = Command::new(BIN)
        .args(["learn", "--quiet", "--workers", "2", "--resume"])
        .arg(out)
        .arg("--worker-bin")
        .arg(worker_bin())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(out.join("rules.json")).unwrap(), clean);
    // The resumed run's coordinator removed the dead coordinator's node.
    assert_nothing_left(id);
}

/// The pids of the 2 workers of the coordinator `guard` holds, and its
/// own, once its stderr `lines` say it reached its fault point.
fn workers_and_faulty_coordinator(
    lines: &std::sync::mpsc::Receiver<String>,
    guard: &Guard,
) -> (Vec<u32>, u32) {
    let pids = wait_for_pids(lines, "is pid ", 2)
        .unwrap_or_else(|e| panic!("the coordinator names its workers: {e}"));
    let at_fault = wait_for_pids(lines, "fault: pid ", 1)
        .unwrap_or_else(|e| panic!("the coordinator reaches its fault: {e}"))[0];
    assert_eq!(
        Some(at_fault),
        guard.0.as_ref().map(std::process::Child::id)
    );
    (pids, at_fault)
}

/// A coordinator SIGKILLed in the middle of writing the checkpoint of its
/// third rule (fault point `write:checkpoint.bin:4`: the first write is
/// the empty state's): the checkpoint on disk is the one after the second
/// rule, whole; the workers exit; `--resume` finishes with the fault-free
/// bytes.
#[test]
fn a_coordinator_killed_while_it_writes_a_checkpoint_resumes_to_the_same_bytes() {
    coordinator_killed_at("write:checkpoint.bin:4", "ckkill", |out| {
        let cp = fuzzy_irl::irl::checkpoint::Checkpoint::load(&out.join("checkpoint.bin"))
            .expect("the second rule's checkpoint, whole");
        assert_eq!(cp.state.rules.len(), 2);
    });
}

/// A coordinator of 2 workers SIGKILLed where it stalls at `fault`, once
/// `at_fault` has looked at its output folder: its workers exit by
/// themselves within seconds, and `learn --resume` finishes the run with
/// the fault-free bytes and leaves nothing behind.
fn coordinator_killed_at(fault: &str, test: &str, at_fault: impl FnOnce(&Path)) {
    let FaultyRun {
        dir: _dir,
        clean,
        out,
        id,
        guard,
        lines,
        ..
    } = faulty_run(test, Some(fault));
    let (pids, _) = workers_and_faulty_coordinator(&lines, &guard);
    at_fault(&out);
    resume_after_killing_the_coordinator(guard, &pids, &out, &id, &clean);
}

/// The coordinator SIGKILLed after it started its workers, before any
/// says hello: `--resume` starts from the empty state's checkpoint.
#[test]
fn a_coordinator_killed_before_its_workers_say_hello_resumes_to_the_same_bytes() {
    coordinator_killed_at("coordinator-hello", "chello", |_| {});
}

/// The coordinator SIGKILLed after it sent the prepare, before the
/// workers' ready.
#[test]
fn a_coordinator_killed_while_its_workers_prepare_resumes_to_the_same_bytes() {
    coordinator_killed_at("coordinator-prepare", "cprep", |_| {});
}

/// The coordinator SIGKILLed after it sent round 2's start, while the
/// workers compute it.
#[test]
fn a_coordinator_killed_mid_round_resumes_to_the_same_bytes() {
    coordinator_killed_at("coordinator-mid-round:2", "cmid", |_| {});
}

/// The coordinator SIGKILLed between rounds: round 1 checkpointed, round
/// 2's start not sent.
#[test]
fn a_coordinator_killed_between_rounds_resumes_to_the_same_bytes() {
    coordinator_killed_at("coordinator-between-rounds:2", "cbetween", |_| {});
}

/// A worker killed with SIGKILL in the middle of the run: the coordinator
/// notices, re-runs the round on the surviving worker, and the rule base is
/// the one of a run without the fault.
#[test]
fn a_killed_worker_does_not_change_the_result() {
    let log = kill_workers_mid_run("wkill", &[1]);
    assert!(log.contains("worker 1 is gone"), "{log}");
    assert!(!log.contains("run in the coordinator"), "{log}");
}

/// Both workers killed: the coordinator runs the islands itself, with the
/// same rule base.
#[test]
fn with_every_worker_killed_the_coordinator_finishes_the_run() {
    let log = kill_workers_mid_run("wall", &[0, 1]);
    assert!(
        log.contains("the islands now run in the coordinator"),
        "{log}"
    );
}

/// Kills the workers `which` with SIGKILL after the first rule of a 2-worker
/// run; checks that the run finishes with the bytes of a fault-free run and
/// leaves nothing behind; returns the coordinator's log.
fn kill_workers_mid_run(test: &str, which: &[usize]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let clean = learn_with(
        &dir.path().join("clean"),
        0,
        &format!("{test}clean"),
        &["--delta", "0.9"],
    );
    let out = dir.path().join("faulty");
    let id = run_id(test);
    let running = running_after_first_rule(&out, &id);
    finish_after_killing(running, which, &out, &id, &clean)
}

/// Kills workers `which` of a running coordinator, waits for it to
/// finish, checks its rules.json is `clean` and nothing is left; its log.
fn finish_after_killing(
    (guard, pids, log): (Guard, Vec<u32>, std::thread::JoinHandle<String>),
    which: &[usize],
    out: &Path,
    id: &str,
    clean: &[u8],
) -> String {
    let pids: Vec<u32> = which.iter().map(|&w| pids[w]).collect();
    finish_after_killing_pids((guard, log), &pids, out, id, clean)
}

/// Kills processes `pids` (SIGKILL), waits for the coordinator to finish,
/// checks its rules.json is `clean` and nothing is left; its log.
fn finish_after_killing_pids(
    (mut guard, log): (Guard, std::thread::JoinHandle<String>),
    pids: &[u32],
    out: &Path,
    id: &str,
    clean: &[u8],
) -> String {
    for &pid in pids {
        signal("-9", pid);
    }
    let mut c = guard.0.take().unwrap();
    let status = exit_within(
        &mut c,
        Duration::from_secs(120),
        "the run did not finish after the worker was killed",
    );
    let log = log.join().unwrap();
    assert!(status.success(), "{log}");
    assert_eq!(std::fs::read(out.join("rules.json")).unwrap(), clean);
    assert_nothing_left(id);
    log
}

/// Waits (at most 30 s) for a line of `lines` holding `marker`.
fn wait_for_line(lines: &std::sync::mpsc::Receiver<String>, marker: &str) -> Option<String> {
    let began = Instant::now();
    loop {
        let left = Duration::from_secs(30).checked_sub(began.elapsed())?;
        let line = lines.recv_timeout(left).ok()?;
        if line.contains(marker) {
            return Some(line);
        }
    }
}

/// A worker stopped with SIGSTOP (not killed) mid-run is taken for dead
/// once it has been stopped for `STOPPED_LIMIT`: its islands move to the other
/// worker. Woken with SIGCONT, it is dismissed and exits, saying so;
/// nothing it computed is applied: the run ends with the fault-free bytes
/// and leaves nothing behind.
#[test]
fn a_stopped_worker_is_taken_for_dead_and_dismissed_when_it_wakes() {
    let FaultyRun {
        dir: _dir,
        clean,
        out,
        id,
        guard,
        lines,
        log,
        ..
    } = faulty_run("stop", None);
    let pids = wait_for_pids(&lines, "is pid ", 2)
        .unwrap_or_else(|e| panic!("the coordinator names its workers: {e}"));
    // Mid-run: once the first rule is committed.
    common::wait_for_progress(&out);
    signal("-STOP", pids[1]);
    let stopped = Instant::now();
    let line = wait_for_line(&lines, "taken for dead").expect("the coordinator gives up on it");
    assert!(line.contains("worker 1"), "{line}");
    assert!(stopped.elapsed() >= fuzzy_irl::transport::remote::coordinator::STOPPED_LIMIT);
    signal("-CONT", pids[1]);
    let log = finish_after_killing_pids((guard, log), &[], &out, &id, &clean);
    assert!(
        log.contains("worker 1: dismissed"),
        "the woken worker was not told: {log}"
    );
    assert!(
        !Path::new(&format!("/proc/{}", pids[1])).exists(),
        "the stopped worker {} is still there",
        pids[1]
    );
}

/// A run of 2 workers (`--delta 0.9`) with fault point `fault` set (none:
/// `None`), its stderr followed: the scratch folder, the fault-free bytes
/// (learned in this process first), the output folder, the run id, the
/// coordinator and its stderr (lines as they come, and all of it at the
/// end).
struct FaultyRun {
    dir: tempfile::TempDir,
    clean: Vec<u8>,
    out: std::path::PathBuf,
    id: String,
    guard: Guard,
    lines: std::sync::mpsc::Receiver<String>,
    log: std::thread::JoinHandle<String>,
}

fn faulty_run(test: &str, fault: Option<&str>) -> FaultyRun {
    let dir = tempfile::tempdir().unwrap();
    let clean = learn_with(
        &dir.path().join("clean"),
        0,
        &format!("{test}clean"),
        &["--delta", "0.9"],
    );
    let out = dir.path().join("faulty");
    let id = run_id(test);
    let mut command = coordinator(&out, 2, &id, &["--delta", "0.9"]);
    if let Some(f) = fault {
        command.env(fuzzy_irl::fault::FAULT_ENV, f);
    }
    let (guard, lines, log) = spawn_logged(command);
    FaultyRun {
        dir,
        clean,
        out,
        id,
        guard,
        lines,
        log,
    }
}

/// A coordinator of 2 workers with `fault` set, until the fault line's
/// pid: a worker stalled at that point, killed there; the run must end
/// within a minute with the fault-free bytes and leave nothing behind.
fn worker_killed_at(fault: &str, test: &str) {
    let FaultyRun {
        dir: _dir,
        clean,
        out,
        id,
        guard,
        lines,
        log,
        ..
    } = faulty_run(test, Some(fault));
    let pid = wait_for_pids(&lines, "fault: pid ", 1)
        .unwrap_or_else(|e| panic!("the worker reaches the fault: {e}"))[0];
    let killed = Instant::now();
    finish_after_killing_pids((guard, log), &[pid], &out, &id, &clean);
    assert!(
        killed.elapsed() < Duration::from_secs(60),
        "{fault}: the run took {:?} after the kill",
        killed.elapsed()
    );
    assert!(
        !Path::new(&format!("/proc/{pid}")).exists(),
        "{fault}: the killed worker {pid} is still there (a zombie?)"
    );
}

/// A worker SIGKILLed before it connects (fault point `worker-start`):
/// the run goes on with the other.
#[test]
fn a_worker_killed_before_it_connects_does_not_stop_the_run() {
    worker_killed_at("worker-start:1", "startkill");
}

/// A worker SIGKILLed between rounds (after it sent a round's results,
/// before it reads the next start).
#[test]
fn a_worker_killed_between_rounds_does_not_stop_the_run() {
    worker_killed_at("worker-between-rounds:1", "betweenkill");
}

/// A worker SIGKILLed while it prepares (after the prepare, before it
/// answers ready) does not hang the coordinator: the run goes on with the
/// other worker, ends within seconds with the fault-free bytes, and leaves
/// no process, zombie or resource behind.
#[test]
fn a_worker_killed_while_preparing_does_not_hang_the_run() {
    worker_killed_at("worker-prepare:1", "prepkill");
}

/// `refine` of `rules` into `out` with `workers` worker processes (0: in
/// this process): 2 islands of 4, 1 run per map, `generations` generations.
fn refine_command(rules: &Path, out: &Path, workers: u32, id: &str, generations: u32) -> Command {
    let mut c = Command::new(BIN);
    c.args(["refine", "--rules"])
        .arg(rules)
        .arg("--out")
        .arg(out)
        .args(["--generations", &generations.to_string()])
        .args(["--population", "4", "--runs", "1", "--max-rules", "20"])
        .args(["--workers", &workers.to_string(), "--run-id", id])
        .args(["--threads", "1"])
        .arg("--worker-bin")
        .arg(worker_bin())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

/// Runs a quiet `refine_command` to its end; rules.json and refine.json
/// without what depends on the machine or the workers.
fn refine(
    rules: &Path,
    out: &Path,
    workers: u32,
    test: &str,
    generations: u32,
) -> (Vec<u8>, serde_json::Value) {
    let id = run_id(test);
    let mut c = refine_command(rules, out, workers, &id, generations);
    let o = Guard(Some(c.arg("--quiet").spawn().unwrap())).wait(Duration::from_secs(300));
    assert!(
        o.status.success(),
        "workers {workers}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_nothing_left(&id);
    let mut report = common::json(&out.join("refine.json"));
    let r = report.as_object_mut().unwrap();
    assert_eq!(r.remove("workers"), Some(workers.into()));
    r.remove("wall_s");
    assert_eq!(r.remove("threads"), Some(1.into()));
    // `--threads 1` is each worker's; the coordinator keeps every core
    // for when it drives the rule bases itself.
    let cores = std::thread::available_parallelism().unwrap().get();
    let coordinator = if workers == 0 { 1 } else { cores };
    assert_eq!(r.remove("coordinator_threads"), Some(coordinator.into()));
    for pass in r["passes"].as_array_mut().unwrap() {
        pass.as_object_mut().unwrap().remove("wall_s");
    }
    (std::fs::read(out.join("rules.json")).unwrap(), report)
}

/// The refine stage on worker processes: the coordinator's islands, the
/// rule bases driven by 1 or 2 workers, give the in-process bytes.
#[test]
fn refine_on_worker_processes_gives_the_in_process_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let rules = common::small_rules(dir.path());
    let in_process = refine(&rules, &dir.path().join("r0"), 0, "ref0", 3);
    assert_eq!(
        refine(&rules, &dir.path().join("r1"), 1, "ref1", 3),
        in_process
    );
    assert_eq!(
        refine(&rules, &dir.path().join("r2"), 2, "ref2", 3),
        in_process
    );
}

/// Workers of a refinement killed with SIGKILL after its first
/// checkpoint: the survivor (or, with both dead, the coordinator) drives
/// the rest, with the bytes of a fault-free run.
#[test]
fn killed_refine_workers_do_not_change_the_result() {
    let dir = tempfile::tempdir().unwrap();
    let rules = common::small_rules(dir.path());
    let clean_out = dir.path().join("clean");
    let clean = refine(&rules, &clean_out, 0, "rkclean", 6).0;
    for (which, name) in [(&[1][..], "rkill1"), (&[0, 1][..], "rkillall")] {
        let out = dir.path().join(name);
        let id = run_id(name);
        let running =
            running_after_first_checkpoint(refine_command(&rules, &out, 2, &id, 6), &out, &id);
        let log = finish_after_killing(running, which, &out, &id, &clean[..]);
        if which.len() == 1 {
            assert!(log.contains("worker 1 is gone"), "{log}");
            assert!(!log.contains("now driven in the coordinator"), "{log}");
        } else {
            assert!(log.contains("now driven in the coordinator"), "{log}");
        }
    }
}

/// The manual launch: `fuzzy-irl coordinator` waits for workers started by
/// hand with only the run id, admits them, and gives the in-process bytes.
#[test]
fn workers_started_by_hand_join_the_coordinator() {
    let dir = tempfile::tempdir().unwrap();
    let in_process = learn(&dir.path().join("w0"), 0, "hand0");
    let id = run_id("hand");
    let out = dir.path().join("hand");
    let coord = Command::new(BIN)
        .args([
            "coordinator",
            "--quiet",
            "--islands",
            "3",
            "--workers",
            "2",
            "--run-id",
            &id,
        ])
        .args(["--connect-timeout-s", "60", "--config"])
        .arg(small())
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let coord = Guard(Some(coord));
    let spawn_worker = || {
        Guard(Some(
            Command::new(worker_bin())
                .args(["--run-id", &id, "--join-timeout-s", "60"])
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap(),
        ))
    };
    let w1 = spawn_worker();
    let w2 = spawn_worker();
    let o = coord.wait(Duration::from_secs(120));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("waiting for 2 worker(s)"));
    for w in [w1, w2] {
        let wo = w.wait(Duration::from_secs(30));
        assert!(
            wo.status.success(),
            "{}",
            String::from_utf8_lossy(&wo.stderr)
        );
        assert!(String::from_utf8_lossy(&wo.stderr).contains("admitted as worker"));
    }
    assert_eq!(std::fs::read(out.join("rules.json")).unwrap(), in_process);
    assert_nothing_left(&id);
}

/// Load: 8 learning runs with 2 workers each at once on this machine (24
/// processes, 8 sets of iceoryx2 services and score-table files) all give
/// the in-process bytes and leave nothing behind.
#[test]
fn eight_runs_of_two_workers_at_once_give_the_in_process_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let clean = learn_with(
        &dir.path().join("clean"),
        0,
        "loadclean",
        &["--delta", "0.9"],
    );
    let runs: Vec<(String, std::path::PathBuf, Guard)> = (0..8)
        .map(|i| {
            let id = run_id(&format!("load{i}"));
            let out = dir.path().join(format!("run{i}"));
            let child = coordinator(&out, 2, &id, &["--delta", "0.9", "--quiet"])
                .spawn()
                .unwrap();
            (id, out, Guard(Some(child)))
        })
        .collect();
    for (id, out, guard) in runs {
        let o = guard.wait(Duration::from_secs(300));
        assert!(
            o.status.success(),
            "run {id}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert_eq!(
            std::fs::read(out.join("rules.json")).unwrap(),
            clean,
            "run {id}"
        );
        assert_nothing_left(&id);
    }
}

/// A coordinator SIGKILLed while its workers prepare (both stalled at
/// `worker-prepare`) leaves its score-tables file in `/dev/shm`; the next
/// coordinator on the host removes it (its pid is dead), and its own run
/// gives the in-process bytes.
#[test]
fn a_coordinator_killed_while_workers_prepare_leaves_no_tables_file_for_long() {
    let FaultyRun {
        dir,
        clean,
        id,
        mut guard,
        lines,
        ..
    } = faulty_run("tabkill", Some("worker-prepare"));
    let pids = wait_for_pids(&lines, "is pid ", 2)
        .unwrap_or_else(|e| panic!("the coordinator names its workers: {e}"));
    wait_for_pids(&lines, "fault: pid ", 2)
        .unwrap_or_else(|e| panic!("both workers stall in their prepare: {e}"));
    let coordinator_pid = guard.0.as_ref().map(std::process::Child::id).unwrap();
    let left = Path::new("/dev/shm").join(format!("fuzzy-irl-{id}.{coordinator_pid}.tables"));
    assert!(left.exists(), "{} is not there", left.display());
    let mut c = guard.0.take().unwrap();
    c.kill().unwrap();
    c.wait().unwrap();
    // The stalled workers never read again: end them here.
    for pid in &pids {
        signal("-9", *pid);
    }
    assert!(
        left.exists(),
        "the killed coordinator's file went away by itself"
    );
    let again = learn_with(
        &dir.path().join("again"),
        2,
        "tabagain",
        &["--delta", "0.9"],
    );
    assert_eq!(again, clean);
    assert!(!left.exists(), "{} outlived the next run", left.display());
}

/// A worker SIGKILLed while the coordinator is in the middle of writing
/// its third checkpoint (paused there by `pause-write:checkpoint.bin:3`,
/// then continued): the coordinator finishes the write, finds the worker
/// dead in the next round, and the run gives the fault-free bytes.
#[test]
fn a_worker_killed_while_the_coordinator_writes_a_checkpoint_does_not_change_the_result() {
    let FaultyRun {
        dir: _dir,
        clean,
        out,
        id,
        guard,
        lines,
        log,
        ..
    } = faulty_run("cpwkill", Some("pause-write:checkpoint.bin:3"));
    let (pids, paused) = workers_and_faulty_coordinator(&lines, &guard);
    let began = Instant::now();
    while !fuzzy_irl::transport::supervise::process_stopped(paused) {
        assert!(
            began.elapsed() < Duration::from_secs(10),
            "it never stopped"
        );
        std::thread::yield_now();
    }
    signal("-9", pids[1]);
    signal("-CONT", paused);
    let log = finish_after_killing_pids((guard, log), &[], &out, &id, &clean);
    assert!(log.contains("worker 1 is gone"), "{log}");
}

/// A worker started by hand that reaches a Zenoh coordinator but with
/// another key, or another run id, is never admitted: it exits 1 after its
/// join timeout saying so and naming `--run-id` and `--key-file`; one
/// whose endpoint nobody answers says that instead, without the key hint.
/// The coordinator, still waiting for its worker, is then ended by pid.
#[cfg(feature = "zenoh")]
#[test]
fn a_zenoh_worker_with_another_key_or_run_id_is_refused_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let port = || {
        std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port()
    };
    let listen = format!("tcp/127.0.0.1:{}", port());
    let key = dir.path().join("run.key");
    let other_key = dir.path().join("other.key");
    std::fs::write(&other_key, format!("{}\n", "ab".repeat(32))).unwrap();
    let id = run_id("refused");
    let coordinator = Guard(Some(
        Command::new(BIN)
            .args(["coordinator", "--run-id", &id, "--workers", "1"])
            .args(["--transport", "zenoh", "--listen", &listen, "--key-file"])
            .arg(&key)
            .arg("--config")
            .arg(small())
            .arg("--out")
            .arg(dir.path().join("out"))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    ));
    wait_for_file(&key, Duration::from_secs(30));
    let worker = |run: &str, key: &Path, endpoint: &str| {
        let child = Command::new(worker_bin())
            .args([
                "--run-id",
                run,
                "--transport",
                "zenoh",
                "--connect",
                endpoint,
            ])
            .arg("--key-file")
            .arg(key)
            .args(["--join-timeout-s", "3"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let o = Guard(Some(child)).wait(Duration::from_secs(60));
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    for (run, key) in [
        (id.as_str(), other_key.as_path()),
        ("another-run", key.as_path()),
    ] {
        let (code, said) = worker(run, key, &listen);
        assert_eq!(code, Some(1), "{said}");
        assert!(said.contains("to admit this worker"), "{said}");
        assert!(
            said.contains("--run-id") && said.contains("--key-file"),
            "{said}"
        );
    }
    let nobody = format!("tcp/127.0.0.1:{}", port());
    let (code, said) = worker(&id, &key, &nobody);
    assert_eq!(code, Some(1), "{said}");
    assert!(said.contains("to be reachable"), "{said}");
    assert!(!said.contains("--key-file"), "{said}");
    // The coordinator never got its worker: still waiting. A stop signal
    // ends it cleanly: exit 130, its tables file and iceoryx2 node gone
    // (a SIGKILL left 52 MB in /dev/shm until the next coordinator).
    signal("-TERM", coordinator.0.as_ref().unwrap().id());
    let o = coordinator.wait(Duration::from_secs(30));
    let said = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{said}");
    assert!(said.contains("interrupted"), "{said}");
    assert_nothing_left(&id);
}

/// A stop signal mid-run (SIGTERM to the coordinator while it waits for a
/// round of a worker stalled at a fault point): the coordinator exits 130
/// within seconds, saying it was interrupted, writes no rule base, and
/// leaves no worker process, iceoryx2 resource or tables file behind,
/// the stalled worker included.
#[test]
fn a_stop_signal_mid_run_ends_the_run_and_its_workers_cleanly() {
    let FaultyRun {
        dir: _dir,
        out,
        id,
        mut guard,
        lines,
        log,
        ..
    } = faulty_run("sigterm", Some("worker-between-rounds:1"));
    let workers = wait_for_pids(&lines, "is pid ", 2)
        .unwrap_or_else(|e| panic!("the coordinator names its workers: {e}"));
    let stalled = wait_for_pids(&lines, "fault: pid ", 1)
        .unwrap_or_else(|e| panic!("the worker reaches the fault: {e}"))[0];
    signal("-TERM", guard.0.as_ref().unwrap().id());
    let mut c = guard.0.take().unwrap();
    let status = exit_within(
        &mut c,
        Duration::from_secs(60),
        "the coordinator did not end after SIGTERM",
    );
    let log = log.join().unwrap();
    assert_eq!(status.code(), Some(130), "{log}");
    assert!(log.contains("interrupted"), "{log}");
    assert!(!out.join("rules.json").exists(), "{log}");
    for pid in workers.iter().chain([&stalled]) {
        assert!(
            !Path::new(&format!("/proc/{pid}")).exists(),
            "worker {pid} is still there: {log}"
        );
    }
    assert_nothing_left(&id);
}

/// `/dev/shm` too small for the score tables (a 16 MB tmpfs mounted over
/// it in a mount namespace of the run's own: root only, skipped
/// otherwise; the mount goes with the namespace): the coordinator says it
/// cannot build them there instead of dying of a SIGBUS on a write through
/// the map, builds them in memory, each worker builds its own, and the
/// rule base is the in-process one.
#[test]
fn a_full_dev_shm_is_said_and_the_run_gives_the_in_process_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let out = |name: &str| dir.path().join(name).display().to_string();
    let flags = ["learn", "--islands", "2", "--max-rules", "2"];
    let o = Command::new(BIN)
        .args(flags)
        .args(["--quiet", "--out", &out("w0")])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let id = run_id("fullshm");
    let script = format!(
        "mount -t tmpfs -o size=16m tmpfs /dev/shm && exec {BIN} {} --workers 2 --threads 1 --worker-bin {} --run-id {id} --out {}",
        flags.join(" "),
        worker_bin().display(),
        out("w2")
    );
    let o = match Command::new("unshare")
        .args(["-m", "sh", "-c", &script])
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            eprintln!("SKIPPED: cannot run unshare here ({e})");
            return;
        }
    };
    let stderr = String::from_utf8_lossy(&o.stderr);
    if !o.status.success() && (stderr.contains("unshare") || stderr.contains("mount")) {
        eprintln!("SKIPPED: cannot mount a tmpfs in a mount namespace here ({stderr})");
        return;
    }
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("cannot build the score tables in") && stderr.contains("No space left"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(dir.path().join("w2/rules.json")).unwrap(),
        std::fs::read(dir.path().join("w0/rules.json")).unwrap()
    );
}
