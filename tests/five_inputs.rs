//! A five-input configuration (the paper's four and FD, on the small
//! grid) end to end: `learn` gives the same `rules.json` bytes on one
//! thread, on two, and through two worker processes, with either
//! evaluator; the file names its five inputs; `simulate`, `eval` and
//! every export read it.

use std::path::{Path, PathBuf};

mod common;

use common::{BIN, ok, small};

/// tests/data/small.toml with FD (0–3 m by 0.6, a wall ahead checked over
/// the first second) between DQ and orientation, written into `dir`.
fn five_input_config(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(small()).unwrap();
    let fd = "[[variables]]\nname = \"FD\"\nrole = \"input\"\nlower = 0.0\nupper = 3.0\nprecision = 0.6\nunit = \"m\"\n\n[[variables]]\nname = \"orientation\"";
    let five = text
        .replacen("[[variables]]\nname = \"orientation\"", fd, 1)
        .replacen(
            "[forward_model]\n",
            "[forward_model]\nfront_horizon_s = 1.0\n",
            1,
        );
    assert_ne!(
        five, text,
        "small.toml has no orientation variable to insert FD before"
    );
    let path = dir.join("five.toml");
    std::fs::write(&path, five).unwrap();
    path
}

/// `learn` with `extra` flags into `dir/name`: the bytes of its rules.json.
fn learn(config: &Path, dir: &Path, name: &str, extra: &[&str]) -> Vec<u8> {
    let out = dir.join(name);
    let mut args = vec![
        "learn",
        "--quiet",
        "--config",
        config.to_str().unwrap(),
        "--islands",
        "2",
        "--delta",
        "0.5",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    ok(&args);
    std::fs::read(out.join("rules.json")).unwrap()
}

#[test]
fn a_five_input_run_is_the_same_bytes_on_threads_and_workers() {
    let dir = tempfile::tempdir().unwrap();
    let config = five_input_config(dir.path());
    for evaluator in ["grid", "scan"] {
        let one = learn(
            &config,
            dir.path(),
            &format!("{evaluator}-1"),
            &["--evaluator", evaluator, "--threads", "1"],
        );
        let two = learn(
            &config,
            dir.path(),
            &format!("{evaluator}-2"),
            &["--evaluator", evaluator, "--threads", "2"],
        );
        assert!(one == two, "{evaluator}: 1 and 2 threads differ");
        #[cfg(feature = "iceoryx2")]
        {
            let worker = common::worker_bin();
            let id = format!("test-five-{evaluator}-{}", std::process::id());
            let workers = learn(
                &config,
                dir.path(),
                &format!("{evaluator}-w"),
                &[
                    "--evaluator",
                    evaluator,
                    "--workers",
                    "2",
                    "--run-id",
                    &id,
                    "--worker-bin",
                    worker.to_str().unwrap(),
                ],
            );
            assert!(
                one == workers,
                "{evaluator}: in-process and 2 workers differ"
            );
        }
    }
    // The evaluators agree too (the same rules; the file says which ran).
    let rules = |name: &str| -> serde_json::Value {
        let text = std::fs::read_to_string(dir.path().join(name).join("rules.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()["rules"].clone()
    };
    assert_eq!(rules("grid-1"), rules("scan-1"));
    // The file names its five inputs, FD among them.
    let file: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("grid-1/rules.json")).unwrap())
            .unwrap();
    let names: Vec<&str> = file["variables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "RD",
            "DQ",
            "FD",
            "orientation",
            "LV",
            "linear_acceleration",
            "angular_velocity"
        ]
    );
}

#[test]
fn a_five_input_rule_base_drives_evaluates_and_exports() {
    let dir = tempfile::tempdir().unwrap();
    let config = five_input_config(dir.path());
    learn(&config, dir.path(), "learn", &[]);
    let rules = dir.path().join("learn/rules.json");
    let rules = rules.to_str().unwrap();
    let sim = dir.path().join("sim");
    ok(&[
        "simulate",
        "--quiet",
        "--rules",
        rules,
        "--suite",
        "validation:1",
        "--runs",
        "1",
        "--out",
        sim.to_str().unwrap(),
    ]);
    let metrics: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sim.join("metrics.json")).unwrap()).unwrap();
    assert!(
        metrics["runs"][0]["steps"].as_u64().unwrap() > 10,
        "{metrics}"
    );
    // eval reads rows by the names of the five inputs, in any order.
    let csv = dir.path().join("in.csv");
    std::fs::write(
        &csv,
        "FD,RD,DQ,orientation,LV\n0.3,0.5,2.7,0,0.5\n3.0,0.5,2.7,0,0.5\n",
    )
    .unwrap();
    let out = ok(&["eval", "--rules", rules, "--input", csv.to_str().unwrap()]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 3, "{text}");
    // Four values for five inputs: refused, naming what was expected.
    std::fs::write(&csv, "0.5,2.7,0,0.5\n").unwrap();
    let o = std::process::Command::new(BIN)
        .args(["eval", "--rules", rules, "--input", csv.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("RD,DQ,FD,orientation,LV"));
    for (format, needle) in [
        ("fll", "InputVariable: FD"),
        ("fcl", "FD : REAL"),
        ("text", "FD (m"),
    ] {
        let out = ok(&["export", "--rules", rules, "--format", format]);
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(text.contains(needle), "{format}: no `{needle}`");
    }
}
