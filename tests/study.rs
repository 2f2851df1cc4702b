//! End-to-end tests of `fuzzy-irl study`: a tiny study with two δ values,
//! resumed with a third; bad flags and an incompatible study directory.

use std::path::Path;
use std::process::{Command, Output};

mod common;

use common::{BIN, small};

fn study(out: &Path, deltas: &str, extra: &[&str]) -> Output {
    Command::new(BIN)
        .args(["study", "--seeds", "1", "--runs", "1", "--deltas", deltas])
        .arg("--config")
        .arg(small())
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// A study file in `dir` of one δ (0.6), one seed and one run, naming the
/// small learner config (copied beside it), with `extra` keys.
fn tiny_study_file(dir: &Path, extra: &str) -> std::path::PathBuf {
    std::fs::copy(small(), dir.join("small.toml")).unwrap();
    let file = dir.join("tiny_study.toml");
    let text = "deltas = [0.6]\nseeds = 1\nruns_per_env = 1\nconfig = \"small.toml\"\n";
    std::fs::write(&file, format!("{text}{extra}")).unwrap();
    file
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn a_study_writes_its_files_and_a_rerun_skips_finished_points() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let o = study(&out, "0.3,0.6", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = json(&out.join("study.json"));
    let points = s["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    for (p, d) in points.iter().zip([0.3, 0.6]) {
        assert_eq!(p["delta"], d);
        assert_eq!(p["seed"], 1);
        assert!(p["rules"].as_u64().unwrap() > 0);
        assert_eq!(p["total_runs"], 3, "one run in each shipped environment");
        let rules = out
            .join("points")
            .join(format!("delta-{d}-seed-1"))
            .join("rules.json");
        let r = json(&rules);
        assert_eq!(
            r["rules"].as_array().unwrap().len() as u64,
            p["rules"].as_u64().unwrap()
        );
    }
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "delta,seed,rules,avg_velocity_change_cm_s,avg_rd_cm,avg_velocity_cm_s,completed_runs,total_runs,collisions,learn_wall_s"
        )
    );
    assert_eq!(lines.count(), 2);
    let svg = std::fs::read_to_string(out.join("fig3.svg")).unwrap();
    assert!(svg.contains("(a) number of rules") && svg.contains("(d) average linear velocity"));

    // Mark a finished point: a rerun that skips it leaves the mark alone.
    let mut marked = s.clone();
    marked["points"][0]["rules"] = 777_777.into();
    std::fs::write(out.join("study.json"), serde_json::to_vec(&marked).unwrap()).unwrap();
    let o = study(&out, "0.3,0.6,0.9", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("2 of 3 point(s) already in"), "{err}");
    let s = json(&out.join("study.json"));
    let points = s["points"].as_array().unwrap();
    assert_eq!(points.len(), 3);
    assert_eq!(points[0]["rules"], 777_777, "the finished point was redone");
    assert_eq!(points[2]["delta"], 0.9);
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    assert!(
        csv.lines().nth(1).unwrap().starts_with("0.3,1,777777,"),
        "{csv}"
    );
}

#[test]
fn a_study_is_deterministic_whatever_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let strip = |v: serde_json::Value| {
        let mut v = v;
        for p in v["points"].as_array_mut().unwrap() {
            p["learn_wall_s"] = 0.into();
        }
        v
    };
    let one = dir.path().join("one");
    let two = dir.path().join("two");
    assert!(study(&one, "0.3,0.6", &["--threads", "1"]).status.success());
    assert!(study(&two, "0.3,0.6", &["--threads", "2"]).status.success());
    assert_eq!(
        strip(json(&one.join("study.json"))),
        strip(json(&two.join("study.json")))
    );
}

#[test]
fn bad_flags_and_a_foreign_study_directory_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "deltas = [0.3]\nseeds = 0\n").unwrap();
    let bad = bad.to_str().unwrap();
    for (deltas, extra, needle) in [
        (
            "0.3,1.5",
            &[][..],
            "--deltas: field `deltas[1]`: expected a δ with 0 < δ < 1, got 1.5",
        ),
        (
            "0.3",
            &["--study", bad][..],
            "bad.toml: field `seeds`: expected at least 1 seed, got 0",
        ),
        ("0.3,x", &[][..], "--deltas"),
        ("0.3", &["--threads", "0"][..], "--threads"),
        (
            "0.3",
            &["--study", "/nonexistent/study.toml"][..],
            "/nonexistent/study.toml",
        ),
    ] {
        let o = study(&out, deltas, extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{deltas} {extra:?}: {err}");
        assert!(err.contains(needle), "{deltas} {extra:?}: {err}");
    }
    assert!(!out.exists(), "a usage error wrote the study directory");

    // A study made with another config is not mixed with this one.
    assert!(study(&out, "0.6", &[]).status.success());
    let o = Command::new(BIN)
        .args([
            "study", "--seeds", "1", "--runs", "1", "--deltas", "0.6", "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("study.json") && err.contains("different learner configuration"),
        "{err}"
    );
}

#[cfg(feature = "iceoryx2")]
#[test]
fn a_study_with_worker_processes_gives_the_in_process_points() {
    let worker = Path::new(BIN).with_file_name("fuzzy-irl-worker");
    assert!(
        worker.is_file(),
        "{} is missing: run the tests with `cargo test --release --workspace`",
        worker.display()
    );
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("in"), dir.path().join("w"));
    assert!(study(&a, "0.6", &[]).status.success());
    let o = study(
        &b,
        "0.6",
        &["--workers", "2", "--worker-bin", worker.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let point = |d: &Path| std::fs::read(d.join("points/delta-0.6-seed-1/rules.json")).unwrap();
    assert_eq!(point(&a), point(&b));
    let strip = |v: serde_json::Value| {
        let mut v = v;
        v["points"][0]["learn_wall_s"] = 0.into();
        v
    };
    assert_eq!(
        strip(json(&a.join("study.json"))),
        strip(json(&b.join("study.json")))
    );
}

#[test]
fn a_study_file_names_its_learner_config_and_can_be_given_as_config() {
    let dir = tempfile::tempdir().unwrap();
    let file = tiny_study_file(dir.path(), "");
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    let run = |args: &[&str], out: &Path| {
        let o = Command::new(BIN)
            .arg("study")
            .args(args)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    let f = file.to_str().unwrap();
    run(&["--config", f], &a);
    run(&["--study", f], &b);
    assert!(study(&c, "0.6", &[]).status.success());
    let strip = |d: &Path| {
        let mut v = json(&d.join("study.json"));
        v["points"][0]["learn_wall_s"] = 0.into();
        v
    };
    assert_eq!(strip(&a), strip(&c));
    assert_eq!(strip(&b), strip(&c));
}

/// `--envs b` drives every point in environment (b) alone (Fig. 3 as the
/// paper measured it), as the study file's `envs = ["b"]` does, with the
/// rules a study in a, b, c learns; an environment file given by path is
/// driven under its own name.
#[test]
fn a_study_drives_its_points_in_the_environments_named() {
    let dir = tempfile::tempdir().unwrap();
    let file = tiny_study_file(dir.path(), "envs = [\"b\"]\n");
    let out = |name: &str| dir.path().join(name);
    let flag = study(&out("flag"), "0.6", &["--envs", "b"]);
    assert!(
        flag.status.success(),
        "{}",
        String::from_utf8_lossy(&flag.stderr)
    );
    let o = Command::new(BIN)
        .args(["study", "--study", file.to_str().unwrap(), "--out"])
        .arg(out("file"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let all = study(&out("all"), "0.6", &[]);
    assert!(all.status.success());
    let strip = |d: &Path| {
        let mut v = json(&d.join("study.json"));
        v["points"][0]["learn_wall_s"] = 0.into();
        v
    };
    let (flag, file, all) = (strip(&out("flag")), strip(&out("file")), strip(&out("all")));
    assert_eq!(flag, file);
    assert_eq!(flag["environments"], serde_json::json!(["b"]));
    assert_eq!(all["environments"], serde_json::json!(["a", "b", "c"]));
    assert_eq!(flag["points"][0]["total_runs"], 1);
    assert_eq!(all["points"][0]["total_runs"], 3);
    // The same rules, driven in b alone.
    assert_eq!(flag["points"][0]["rules"], all["points"][0]["rules"]);
    // An environment file by path, beside a shipped one.
    let env_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/environments/c.toml");
    let mixed = study(
        &out("mixed"),
        "0.6",
        &["--envs", "b", "--env", env_file.to_str().unwrap()],
    );
    assert!(
        mixed.status.success(),
        "{}",
        String::from_utf8_lossy(&mixed.stderr)
    );
    assert_eq!(
        json(&out("mixed").join("study.json"))["environments"],
        serde_json::json!(["b", "c"])
    );
}

/// A point that fails ends the study with its error (exit 1) and no
/// point is started after it: on one thread, with the folder of the
/// first point handed out (the largest δ) taken by a file, the other
/// point is never learned.
#[test]
fn a_failed_point_ends_the_study_and_no_point_starts_after_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    std::fs::create_dir_all(out.join("points")).unwrap();
    std::fs::write(out.join("points/delta-0.6-seed-1"), "not a folder").unwrap();
    let o = study(&out, "0.5,0.6", &["--threads", "1"]);
    let said = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{said}");
    assert!(said.contains("delta-0.6-seed-1"), "{said}");
    // No point was recorded, so the study leaves none of the files it
    // began with (docs/dev/testing.md, "What a failed run leaves"), and
    // what it found there stays.
    assert!(!out.join("study.json").exists(), "{said}");
    assert!(!out.join("points/delta-0.5-seed-1").exists());
    assert!(out.join("points/delta-0.6-seed-1").is_file());
    assert!(!said.contains("warning"), "{said}");
}
