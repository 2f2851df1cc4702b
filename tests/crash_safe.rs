//! Crash-safe files (issue 13): the process is SIGKILLed at random
//! instants, again and again, while it writes `checkpoint.bin`,
//! `rules.json`, `learn.json` and `study.json`. After every kill each of
//! them is absent or a complete file that loads; `--resume` always works;
//! the run finally gives the bytes of an uninterrupted one; no temporary
//! file is left. The instants come from a seeded stream, spread over the
//! length of an uninterrupted run measured first.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

mod common;

use common::{BIN, small};
use fuzzy_irl::irl::checkpoint::Checkpoint;
use fuzzy_irl::rules_file::RulesFile;
use fuzzy_irl::study::StudyFile;

/// Kills per test (two tests: 50 kills in all).
const KILLS: usize = 25;

/// Starts `fuzzy-irl ARGS` writing into `out` (`--out out`, unless ARGS
/// resume, which writes where it resumes).
fn spawn(args: &[&str], out: &Path) -> Child {
    spawn_faulty(args, out, None)
}

/// [`spawn`], stalling at fault point `fault` if one is given.
fn spawn_faulty(args: &[&str], out: &Path, fault: Option<&str>) -> Child {
    let mut cmd = Command::new(BIN);
    cmd.args(args);
    if !args.contains(&"--resume") {
        cmd.arg("--out").arg(out);
    }
    if let Some(point) = fault {
        cmd.env(fuzzy_irl::fault::FAULT_ENV, point);
    }
    cmd.stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts")
}

/// `learn` of the small test config on one thread, quietly, with `extra`.
fn small_learn<'a>(config: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    [
        &["learn", "--quiet", "--threads", "1", "--config", config][..],
        extra,
    ]
    .concat()
}

/// Runs to the end; its wall time.
fn finish(args: &[&str], out: &Path) -> Duration {
    let t = Instant::now();
    let o = spawn(args, out).wait_with_output().expect("waits");
    assert!(
        o.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    t.elapsed()
}

/// Kills `child` after `after`, unless it ends first; true if killed.
/// A run that ends by itself must succeed.
fn kill_after(mut child: Child, after: Duration) -> bool {
    let deadline = Instant::now() + after;
    loop {
        if let Some(status) = child.try_wait().expect("polls") {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut e, &mut err);
            }
            assert!(status.success(), "a run after a kill failed: {err}");
            return false;
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            let _ = child.wait();
            return true;
        }
        std::thread::yield_now();
    }
}

fn no_temporary_files(dir: &Path) {
    let left: Vec<String> = std::fs::read_dir(dir)
        .expect("the output directory reads")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp."))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

/// Starts the command `args()` names, writing into `out`, again and again,
/// and SIGKILLs each run at a seeded random instant within the first 80 %
/// of `span`, until [`KILLS`] kills have landed (failing after 4 × `KILLS`
/// runs); after each run, `after(killed)` checks the files it left.
fn kill_at_random_instants<'a>(
    seed: u64,
    span: Duration,
    out: &Path,
    mut args: impl FnMut() -> &'a [&'a str],
    mut after: impl FnMut(bool),
) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let (mut kills, mut attempts) = (0, 0);
    while kills < KILLS {
        attempts += 1;
        assert!(
            attempts <= 4 * KILLS,
            "only {kills} kills in {attempts} runs"
        );
        let at = span.mul_f64(rng.random_range(0.0..0.8));
        let killed = kill_after(spawn(args(), out), at);
        kills += usize::from(killed);
        after(killed);
    }
}

#[test]
fn learn_killed_at_random_instants_leaves_whole_files_and_resumes_to_the_same_bytes() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let config = small();
    let config = config.to_str().expect("utf-8 path");
    // A checkpoint after every rule, so that kills land in its writes.
    let every = ["--checkpoint-interval-s", "0"];
    let fresh = small_learn(config, &every);
    let reference = dir.path().join("reference");
    let span = finish(&fresh, &reference);
    let want = std::fs::read(reference.join("rules.json")).expect("reference rules");

    let out = dir.path().join("killed");
    let out_s = out.to_str().expect("utf-8 path").to_string();
    let resume = [
        &["learn", "--quiet", "--threads", "1", "--resume", &out_s][..],
        &every,
    ]
    .concat();
    let mut finished = 0;
    let next = || -> &[&str] {
        if out.join("checkpoint.bin").exists() {
            &resume
        } else {
            &fresh
        }
    };
    kill_at_random_instants(13, span, &out, next, |killed| {
        if !killed {
            // Done: learn again from scratch over the finished files, so
            // later kills also land while rules.json is being replaced.
            finished += 1;
            assert_eq!(std::fs::read(out.join("rules.json")).expect("rules"), want);
            std::fs::remove_file(out.join("checkpoint.bin")).expect("removes");
        }
        if out.join("checkpoint.bin").exists() {
            Checkpoint::load(&out.join("checkpoint.bin")).expect("a whole checkpoint");
        }
        if out.join("rules.json").exists() {
            RulesFile::load(&out.join("rules.json")).expect("a whole rules.json");
        }
        if out.join("learn.json").exists() {
            let text = std::fs::read_to_string(out.join("learn.json")).expect("reads");
            serde_json::from_str::<serde_json::Value>(&text).expect("a whole learn.json");
        }
    });
    finish(next(), &out);
    assert_eq!(
        std::fs::read(out.join("rules.json")).expect("rules"),
        want,
        "after {KILLS} kills ({finished} runs ended by themselves) the rules differ"
    );
    no_temporary_files(&out);
}

#[test]
fn study_killed_at_random_instants_leaves_a_whole_study_json_and_resumes() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let config = small();
    let config = config.to_str().expect("utf-8 path");
    let args = [
        "study",
        "--quiet",
        "--seeds",
        "1",
        "--runs",
        "1",
        "--threads",
        "1",
        "--deltas",
        "0.3,0.6,0.9",
        "--config",
        config,
    ];
    let strip = |p: &Path| {
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(p).expect("reads")).expect("json");
        for p in v["points"].as_array_mut().expect("points") {
            p["learn_wall_s"] = 0.into();
        }
        v
    };
    let reference = dir.path().join("reference");
    let span = finish(&args, &reference);
    let out = dir.path().join("killed");
    kill_at_random_instants(
        14,
        span,
        &out,
        || &args,
        |killed| {
            if !killed {
                // Done: study again over the finished files.
                std::fs::remove_file(out.join("study.json")).expect("removes");
            }
            if out.join("study.json").exists() {
                StudyFile::load(&out.join("study.json")).expect("a whole study.json");
            }
        },
    );
    finish(&args, &out);
    assert_eq!(
        strip(&out.join("study.json")),
        strip(&reference.join("study.json"))
    );
    no_temporary_files(&out);
}

/// Waits until `child` stalls at fault point `point` (its fault line
/// names its own pid), then kills and reaps it.
fn kill_at_fault(mut child: Child, point: &str) {
    let pid = stalled_pid(&mut child, point);
    assert_eq!(pid, child.id());
    child.kill().expect("kills");
    child.wait().expect("reaps");
}

/// Waits for the fault line of a child stalled at `point`; its pid.
fn stalled_pid(child: &mut Child, point: &str) -> u32 {
    use std::io::BufRead;
    let err = child.stderr.take().expect("piped stderr");
    for line in std::io::BufReader::new(err).lines() {
        let line = line.expect("reads stderr");
        if let Some(rest) = line.strip_prefix("fault: pid ") {
            assert!(line.ends_with(&format!("stalls at {point}")), "{line}");
            return rest
                .split_whitespace()
                .next()
                .and_then(|p| p.parse().ok())
                .expect("a pid");
        }
    }
    panic!("the child ended without reaching {point}");
}

/// `--checkpoint-interval-s` longer than the run: the checkpoint is
/// written twice, the empty state before the first round and the last
/// rule's state after the run, so fault point `write:checkpoint.bin:3` is
/// never reached and the run ends by itself; a kill in the middle of the
/// second write leaves the empty state. With an interval of 0 (a
/// checkpoint after every rule) the third write is reached, and a kill
/// there leaves the first rule's. Each killed run resumes to the
/// uninterrupted bytes.
#[test]
fn checkpoints_are_written_at_most_once_per_interval_and_after_the_last_rule() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let config = small();
    let config = config.to_str().expect("utf-8 path");
    let args = |every| {
        small_learn(
            config,
            &["--max-rules", "5", "--checkpoint-interval-s", every],
        )
    };
    let reference = dir.path().join("reference");
    finish(&args("0"), &reference);
    let want = std::fs::read(reference.join("rules.json")).expect("reference rules");

    // A long interval: two writes in all.
    let out = dir.path().join("long");
    let mut child = spawn_faulty(&args("3600"), &out, Some("write:checkpoint.bin:3"));
    let status = common::exit_within(
        &mut child,
        Duration::from_secs(30),
        "a run with no third checkpoint write ends by itself",
    );
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    assert!(status.success() && !err.contains("fault:"), "{err}");
    assert!(std::fs::read(out.join("rules.json")).expect("rules") == want);
    let last = Checkpoint::load(&out.join("checkpoint.bin")).expect("a whole checkpoint");
    assert_eq!(
        last.state.rules.len(),
        5,
        "the last rule's state is written"
    );

    for (every, point, rules_on_disk) in [
        ("3600", "write:checkpoint.bin:2", 0),
        ("0", "write:checkpoint.bin:3", 1),
    ] {
        let out = dir.path().join(format!("killed-{every}"));
        kill_at_fault(spawn_faulty(&args(every), &out, Some(point)), point);
        let cp = Checkpoint::load(&out.join("checkpoint.bin")).expect("a whole checkpoint");
        assert_eq!(
            cp.state.rules.len(),
            rules_on_disk,
            "--checkpoint-interval-s {every}, killed at {point}: the checkpoint left"
        );
        // `--max-rules` is a flag of the run, not of its checkpoint.
        let out_s = out.to_str().expect("utf-8 path");
        let resume = ["learn", "--quiet", "--threads", "1", "--max-rules", "5"];
        finish(&[&resume[..], &["--resume", out_s]].concat(), &out);
        assert!(
            std::fs::read(out.join("rules.json")).expect("rules") == want,
            "--checkpoint-interval-s {every}: the resumed run's rules differ"
        );
        no_temporary_files(&out);
    }
}

#[test]
fn a_kill_in_the_middle_of_a_write_leaves_the_old_file_and_the_next_run_cleans_up() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let config = small();
    let config = config.to_str().expect("utf-8 path");
    let learn = |seed| small_learn(config, &["--seed", seed]);
    let other = dir.path().join("seed2");
    finish(&learn("2"), &other);
    for file in ["rules.json", "checkpoint.bin"] {
        let out = dir.path().join(file);
        finish(&learn("1"), &out);
        let old = std::fs::read(out.join(file)).expect("reads");
        let point = format!("write:{file}");
        kill_at_fault(spawn_faulty(&learn("2"), &out, Some(&point)), &point);
        assert_eq!(
            std::fs::read(out.join(file)).expect("reads"),
            old,
            "{file} is not the old version after a kill mid-write"
        );
        let temps = std::fs::read_dir(&out)
            .expect("lists")
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp."))
            .count();
        assert_eq!(temps, 1, "the half-written temporary file");
        // The next run removes it and writes the new version whole.
        finish(&learn("2"), &out);
        assert_eq!(
            std::fs::read(out.join("rules.json")).expect("reads"),
            std::fs::read(other.join("rules.json")).expect("reads")
        );
        no_temporary_files(&out);
    }
}

/// A tmpfs of `size` mounted at a directory, unmounted when dropped (also
/// when the test fails).
struct TinyDisk(std::path::PathBuf);

impl TinyDisk {
    fn mount(at: &Path, size: &str) -> Result<Self, String> {
        std::fs::create_dir_all(at).map_err(|e| e.to_string())?;
        let o = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(at)
            .output()
            .map_err(|e| e.to_string())?;
        if !o.status.success() {
            return Err(String::from_utf8_lossy(&o.stderr).trim().to_string());
        }
        Ok(Self(at.to_path_buf()))
    }
}

impl Drop for TinyDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_is_a_clear_error_and_leaves_the_previous_files_whole() {
    let dir = tempfile::tempdir().expect("a temp dir");
    // Root only: a skip said on stdout, a failure in CI (common::privileged).
    if !common::privileged::can_run(common::privileged::Need::Mounts) {
        return;
    }
    let disk = TinyDisk::mount(&dir.path().join("disk"), "32k")
        .unwrap_or_else(|why| panic!("cannot mount a tmpfs: {why}"));
    let out = disk.0.join("run");
    let config = small();
    let config = config.to_str().expect("utf-8 path");
    let base = small_learn(config, &[]);
    // A short run fits (its rules.json is a few kB)...
    finish(&small_learn(config, &["--max-rules", "3"]), &out);
    let old: Vec<Vec<u8>> = ["rules.json", "checkpoint.bin", "learn.json"]
        .iter()
        .map(|f| std::fs::read(out.join(f)).expect("reads"))
        .collect();
    // ...the whole one does not (55 kB of rules).
    let o = spawn(&base, &out).wait_with_output().expect("waits");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("rules.json") && err.contains("No space left"),
        "the error names the file and the cause: {err}"
    );
    let rules = std::fs::read(out.join("rules.json")).expect("reads");
    assert_eq!(rules, old[0], "rules.json is not the previous one");
    RulesFile::load(&out.join("rules.json")).expect("the previous rules load");
    assert_eq!(
        std::fs::read(out.join("learn.json")).expect("reads"),
        old[2]
    );
    Checkpoint::load(&out.join("checkpoint.bin")).expect("a whole checkpoint");
    no_temporary_files(&out);
}
