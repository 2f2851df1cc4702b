//! End-to-end tests of the island model across processes: the coordinator
//! (`fuzzy-irl learn --workers N`) and its worker processes over iceoryx2
//! and Zenoh give the in-process bytes, for learning and refining, started
//! by the coordinator or by hand, with bad messages on the wire. Faults
//! (kills, stops, signals, a full /dev/shm) are in `tests/worker_faults.rs`.
//! Each test uses its own run id, so tests running at the same time never
//! share services.

#![cfg(feature = "iceoryx2")]

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::workers::*;
use common::{BIN, Guard, signal, small, wait_for_file, worker_bin};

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
        let port = free_port();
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
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let id = run_id("zreplay");
    let out = dir.path().join("attacked");
    let command = coordinator(
        &out,
        2,
        &id,
        &[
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
    assert!(err.contains("bad message(s) in all"), "no count: {err}");
    // The same bytes would come from the coordinator alone: the workers
    // must have lived through the forgeries.
    workers_lived(&err, 2).unwrap_or_else(|why| panic!("{why}: {err}"));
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
/// services until it ends: the rule base does not change, and both
/// workers live through it (a worker that died would leave the same bytes:
/// its islands move to the other, or to the coordinator).
#[test]
fn garbage_on_the_services_does_not_change_the_result() {
    let (clean, got, err) = garbage_run("garbage", None);
    workers_lived(&err, 2).unwrap_or_else(|why| panic!("{why}: {err}"));
    assert_eq!(got, clean);
}

/// The same run with workers that abort on any message they drop
/// (`FUZZY_IRL_FAULT=worker-crash-on-drop`, as a worker with a bug in its
/// message handling would): the bytes still match, so only the check that
/// the workers lived catches it, and it does.
#[test]
fn a_worker_that_crashes_on_garbage_fails_the_check_that_workers_lived() {
    let (clean, got, err) = garbage_run("gcrash", Some("worker-crash-on-drop"));
    assert!(err.contains("crashes on a dropped message"), "{err}");
    assert!(err.contains("ended with signal: 6"), "{err}");
    assert!(workers_lived(&err, 2).is_err(), "{err}");
    assert_eq!(got, clean, "{err}");
}

/// A run of 2 workers with garbage published on its services until it
/// ends, the workers started with `FUZZY_IRL_FAULT=fault` if given: the
/// clean run's bytes, this run's, and its log.
fn garbage_run(test: &str, fault: Option<&str>) -> (Vec<u8>, Vec<u8>, String) {
    use fuzzy_irl::transport::iceoryx::publish_raw;
    use fuzzy_irl::transport::messages::{CoordMsg, ResultMsg, StartMsg, WorkerMsg};
    use fuzzy_irl::transport::messages::{Migration, Payload, encode};
    let dir = tempfile::tempdir().unwrap();
    let clean = learn_with(
        &dir.path().join("clean"),
        0,
        &format!("{test}clean"),
        &["--delta", "0.9"],
    );
    let id = run_id(test);
    let out = dir.path().join("dirty");
    let mut command = coordinator(&out, 2, &id, &["--delta", "0.9"]);
    if let Some(fault) = fault {
        command.env(fuzzy_irl::fault::FAULT_ENV, fault);
    }
    let (mut guard, _lines, log) = spawn_logged(command);
    let mut config = fuzzy_irl::Config::load(&small()).unwrap();
    config.islands.count = 3;
    let covered = fuzzy_irl::CoverageMask::new(840);
    let workload =
        fuzzy_irl::irl::remote::learn_workload(&config, fuzzy_irl::EvaluatorKind::Grid, None)
            .unwrap();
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
            workload: workload.digest(),
            start: Payload(
                encode(&fuzzy_irl::irl::rounds::RoundStart { round: 5, covered }).unwrap(),
            ),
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
    assert_nothing_left(&id);
    let got = std::fs::read(out.join("rules.json")).unwrap();
    (clean, got, err)
}

/// `refine` of `rules` into `out` with `workers` worker processes (0: in
/// this process): 2 islands of 4, 1 run on each of the 12 training maps,
/// `generations` generations.
fn refine_command(rules: &Path, out: &Path, workers: u32, id: &str, generations: u32) -> Command {
    let mut c = Command::new(BIN);
    c.args(["refine", "--rules"])
        .arg(rules)
        .arg("--out")
        .arg(out)
        .args(["--generations", &generations.to_string()])
        .args(["--population", "4", "--runs", "1", "--max-rules", "20"])
        .args(["--suite", "training"])
        .args(["--workers", &workers.to_string(), "--run-id", id])
        .args(["--threads", "1"])
        .arg("--worker-bin")
        .arg(worker_bin())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

/// Runs `refine_command` to its end, its workers alive to the stop;
/// rules.json and refine.json without what depends on the machine or the
/// workers.
fn refine(
    rules: &Path,
    (out, extra): (&Path, &[&str]),
    workers: u32,
    test: &str,
    generations: u32,
) -> (Vec<u8>, serde_json::Value) {
    let id = run_id(test);
    let mut c = refine_command(rules, out, workers, &id, generations);
    c.args(extra);
    let o = Guard(Some(c.spawn().unwrap())).wait(Duration::from_secs(300));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "workers {workers}: {err}");
    assert_nothing_left(&id);
    let mut report = common::json(&out.join("refine.json"));
    // Each worker drove its share to the end: a dead one's rule bases
    // would be driven by the others, or the coordinator, with the same
    // bytes. Each pass starts its own workers.
    let passes = common::array_at(&report, "passes").len();
    workers_lived(&err, workers as usize * passes).unwrap_or_else(|why| panic!("{why}: {err}"));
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
/// rule bases driven by 1 or 2 workers, give the in-process bytes; so
/// does the Pareto search, whose pick on the validation suite the
/// coordinator drives, and two restarts, driven in the same batches.
#[test]
fn refine_on_worker_processes_gives_the_in_process_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let rules = common::small_rules(dir.path());
    let at = |name: &str| dir.path().join(name);
    let in_process = refine(&rules, (&at("r0"), &[]), 0, "ref0", 3);
    assert_eq!(refine(&rules, (&at("r1"), &[]), 1, "ref1", 3), in_process);
    assert_eq!(refine(&rules, (&at("r2"), &[]), 2, "ref2", 3), in_process);
    let pareto: &[&str] = &["--selection", "pareto"];
    let in_process = refine(&rules, (&at("p0"), pareto), 0, "par0", 3);
    assert_eq!(in_process.1["picked_on"], "validation");
    assert_eq!(
        refine(&rules, (&at("p2"), pareto), 2, "par2", 3),
        in_process
    );
    let two: &[&str] = &["--restarts", "2"];
    let in_process = refine(&rules, (&at("s0"), two), 0, "rst0", 3);
    assert_eq!(refine(&rules, (&at("s2"), two), 2, "rst2", 3), in_process);
}

/// Workers of a refinement killed with SIGKILL after its first
/// checkpoint: the survivor (or, with both dead, the coordinator) drives
/// the rest, with the bytes of a fault-free run.
#[test]
fn killed_refine_workers_do_not_change_the_result() {
    let dir = tempfile::tempdir().unwrap();
    let rules = common::small_rules(dir.path());
    let clean_out = dir.path().join("clean");
    let clean = refine(&rules, (&clean_out, &[]), 0, "rkclean", 6).0;
    for (which, name) in [(&[1][..], "rkill1"), (&[0, 1][..], "rkillall")] {
        let out = dir.path().join(name);
        let id = run_id(name);
        let running =
            running_after_first_checkpoint(refine_command(&rules, &out, 2, &id, 6), &out, &id);
        let log = finish_after_killing(running, which, &out, &id, &clean[..]);
        if which.len() == 1 {
            assert!(log.contains("worker 1 is gone"), "{log}");
            assert!(
                !log.contains("rule bases left now run in the coordinator"),
                "{log}"
            );
        } else {
            assert!(
                log.contains("rule bases left now run in the coordinator"),
                "{log}"
            );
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
            let child = coordinator(&out, 2, &id, &["--delta", "0.9"])
                .spawn()
                .unwrap();
            (id, out, Guard(Some(child)))
        })
        .collect();
    for (id, out, guard) in runs {
        let o = guard.wait(Duration::from_secs(300));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "run {id}: {err}");
        // Under load too, no worker died (its islands would move to the
        // other with the same bytes).
        workers_lived(&err, 2).unwrap_or_else(|why| panic!("run {id}: {why}: {err}"));
        assert_eq!(
            std::fs::read(out.join("rules.json")).unwrap(),
            clean,
            "run {id}"
        );
        assert_nothing_left(&id);
    }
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
    let port = free_port;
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
        assert_eq!(code, Some(2), "refused: {said}");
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
