//! "Across hosts" on one machine: two network namespaces joined by a veth
//! pair, each process tree in its own mount namespace with a private
//! `/dev/shm` and `/tmp/iceoryx2` (a network namespace alone does not
//! isolate shared memory), the coordinator in one, its workers in the
//! other, connected only by TCP over the veth, over Zenoh.
//!
//! Needs root and `ip netns` (CI runs as root). Where this machine cannot
//! make network namespaces (EPERM or ENOSYS from `unshare`, or no `ip`),
//! each test prints `skipped: <test>: <reason>` on stdout and checks
//! nothing; under `FUZZY_IRL_REQUIRE_PRIVILEGED=1` (as `.ci/run` sets it)
//! it fails instead (`tests/common/privileged.rs`). Every namespace (which takes its veth end with it) and every
//! process is removed by a guard, also when a test fails.

#![cfg(feature = "zenoh")]

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::netns::{Hosts, ip, rx_bytes};
use common::{BIN, Guard, signal, small, worker_bin};

/// The namespaces, or `None` where this machine cannot make network
/// namespaces (said on stdout; a failure under
/// `FUZZY_IRL_REQUIRE_PRIVILEGED=1`, see `common::privileged`). Once the
/// probe has made one, failing to make these is the test's failure.
fn hosts_or_skip(tag: &str) -> Option<Hosts> {
    if !common::privileged::can_run(common::privileged::Need::NetworkNamespaces) {
        return None;
    }
    Some(Hosts::make(tag).unwrap_or_else(|why| panic!("cannot make the namespaces: {why}")))
}

fn learn_args(out: &Path, extra: &[&str]) -> Vec<String> {
    // A checkpoint after every rule: the tests watch it for progress.
    let mut v: Vec<String> = [
        "--checkpoint-interval-s",
        "0",
        "--islands",
        "3",
        "--delta",
        "0.9",
        "--config",
    ]
    .map(String::from)
    .to_vec();
    v.push(small().display().to_string());
    v.push("--out".into());
    v.push(out.display().to_string());
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

/// The in-process bytes of the same run.
fn in_process(out: &Path) -> Vec<u8> {
    let o = Command::new(BIN)
        .arg("learn")
        .arg("--quiet")
        .args(learn_args(out, &[]))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read(out.join("rules.json")).unwrap()
}

/// A run spread over the two hosts: the coordinator in a, two workers in
/// b, connected at `endpoint`; `zenoh_config` for every process.
struct Spread {
    coord: Guard,
    workers: Vec<Guard>,
    out: std::path::PathBuf,
    run_id: String,
    endpoint: String,
}

fn spread(hosts: &Hosts, dir: &Path, zenoh_config: Option<&Path>) -> Spread {
    spread_with(hosts, dir, zenoh_config, false)
}

/// [`spread`], with each worker in a pid namespace of its own when
/// `own_pids` (both are pid 1, as in two containers).
fn spread_with(hosts: &Hosts, dir: &Path, zenoh_config: Option<&Path>, own_pids: bool) -> Spread {
    let key = dir.join("run.key");
    let out = dir.join("remote");
    let endpoint = format!("tcp/{}:7447", hosts.a_ip);
    let run_id = format!("hosts-{}", std::process::id());
    let mut common: Vec<String> = vec!["--transport".into(), "zenoh".into()];
    if let Some(c) = zenoh_config {
        common.extend(["--zenoh-config".to_string(), c.display().to_string()]);
    }
    common.extend(["--key-file".to_string(), key.display().to_string()]);
    let mut args: Vec<String> = [
        "coordinator",
        "--quiet",
        "--run-id",
        &run_id,
        "--workers",
        "2",
        "--listen",
        &endpoint,
        "--connect-timeout-s",
        "60",
    ]
    .map(String::from)
    .to_vec();
    args.extend(common.iter().cloned());
    args.extend(learn_args(&out, &[]));
    let coord = Guard(Some(
        Hosts::command(&hosts.a, Path::new(BIN), &args)
            .spawn()
            .unwrap(),
    ));
    // The key file appears once the coordinator has checked its flags.
    common::wait_for_file(&key, Duration::from_secs(30));
    let mut worker_args: Vec<String> = [
        "--run-id",
        run_id.as_str(),
        "--connect",
        endpoint.as_str(),
        "--join-timeout-s",
        "60",
    ]
    .map(String::from)
    .to_vec();
    worker_args.extend(common);
    let workers = (0..2)
        .map(|_| {
            let mut c = if own_pids {
                Hosts::command_own_pids(&hosts.b, &worker_bin(), &worker_args)
            } else {
                Hosts::command(&hosts.b, &worker_bin(), &worker_args)
            };
            Guard(Some(c.spawn().unwrap()))
        })
        .collect();
    Spread {
        coord,
        workers,
        out,
        run_id,
        endpoint,
    }
}

/// Waits for the run's first checkpoint (the rounds are under way).
fn after_first_checkpoint(out: &Path) {
    common::wait_for_progress(out);
}

/// A coordinator in host a and two workers in host b, over the veth only:
/// the in-process bytes; traffic crossed the link; the workers could not
/// map the coordinator's tables (their `/dev/shm` is their own) and used
/// the copy it sent with the prepare instead of building their own.
#[test]
fn workers_on_another_host_give_the_in_process_bytes() {
    let Some(hosts) = hosts_or_skip("s") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let clean = in_process(&dir.path().join("clean"));
    let rx_before = hosts.rx_bytes_b();
    let run = spread(&hosts, dir.path(), None);
    let o = run.coord.wait(Duration::from_secs(180));
    let cerr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{cerr}");
    // The coordinator's line for the user names everything a worker needs.
    let hint = format!(
        "start each with `fuzzy-irl worker --run-id {} --transport zenoh --connect {} --key-file {}`",
        run.run_id,
        run.endpoint,
        dir.path().join("run.key").display()
    );
    assert!(cerr.contains(&hint), "{hint}\n{cerr}");
    for w in run.workers {
        let wo = w.wait(Duration::from_secs(30));
        let err = String::from_utf8_lossy(&wo.stderr);
        assert!(wo.status.success(), "{err}");
        assert!(err.contains("admitted as worker"), "{err}");
        assert!(
            err.contains("using the score tables the coordinator sent"),
            "{err}"
        );
        assert!(!err.contains("building the score tables here"), "{err}");
    }
    assert_eq!(std::fs::read(run.out.join("rules.json")).unwrap(), clean);
    let crossed = hosts.rx_bytes_b().saturating_sub(rx_before);
    assert!(crossed > 10_000, "only {crossed} bytes crossed the link");
}

/// A run spread over the hosts (each worker in a pid namespace of its own
/// when `own_pids`) with one remote worker SIGKILLed after the first
/// checkpoint; checks that the coordinator succeeds with the fault-free
/// bytes, and gives its stderr and the surviving workers.
fn kill_one_remote_worker(hosts: &Hosts, own_pids: bool) -> (String, Vec<Guard>) {
    let dir = tempfile::tempdir().unwrap();
    let clean = in_process(&dir.path().join("clean"));
    let mut run = spread_with(hosts, dir.path(), None, own_pids);
    after_first_checkpoint(&run.out);
    let victim = run.workers.remove(0);
    if let Some(c) = &victim.0 {
        signal("-9", c.id());
    }
    let o = run.coord.wait(Duration::from_secs(120));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    assert_eq!(std::fs::read(run.out.join("rules.json")).unwrap(), clean);
    drop(victim);
    (err, run.workers)
}

/// A remote worker SIGKILLed mid-run: its session's liveliness token
/// vanishes (its TCP socket closes), the coordinator moves its islands to
/// the other worker, and the bytes are the fault-free ones.
#[test]
fn a_killed_remote_worker_does_not_change_the_result() {
    let Some(hosts) = hosts_or_skip("k") else {
        return;
    };
    let (err, _survivors) = kill_one_remote_worker(&hosts, false);
    assert!(err.contains("is gone"), "the death was not noticed: {err}");
}

/// Two remote workers with the same process id (each is pid 1 in a pid
/// namespace of its own, as in two containers): the coordinator tells them
/// apart by their hello's nonce, which also names each one's liveliness
/// token. One is SIGKILLed mid-run: only it is gone, the other goes on with
/// both workers' islands (the coordinator runs none), and the bytes are
/// the fault-free ones. With tokens named by pid alone, the survivor's
/// token hid the death (or the death hid the survivor).
#[test]
fn workers_with_the_same_pid_are_told_apart() {
    let Some(hosts) = hosts_or_skip("d") else {
        return;
    };
    let (err, survivors) = kill_one_remote_worker(&hosts, true);
    assert!(err.contains("worker 0 is pid 1\n"), "{err}");
    assert!(err.contains("worker 1 is pid 1\n"), "{err}");
    assert_eq!(err.matches("is gone").count(), 1, "{err}");
    assert!(!err.contains("now run in the coordinator"), "{err}");
    for w in survivors {
        let wo = w.wait(Duration::from_secs(30));
        assert!(
            wo.status.success(),
            "{}",
            String::from_utf8_lossy(&wo.stderr)
        );
    }
}

/// A remote worker stopped (SIGSTOP) mid-run, with a 1 s lease: its
/// session stops sending keep-alives, the coordinator's router closes it
/// when the lease runs out, the coordinator takes the worker for dead and
/// finishes on the other one with the fault-free bytes. Woken afterwards
/// (SIGCONT), the worker finds no coordinator and exits on its own.
#[test]
fn a_stopped_remote_worker_is_taken_for_dead() {
    let Some(hosts) = hosts_or_skip("p") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let clean = in_process(&dir.path().join("clean"));
    let config = short_lease(dir.path());
    let mut run = spread(&hosts, dir.path(), Some(&config));
    after_first_checkpoint(&run.out);
    let sleeper = run.workers.remove(0);
    let pid = sleeper.0.as_ref().map(std::process::Child::id).unwrap();
    signal("-STOP", pid);
    let stopped = Instant::now();
    let o = run.coord.wait(Duration::from_secs(120));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("is gone"), "the stop was not noticed: {err}");
    assert_eq!(std::fs::read(run.out.join("rules.json")).unwrap(), clean);
    assert!(
        stopped.elapsed() < Duration::from_secs(60),
        "{:?}",
        stopped.elapsed()
    );
    signal("-CONT", pid);
    let wo = sleeper.wait(Duration::from_secs(30));
    let werr = String::from_utf8_lossy(&wo.stderr);
    assert!(
        werr.contains("coordinator is gone") || werr.contains("dismissed"),
        "{werr}"
    );
    for w in run.workers {
        w.wait(Duration::from_secs(30));
    }
}

/// A Zenoh configuration file in `dir` with a 1 s lease (a dead peer is
/// found within about a second) and multicast scouting off.
fn short_lease(dir: &Path) -> std::path::PathBuf {
    let config = dir.join("zenoh.json5");
    std::fs::write(
        &config,
        "{ scouting: { multicast: { enabled: false } }, \
         transport: { link: { tx: { lease: 1000, keep_alive: 4 } } } }",
    )
    .unwrap();
    config
}

/// The link cut mid-run (`ip link set … down`): with a 1 s lease the
/// coordinator sees both remote workers gone, runs the islands itself and
/// ends with the fault-free bytes; the workers, cut off from their
/// coordinator, exit on their own.
#[test]
fn a_cut_link_does_not_change_the_result() {
    let Some(hosts) = hosts_or_skip("c") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let clean = in_process(&dir.path().join("clean"));
    let config = short_lease(dir.path());
    let run = spread(&hosts, dir.path(), Some(&config));
    after_first_checkpoint(&run.out);
    ip(&["-n", &hosts.b, "link", "set", &hosts.dev_b, "down"]).unwrap();
    let cut = Instant::now();
    let o = run.coord.wait(Duration::from_secs(120));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("is gone"), "the cut was not noticed: {err}");
    assert_eq!(std::fs::read(run.out.join("rules.json")).unwrap(), clean);
    for w in run.workers {
        let wo = w.wait(Duration::from_secs(30));
        let werr = String::from_utf8_lossy(&wo.stderr);
        assert!(werr.contains("coordinator is gone"), "{werr}");
    }
    assert!(
        cut.elapsed() < Duration::from_secs(60),
        "{:?}",
        cut.elapsed()
    );
}

/// The environment variable that makes [`intruder`] act: `RUN_ID ENDPOINT`.
const INTRUDER_ENV: &str = "FUZZY_IRL_INTRUDER";

/// A third host, c, on the network of the coordinator's host a (its own
/// link to a, none to b), runs an intruder without the run's key: it
/// copies every message it sees and sends it again as it was (a
/// replay), with a byte flipped, and sealed under a key of its own
/// (forgeries). Its traffic crosses c's link; the coordinator and the
/// remote workers drop and log every copy; the bytes are the in-process
/// ones.
#[test]
fn forged_and_replayed_messages_from_a_third_host_are_dropped() {
    let Some(mut hosts) = hosts_or_skip("i") else {
        return;
    };
    let c = hosts
        .add_third("i")
        .unwrap_or_else(|why| panic!("cannot make the third namespace: {why}"));
    let dev_ac = hosts.third.as_ref().map(|(_, d)| d.clone()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let clean = in_process(&dir.path().join("clean"));
    let run = spread(&hosts, dir.path(), None);
    let from_c_before = rx_bytes(&hosts.a, &dev_ac);
    // The test binary itself, run again in c as the intruder (see
    // [`intruder`]); it connects once the coordinator listens.
    let mut intruder = Guard(Some(
        Command::new("ip")
            .args(["netns", "exec", &c])
            .arg(std::env::current_exe().unwrap())
            .args(["--exact", "intruder", "--ignored", "--nocapture"])
            .env(INTRUDER_ENV, format!("{} {}", run.run_id, run.endpoint))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    ));
    let o = run.coord.wait(Duration::from_secs(180));
    let err = String::from_utf8_lossy(&o.stderr);
    // Closing its stdin ends the intruder.
    drop(intruder.0.as_mut().and_then(|i| i.stdin.take()));
    let io = intruder.wait(Duration::from_secs(30));
    let said = String::from_utf8_lossy(&io.stdout);
    assert!(o.status.success(), "{err}");
    let replayed: usize = said
        .split("intruder replayed ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| {
            panic!(
                "the intruder did not report: {said} {}",
                String::from_utf8_lossy(&io.stderr)
            )
        });
    assert!(replayed > 0, "the intruder saw no message");
    assert!(err.contains("replayed"), "no replay was reported: {err}");
    assert!(err.contains("bad tag"), "no forgery was reported: {err}");
    // Both workers lived through the forgeries to the stop (a dead one's
    // islands would move to the other with the same bytes).
    assert!(!err.contains("is gone"), "{err}");
    assert!(!err.contains("now run in the coordinator"), "{err}");
    for w in run.workers {
        let wo = w.wait(Duration::from_secs(30));
        let werr = String::from_utf8_lossy(&wo.stderr);
        assert!(wo.status.success(), "{werr}");
        assert!(werr.contains("stopped by the coordinator"), "{werr}");
        assert!(
            werr.contains("dropped an unauthenticated message"),
            "{werr}"
        );
        assert!(werr.contains("bad message(s) in all"), "{werr}");
    }
    assert_eq!(std::fs::read(run.out.join("rules.json")).unwrap(), clean);
    // The copies came over c's own link.
    let from_c = rx_bytes(&hosts.a, &dev_ac).saturating_sub(from_c_before);
    assert!(from_c > 10_000, "only {from_c} bytes came from host c");
}

/// Not a test by itself: the intruder process of
/// [`forged_and_replayed_messages_from_a_third_host_are_dropped`], which
/// runs this test binary again in its third namespace with
/// [`INTRUDER_ENV`] set. Copies and forges the run's messages (see
/// `fuzzy_irl::transport::zenoh::replay_and_forge`) until its stdin
/// closes, then prints how many it replayed. Without the variable it does
/// nothing.
#[test]
#[ignore = "the intruder process of forged_and_replayed_messages_from_a_third_host_are_dropped"]
fn intruder() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let Ok(spec) = std::env::var(INTRUDER_ENV) else {
        return;
    };
    let (run_id, endpoint) = spec.split_once(' ').unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            let _ = std::io::copy(&mut std::io::stdin(), &mut std::io::sink());
            stop.store(true, Ordering::Relaxed);
        });
    }
    let began = Instant::now();
    // The coordinator may not listen yet.
    let replayed = loop {
        match fuzzy_irl::transport::zenoh::replay_and_forge(run_id, endpoint, &stop) {
            Ok(n) => break n,
            Err(_)
                if began.elapsed() < Duration::from_secs(60) && !stop.load(Ordering::Relaxed) =>
            {
                std::thread::sleep(Duration::from_millis(50));
            }
            Err(e) => panic!("the intruder could not connect: {e}"),
        }
    };
    println!("intruder replayed {replayed}");
}
