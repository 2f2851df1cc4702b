//! End-to-end tests of `fuzzy-irl simulate` through the binary.

mod common;

use common::{json, ok, run, small_rules};

const ROOM: &str = r#"
name = "room"
max_time_s = 40.0
[start]
x_m = 2.0
y_m = 0.8
heading_deg = 0.0
[[wall]]
points_m = [[0.0, 0.0], [7.0, 0.0], [7.0, 4.0], [0.0, 4.0]]
closed = true
"#;

#[test]
fn simulate_writes_metrics_and_a_path_picture_deterministically() {
    let dir = tempfile::tempdir().unwrap();
    let room = dir.path().join("room.toml");
    std::fs::write(&room, ROOM).unwrap();
    let rules = small_rules(dir.path());
    let out = |name: &str| dir.path().join(name);
    for name in ["s1", "s2"] {
        ok(&[
            "simulate",
            "--quiet",
            "--rules",
            rules.to_str().unwrap(),
            "--env",
            room.to_str().unwrap(),
            "--runs",
            "3",
            "--seed",
            "7",
            "--out",
            out(name).to_str().unwrap(),
        ]);
    }
    let m = json(&out("s1").join("metrics.json"));
    assert_eq!(m["controller"], "fuzzy");
    assert_eq!(m["runs_per_env"], 3);
    let runs = m["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    for r in runs {
        for field in [
            "env",
            "run",
            "completed",
            "collisions",
            "time_s",
            "avg_rd_cm",
            "avg_velocity_cm_s",
            "avg_velocity_change_cm_s",
            "steps",
            "no_rule_steps",
        ] {
            assert!(r.get(field).is_some(), "run lacks {field}: {r}");
        }
        assert_eq!(r["env"], "room");
        let steps = r["steps"].as_f64().unwrap();
        assert!((r["time_s"].as_f64().unwrap() - steps * 0.25).abs() < 1e-9);
        assert!(r["avg_velocity_cm_s"].as_f64().unwrap() <= 61.0 + 1e-9);
        // The room has a route: each run says how much of it it passed,
        // and a completed run passed at least the lap share.
        let share = r["route_share"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&share), "{r}");
        if r["completed"].as_bool().unwrap() {
            assert!(share >= fuzzy_irl::sim::route::LAP_SHARE, "{r}");
        }
    }
    let env = &m["environments"][0];
    assert_eq!(env["env"], "room");
    assert_eq!(env["runs"], 3);
    assert!(env["time_s"]["mean"].is_number() && env["time_s"]["std"].is_number());
    // Different noise seeds per run: the runs are not all the same.
    let rds: Vec<f64> = runs
        .iter()
        .map(|r| r["avg_rd_cm"].as_f64().unwrap())
        .collect();
    assert!(rds.windows(2).any(|w| w[0] != w[1]), "{rds:?}");
    // Same seed, same bytes.
    assert_eq!(
        std::fs::read(out("s1").join("metrics.json")).unwrap(),
        std::fs::read(out("s2").join("metrics.json")).unwrap()
    );
    let svg = std::fs::read_to_string(out("s1").join("room.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("<circle") && svg.contains("<line"));
    assert!(
        svg.contains(r#"stroke="orange""#),
        "the route's checkpoints are drawn"
    );
}

#[test]
fn baseline_runs_on_the_shipped_environments_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    ok(&[
        "simulate",
        "--quiet",
        "--baseline",
        "--runs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let m = json(&out.join("metrics.json"));
    assert_eq!(m["controller"], "baseline");
    let names: Vec<&str> = m["environments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["env"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["a", "b", "c"]);
    for n in names {
        assert!(out.join(format!("{n}.svg")).exists());
    }
}

#[test]
fn bad_environments_and_rules_exit_2_naming_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cases = [
        (
            "one_point.toml",
            ROOM.replace(
                "[[0.0, 0.0], [7.0, 0.0], [7.0, 4.0], [0.0, 4.0]]",
                "[[0.0, 0.0]]",
            ),
            "wall[0].points_m",
        ),
        (
            "three_coordinates.toml",
            ROOM.replace("[[0.0, 0.0], [7.0, 0.0]", "[[0.0, 0.0, 5.0], [7.0, 0.0]"),
            "expected a point [x, y], got 3 coordinates",
        ),
        (
            "zero.toml",
            ROOM.replace("[7.0, 0.0], [7.0, 4.0]", "[7.0, 0.0], [7.0, 0.0]"),
            "zero-length",
        ),
        (
            "inside.toml",
            ROOM.replace("y_m = 0.8", "y_m = 0.1"),
            "start",
        ),
        (
            "unknown.toml",
            ROOM.replace("closed = true", "closed = true\nfriction = 0.3"),
            "friction",
        ),
        (
            "missing.toml",
            ROOM.replace("max_time_s = 40.0\n", ""),
            "max_time_s",
        ),
        (
            "time.toml",
            ROOM.replace("max_time_s = 40.0", "max_time_s = 0.0"),
            "max_time_s",
        ),
    ];
    for (name, body, needle) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, body).unwrap();
        let o = run(&[
            "simulate",
            "--baseline",
            "--env",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(name) && err.contains(needle), "{name}: {err}");
        assert!(!out.exists());
    }
    let bad_rules = dir.path().join("rules.json");
    std::fs::write(&bad_rules, "{\"format\": \"something else\"}").unwrap();
    let o = run(&[
        "simulate",
        "--rules",
        bad_rules.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("rules.json"));
    let o = run(&["simulate", "--out", out.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "--rules is required without --baseline"
    );
    let o = run(&[
        "simulate",
        "--baseline",
        "--runs",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
}

/// `--perception`: `standard` is the default, to the byte; each other
/// reading is said in `metrics.json` and changes the runs of the shipped
/// example rule base on the evaluation suite (the refined controller
/// holds itself where the fallback's tie-break decides its orientation).
#[test]
fn perception_variants_are_named_in_the_metrics_and_change_the_runs() {
    let dir = tempfile::tempdir().unwrap();
    let rules =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/refined-rules.json");
    let sim = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec![
            "simulate",
            "--quiet",
            "--rules",
            rules.to_str().unwrap(),
            "--suite",
            "evaluation:4",
            "--runs",
            "2",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        ok(&args);
        std::fs::read_to_string(out.join("metrics.json")).unwrap()
    };
    let plain = sim("plain", &[]);
    assert_eq!(sim("standard", &["--perception", "standard"]), plain);
    assert!(!plain.contains("\"perception\""));
    for v in ["ties-by-index", "cone-from-centre", "axis-points"] {
        let m = sim(v, &["--perception", v]);
        let j: serde_json::Value = serde_json::from_str(&m).unwrap();
        assert_eq!(j["perception"], v);
        assert_ne!(
            j["runs"],
            json(&dir.path().join("plain/metrics.json"))["runs"],
            "{v}"
        );
    }
}
