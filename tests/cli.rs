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
    // A whole checkpoint, so that the refusal can only be the flags':
    // --resume takes every setting from it.
    let whole = dir.path().join("whole");
    learn(&whole, &["--max-rules", "2"]);
    let checkpoint = std::fs::read(whole.join("checkpoint.bin")).unwrap();
    fuzzy_irl::irl::checkpoint::Checkpoint::load(&whole.join("checkpoint.bin")).unwrap();
    let o4 = run(&[
        "learn",
        "--resume",
        whole.to_str().unwrap(),
        "--delta",
        "0.2",
    ]);
    let err = String::from_utf8_lossy(&o4.stderr);
    assert_eq!(o4.status.code(), Some(2), "{err}");
    assert!(
        err.contains("'--resume <DIR>' cannot be used with '--delta <D>'"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(whole.join("checkpoint.bin")).unwrap(),
        checkpoint,
        "the refused resume touched the checkpoint"
    );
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

/// Every output folder given as a file is a usage error that names it,
/// for every command that writes one, and the file is left as it was.
#[test]
fn an_output_folder_that_is_a_file_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, b"mine").unwrap();
    let f = file.to_str().unwrap();
    let cfg = small();
    let cfg = cfg.to_str().unwrap();
    let cases: [&[&str]; 6] = [
        &["learn", "--config", cfg, "--out", f],
        &["simulate", "--baseline", "--runs", "1", "--out", f],
        &[
            "study", "--config", cfg, "--deltas", "0.5", "--seeds", "1", "--out", f,
        ],
        &["reproduce", "--out", f],
        &[
            "maps", "generate", "--count", "1", "--seed", "1", "--out", f,
        ],
        &["learn", "--resume", f],
    ];
    for args in cases {
        let o = run(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(f) && err.contains("is a file"),
            "{args:?}: {err}"
        );
        assert_eq!(read(&file), b"mine", "{args:?}");
    }
}

/// Bad worker and transport flags exit 2 with a message naming the flag,
/// before anything is written: `--out` does not exist afterwards.
#[cfg(feature = "zenoh")]
#[test]
fn bad_transport_flags_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let bad_config = dir.path().join("bad.json5");
    std::fs::write(&bad_config, "{\n  mode: \"router\",\n  bogus_key: 3,\n}\n").unwrap();
    let bad_config = bad_config.to_str().unwrap();
    let rules = dir.path().join("rules");
    learn(&rules, &["--max-rules", "2"]);
    let rules = rules.join("rules.json");
    let rules = rules.to_str().unwrap();
    let cfg = small();
    let cfg = cfg.to_str().unwrap();
    let learn_z = [
        "learn",
        "--config",
        cfg,
        "--workers",
        "1",
        "--transport",
        "zenoh",
    ];
    let coord_z = [
        "coordinator",
        "--config",
        cfg,
        "--run-id",
        "t",
        "--workers",
        "1",
        "--transport",
        "zenoh",
    ];
    // (flags, what the message must name)
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            [&learn_z[..], &["--listen", "tcp/nothost:abc"]].concat(),
            "expected a port number",
        ),
        (
            [&learn_z[..], &["--listen", "tcp/nothost.invalid:7447"]].concat(),
            "cannot resolve",
        ),
        (
            [&learn_z[..], &["--listen", "tls/127.0.0.1:7447"]].concat(),
            "TCP transport only",
        ),
        (
            [&learn_z[..], &["--zenoh-config", bad_config]].concat(),
            "line 3",
        ),
        (
            [&learn_z[..], &["--zenoh-config", "/missing/zenoh.json5"]].concat(),
            "--zenoh-config",
        ),
        (
            vec![
                "learn",
                "--config",
                cfg,
                "--workers",
                "1",
                "--listen",
                "tcp/127.0.0.1:0",
            ],
            "only with --transport zenoh",
        ),
        (
            vec![
                "learn",
                "--config",
                cfg,
                "--workers",
                "1",
                "--worker-bin",
                "/missing/worker",
            ],
            "--worker-bin",
        ),
        (
            vec![
                "learn",
                "--config",
                cfg,
                "--workers",
                "1",
                "--run-id",
                "a b/c",
            ],
            "--run-id",
        ),
        (
            [&coord_z[..], &["--key-file", "/missing/dir/key"]].concat(),
            "no folder /missing/dir",
        ),
        (coord_z.to_vec(), "--key-file"),
        (
            vec!["coordinator", "--config", cfg, "--workers", "1"],
            "--run-id",
        ),
        (
            vec!["coordinator", "--config", cfg, "--run-id", "t"],
            "--workers",
        ),
        (
            vec![
                "coordinator",
                "--config",
                cfg,
                "--run-id",
                "t",
                "--workers",
                "0",
            ],
            "--workers",
        ),
        (
            vec![
                "coordinator",
                "--config",
                cfg,
                "--run-id",
                "t",
                "--workers",
                "1",
                "--worker-bin",
                "/x",
            ],
            "--worker-bin",
        ),
        (
            vec![
                "refine",
                "--rules",
                rules,
                "--workers",
                "1",
                "--transport",
                "zenoh",
                "--listen",
                "tcp/nothost:abc",
            ],
            "expected a port number",
        ),
    ];
    for (i, (args, names)) in cases.iter().enumerate() {
        let out = dir.path().join(format!("out-{i}"));
        let mut args = args.clone();
        args.extend(["--out", out.to_str().unwrap()]);
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(names), "{args:?}: {err}");
        assert!(!err.contains(".rs:"), "{args:?}: a source path in {err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}

/// `--output` of `export` and `eval` is kept as a hidden alias of `--out`.
#[test]
fn export_and_eval_take_out_and_the_older_output() {
    let dir = tempfile::tempdir().unwrap();
    learn(dir.path(), &["--max-rules", "3"]);
    let rules = dir.path().join("rules.json");
    let rules = rules.to_str().unwrap();
    let (a, b) = (dir.path().join("a.fll"), dir.path().join("b.fll"));
    for (flag, p) in [("--out", &a), ("--output", &b)] {
        let o = run(&[
            "export",
            "--rules",
            rules,
            "--format",
            "fll",
            flag,
            p.to_str().unwrap(),
        ]);
        assert!(
            o.status.success(),
            "{flag}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    assert_eq!(read(&a), read(&b));
    let help = String::from_utf8_lossy(&run(&["export", "--help"]).stdout).to_string();
    assert!(help.contains("--out <PATH>"), "{help}");
}

/// On a stderr that is not a terminal (a pipe, here) a run says how far it
/// is in lines, not a bar: the first at once, `[T s] DONE/ALL examples
/// covered`; `--quiet` says none. (How often they come, at most every 2 s,
/// is `cli::progress`'s unit test, on a clock of its own.)
#[test]
fn a_run_piped_to_a_log_says_its_progress_in_lines_unless_quiet() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small();
    let go = |quiet: bool, out: &str| {
        let out = dir.path().join(out);
        let mut args = vec!["learn", "--config", cfg.to_str().unwrap()];
        args.extend(["--out", out.to_str().unwrap()]);
        if quiet {
            args.push("--quiet");
        }
        let o = run(&args);
        assert!(o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let said = go(false, "a");
    let progress: Vec<&str> = said
        .lines()
        .filter(|l| l.starts_with('[') && l.contains("examples covered"))
        .collect();
    assert!(!progress.is_empty(), "{said}");
    assert!(progress[0].starts_with("[0 s] 0/"), "{said}");
    assert!(
        !said.contains('\r') && !said.contains('\u{1b}'),
        "a bar: {said:?}"
    );
    let quiet = go(true, "b");
    assert!(!quiet.contains("examples covered"), "{quiet}");
}
