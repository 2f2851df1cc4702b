//! End-to-end tests of `fuzzy-irl learn` through the binary.

use std::path::Path;
use std::process::Output;

mod common;

use common::{run, small};

fn learn(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["learn", "--quiet", "--out", out.to_str().unwrap()];
    let cfg = small();
    if !extra.contains(&"--config") {
        args.extend(["--config", cfg.to_str().unwrap()]);
    }
    args.extend(extra);
    let o = run(&args);
    assert!(
        o.status.success(),
        "learn {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&read(p)).unwrap()
}

#[test]
fn learn_writes_rules_and_report() {
    let dir = tempfile::tempdir().unwrap();
    learn(dir.path(), &[]);
    let report = json(&dir.path().join("learn.json"));
    for field in [
        "rules",
        "examples_total",
        "examples_covered",
        "delta",
        "seed",
        "islands",
        "evaluator",
        "rule_evaluations",
        "wall_s",
        "precompute_s",
        "precompute_threads",
        "peak_rss_bytes",
    ] {
        assert!(
            report.get(field).is_some(),
            "learn.json lacks {field}: {report}"
        );
    }
    assert_eq!(report["examples_total"], 840);
    assert_eq!(report["examples_covered"], 840);
    assert_eq!(report["complete"], true);
    assert_eq!(report["evaluator"], "grid");
    let rules = json(&dir.path().join("rules.json"));
    let list = rules["rules"].as_array().unwrap();
    assert_eq!(list.len() as u64, report["rules"].as_u64().unwrap());
    assert!(list.len() > 3);
    for r in list {
        for t in r["inputs"].as_array().unwrap() {
            let v: Vec<f64> = ["a", "b", "c", "d"]
                .iter()
                .map(|k| t[k].as_f64().unwrap())
                .collect();
            assert!(v[0] <= v[1] && v[1] <= v[2] && v[2] <= v[3], "{t}");
        }
        assert_eq!(r["outputs"].as_array().unwrap().len(), 2);
    }
    assert_eq!(rules["seed"], 1);
    assert_eq!(rules["config"]["delta"], 0.5);
    assert!(dir.path().join("checkpoint.bin").exists());
}

#[test]
fn same_seed_same_bytes_across_threads_and_evaluators() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let c = tempfile::tempdir().unwrap();
    learn(a.path(), &["--islands", "3", "--threads", "1"]);
    learn(b.path(), &["--islands", "3", "--threads", "2"]);
    learn(c.path(), &["--islands", "3", "--evaluator", "scan"]);
    let ra = read(&a.path().join("rules.json"));
    assert_eq!(ra, read(&b.path().join("rules.json")));
    assert_eq!(ra, read(&c.path().join("rules.json")));
    let d = tempfile::tempdir().unwrap();
    learn(d.path(), &["--islands", "3", "--seed", "2"]);
    assert_ne!(ra, read(&d.path().join("rules.json")));
}

#[test]
fn resume_finishes_with_the_uninterrupted_bytes() {
    let full = tempfile::tempdir().unwrap();
    learn(full.path(), &["--islands", "2"]);
    let part = tempfile::tempdir().unwrap();
    learn(part.path(), &["--islands", "2", "--max-rules", "4"]);
    let report = json(&part.path().join("learn.json"));
    assert_eq!(report["rules"], 4);
    assert_eq!(report["complete"], false);
    assert!(report["examples_covered"].as_u64().unwrap() < 840);
    let o = run(&[
        "learn",
        "--quiet",
        "--resume",
        part.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        read(&full.path().join("rules.json")),
        read(&part.path().join("rules.json"))
    );
    let report = json(&part.path().join("learn.json"));
    assert_eq!(report["complete"], true);
    assert_eq!(report["resumed"], true);
}

fn assert_usage_error(args: &[&str], needles: &[&str], out: &Path) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "args {args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "args {args:?}: stderr lacks `{n}`: {err}");
    }
    assert!(
        !out.exists(),
        "{} was written despite the error",
        out.display()
    );
}

#[test]
fn bad_configs_exit_2_naming_file_and_field_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let text = std::fs::read_to_string(small()).unwrap();
    let cases = [
        (
            "unknown.toml",
            text.replace("[ga]", "[ga]\nmutation_rate = 0.3"),
            "mutation_rate",
        ),
        (
            "pop.toml",
            text.replace("population = 300", "population = 1"),
            "ga.population",
        ),
        (
            "prec.toml",
            text.replace("precision = 0.6", "precision = 0.7"),
            "variables[0].precision",
        ),
        (
            "prob.toml",
            text.replace("crossover_probability = 0.2", "crossover_probability = 2.0"),
            "ga.crossover_probability",
        ),
        (
            "delta.toml",
            text.replace("delta = 0.5", "delta = 0.0"),
            "delta",
        ),
        ("syntax.toml", text.replace("[ga]", "[ga"), "syntax.toml"),
        (
            "type.toml",
            text.replace("population = 300", "population = \"many\""),
            "population",
        ),
    ];
    for (name, body, field) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, body).unwrap();
        let p = path.to_str().unwrap();
        assert_usage_error(&["learn", "--config", p, "--out", o], &[name, field], &out);
    }
    let cfg = small();
    let c = cfg.to_str().unwrap();
    assert_usage_error(
        &["learn", "--config", c, "--delta", "1.5", "--out", o],
        &["--delta", "delta"],
        &out,
    );
    assert_usage_error(
        &["learn", "--config", c, "--islands", "0", "--out", o],
        &["islands.count"],
        &out,
    );
    assert_usage_error(
        &["learn", "--config", "/nonexistent/x.toml", "--out", o],
        &["/nonexistent/x.toml"],
        &out,
    );
    assert_usage_error(
        &["learn", "--evaluator", "fast", "--out", o],
        &["fast"],
        &out,
    );
    assert_usage_error(
        &["learn", "--max-rules", "0", "--out", o],
        &["--max-rules"],
        &out,
    );
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o2 = run(&["learn", "--resume", empty.to_str().unwrap()]);
    assert_eq!(o2.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o2.stderr).contains("checkpoint.bin"));
    std::fs::write(empty.join("checkpoint.bin"), b"not a checkpoint").unwrap();
    let o3 = run(&["learn", "--resume", empty.to_str().unwrap()]);
    assert_eq!(o3.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o3.stderr).contains("not a fuzzy-irl checkpoint"));
    let o4 = run(&[
        "learn",
        "--resume",
        empty.to_str().unwrap(),
        "--delta",
        "0.2",
    ]);
    assert_eq!(o4.status.code(), Some(2));
}

#[test]
fn help_documents_every_flag() {
    let o = run(&["learn", "--help"]);
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    for flag in [
        "--config",
        "--delta",
        "--seed",
        "--islands",
        "--evaluator",
        "--max-rules",
        "--out",
        "--resume",
        "--quiet",
        "--threads",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}: {help}");
    }
}

#[test]
fn the_issue_flags_of_study_export_and_eval_are_documented() {
    for (command, flags) in [
        (
            "study",
            &[
                "--config",
                "--study",
                "--deltas",
                "--seeds",
                "--runs",
                "--workers",
                "--out",
                "--threads",
            ][..],
        ),
        (
            "export",
            &["--rules", "--format", "--output", "--conjunction"][..],
        ),
        (
            "eval",
            &["--rules", "--input", "--output", "--conjunction"][..],
        ),
    ] {
        let o = run(&[command, "--help"]);
        assert!(o.status.success(), "{command}");
        let help = String::from_utf8_lossy(&o.stdout);
        for flag in flags {
            assert!(help.contains(flag), "{command} --help lacks {flag}: {help}");
        }
    }
}

/// Without the `iceoryx2` feature there is no worker transport: asking for
/// workers is a usage error, and nothing is written.
#[cfg(not(feature = "iceoryx2"))]
#[test]
fn workers_without_a_worker_transport_are_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = run(&["learn", "--workers", "2", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--workers") && err.contains("iceoryx2"),
        "{err}"
    );
    assert!(!out.exists());
}
