//! Helpers of the worker-process tests (`tests/workers.rs`,
//! `tests/worker_faults.rs`): a coordinator with its workers, a learning
//! run's bytes, what a run must leave behind (nothing), and waiting for
//! the processes of a run.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use super::{BIN, Guard, exit_within, signal, small, worker_bin};

pub fn run_id(test: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    format!("test-{test}-{}-{nanos}", std::process::id())
}

pub fn coordinator(out: &Path, workers: u32, id: &str, extra: &[&str]) -> Command {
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

pub fn learn(out: &Path, workers: u32, test: &str) -> Vec<u8> {
    learn_with(out, workers, test, &[])
}

/// A learning run of `workers` workers (0: in-process) into `out`; its
/// rule base. Not `--quiet`: the workers' own lines prove that each
/// lived to the stop ([`workers_lived`]), since a dead worker's islands
/// move to the others with the same bytes.
pub fn learn_with(out: &Path, workers: u32, test: &str, extra: &[&str]) -> Vec<u8> {
    let id = run_id(test);
    let child = coordinator(out, workers, &id, extra).spawn().unwrap();
    let o = Guard(Some(child)).wait(Duration::from_secs(120));
    assert!(
        o.status.success(),
        "workers {workers}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    if let Err(why) = workers_lived(&stderr, workers as usize) {
        panic!("workers {workers}: {why}: {stderr}");
    }
    // The workers mapped the coordinator's score tables (a worker that
    // cannot says it builds its own).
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

/// What a coordinator's log (its workers' lines included) says when a
/// worker did not live to the end of the run: it died, was taken for dead,
/// was killed, crashed on a fault, or never connected.
const A_WORKER_DIED: [&str; 6] = [
    "is gone",
    "now run in the coordinator",
    " ended with ",
    "still running 5 s after the stop",
    "exited with",
    "crashes on a dropped message",
];

/// `Ok` if the log of a run that was not `--quiet` shows each of its
/// `workers` workers stopped by the coordinator and none of them dead
/// ([`A_WORKER_DIED`]; the coordinator says how each worker that did not
/// exit 0 of itself ended); otherwise why not.
pub fn workers_lived(log: &str, workers: usize) -> Result<(), String> {
    if let Some(sign) = A_WORKER_DIED.iter().find(|s| log.contains(*s)) {
        return Err(format!("a worker died: the log says {sign:?}"));
    }
    let stopped = log.matches("stopped by the coordinator").count();
    if stopped != workers {
        return Err(format!(
            "{stopped} of {workers} worker(s) said they were stopped by the coordinator"
        ));
    }
    Ok(())
}

/// No iceoryx2 node (alive or dead) or service of run `id` remains: no
/// node files, ports or shared-memory segments are left behind.
pub fn assert_nothing_left(id: &str) {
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

/// `command` spawned, with a thread collecting its stderr (drained all
/// along: the progress bar writes there) that also passes on each line.
pub fn spawn_logged(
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
pub fn wait_for_pids(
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

/// `command` (a coordinator of 2 workers writing into `out`) running,
/// after its first checkpoint.
pub fn running_after_first_checkpoint(
    command: Command,
    out: &Path,
    id: &str,
) -> (Guard, Vec<u32>, std::thread::JoinHandle<String>) {
    let (guard, lines, log) = spawn_logged(command);
    let pids = wait_for_pids(&lines, "is pid ", 2)
        .unwrap_or_else(|e| panic!("the coordinator names its workers: {e}"));
    super::wait_for_progress(out);
    // The check that nothing is left behind can see a live run.
    let live = fuzzy_irl::transport::iceoryx::leftovers(id).unwrap();
    assert!(
        live.iter().any(|l| l.starts_with("alive node"))
            && live.iter().any(|l| l.starts_with("service")),
        "{live:?}"
    );
    (guard, pids, log)
}

/// Kills workers `which` of a running coordinator, waits for it to
/// finish, checks its rules.json is `clean` and nothing is left; its log.
pub fn finish_after_killing(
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
pub fn finish_after_killing_pids(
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

/// Waits until every process of `pids` has exited (gone, or a zombie
/// its parent has not reaped), failing after `limit`: `what` names them.
pub fn wait_until_gone(pids: &[u32], limit: Duration, what: &str) {
    let alive = |pid: u32| {
        std::fs::read_to_string(format!("/proc/{pid}/stat"))
            .map(|s| !s.split(") ").nth(1).unwrap_or("").starts_with('Z'))
            .unwrap_or(false)
    };
    let start = Instant::now();
    while pids.iter().any(|&p| alive(p)) {
        assert!(start.elapsed() < limit, "{what} {pids:?} are still running");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A loopback port nothing listens on (bound by the system, then freed).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}
