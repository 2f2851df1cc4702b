//! End-to-end tests of the refine stage's search through the binary:
//! racing, restarts, and the Pareto search's front and pick.

mod common;

use std::path::Path;

use common::refine::{completed_on, refine, report_without_timing};
use common::{array_at, at, f64_at, json, ok, small_rules, u64_at};

/// Racing stops children that cannot win: under `pareto` it drives fewer
/// runs and leaves the search's result and front as they are without it,
/// bit for bit; under `ranked` (the default) it drives fewer runs than
/// its rule bases have, and with it off every rule base is driven whole.
/// From the shipped refined controller, whose populations hold rule bases
/// that complete every run beside children that fail many.
#[test]
fn racing_drives_fewer_runs_and_changes_no_pareto_result() {
    let dir = tempfile::tempdir().unwrap();
    let rules = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/refined-rules.json");
    let out = |name: &str| dir.path().join(name);
    let quick = |name: &str, extra: &[&str]| {
        let (r, o) = (rules.to_str().unwrap(), out(name));
        let base = [
            "refine",
            "--quiet",
            "--rules",
            r,
            "--passes",
            "1",
            "--population",
            "4",
            "--generations",
            "4",
            "--runs",
            "1",
            "--out",
            o.to_str().unwrap(),
        ];
        ok(&[&base[..], extra].concat());
        json(&out(name).join("refine.json"))
    };
    let pareto = ["--selection", "pareto"];
    let on = quick("p-on", &pareto);
    let off = quick("p-off", &[&pareto[..], &["--racing", "off"]].concat());
    let bytes = |d: &str| std::fs::read(out(d).join("rules.json")).unwrap();
    assert_eq!(bytes("p-on"), bytes("p-off"));
    assert_eq!(at(&on, "front"), at(&off, "front"));
    assert_eq!(at(&on, "generations"), at(&off, "generations"));
    let whole = |r: &serde_json::Value| u64_at(r, "evaluations") * u64_at(r, "input.runs");
    assert_eq!(u64_at(&off, "runs_driven"), whole(&off));
    assert!(
        u64_at(&on, "runs_driven") < whole(&on),
        "racing stopped no child: {on}"
    );
    let on = quick("r-on", &[]);
    let off = quick("r-off", &["--racing", "off"]);
    assert_eq!(at(&on, "settings.racing"), "on");
    assert_eq!(u64_at(&off, "runs_driven"), whole(&off));
    assert!(u64_at(&on, "runs_driven") < whole(&on), "{on}");
}

/// `--restarts 2`: restart 0 is the search without restarts (its draws,
/// its runs), restart 1 another, and the pass writes the better of the
/// two by the ranked order; the same bytes on 1 and 2 threads.
#[test]
fn restarts_are_independent_searches_and_the_best_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let out = |name: &str| dir.path().join(name);
    let one_pass = ["--passes", "1"];
    refine(&rules, &out("one"), &one_pass);
    let two = [&one_pass[..], &["--restarts", "2"]].concat();
    refine(
        &rules,
        &out("t1"),
        &[&two[..], &["--threads", "1"]].concat(),
    );
    refine(
        &rules,
        &out("t2"),
        &[&two[..], &["--threads", "2"]].concat(),
    );
    let bytes = |d: &str| std::fs::read(out(d).join("rules.json")).unwrap();
    assert_eq!(bytes("t1"), bytes("t2"));
    let (one, r) = (
        json(&out("one").join("refine.json")),
        json(&out("t1").join("refine.json")),
    );
    assert_eq!(
        report_without_timing(&out("t1").join("refine.json")),
        report_without_timing(&out("t2").join("refine.json"))
    );
    let bests = array_at(&r, "passes")[0]["restarts"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(bests.len(), 2, "{r}");
    assert_eq!(
        array_at(&one, "passes")[0]["restarts"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
    assert_eq!(
        bests[0],
        *at(&one, "chosen"),
        "restart 0 is the search alone"
    );
    assert_eq!(u64_at(&r, "settings.restarts"), 2);
    // The better of the two: completed runs first, then collisions, then cost.
    let key = |o: &serde_json::Value| {
        (
            std::cmp::Reverse(u64_at(o, "completed")),
            u64_at(o, "collisions"),
            f64_at(o, "cost"),
        )
    };
    let best = bests
        .iter()
        .min_by(|a, b| key(a).partial_cmp(&key(b)).unwrap())
        .unwrap();
    if !r["kept_input"].as_bool().unwrap() {
        assert_eq!(at(&r, "chosen"), best, "{r}");
    }
    assert!(u64_at(&r, "evaluations") > u64_at(&one, "evaluations"));
}

/// What the front of `--selection pareto` compares (docs/method.md), from
/// a point of refine.json's front: its failed runs (the constraint), then
/// collisions, the RD error, velocity and velocity change against their
/// goals, and rules.
fn pareto_point(p: &serde_json::Value, scales: &serde_json::Value) -> (f64, [f64; 5]) {
    let violation = (u64_at(p, "runs") - u64_at(p, "completed")) as f64;
    let goal = |k: &str| f64_at(scales, k);
    let unknown = u64_at(p, "completed") == 0;
    let or_unknown = |x: f64| if unknown { 1e9 } else { x };
    (
        violation,
        [
            u64_at(p, "collisions") as f64,
            or_unknown((f64_at(p, "rd_error_cm") - goal("rd_error_goal_cm")).max(0.0)),
            or_unknown((goal("velocity_goal_cm_s") - f64_at(p, "velocity_cm_s")).max(0.0)),
            or_unknown(
                (f64_at(p, "velocity_change_cm_s") - goal("velocity_change_goal_cm_s")).max(0.0),
            ),
            u64_at(p, "rules") as f64,
        ],
    )
}

/// `--selection pareto`: the same bytes on 1 and 2 threads; the front is
/// non-dominated (recomputed here from refine.json), every point
/// completes at least the input's runs and was driven on the validation
/// suite, and rules.json is the one point picked, the best there, which
/// `simulate` on the validation suite confirms.
#[test]
fn a_pareto_refinement_picks_the_fronts_best_on_validation() {
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let (one, two) = (dir.path().join("t1"), dir.path().join("t2"));
    let flags = ["--selection", "pareto", "--passes", "1"];
    refine(&rules, &one, &[&flags[..], &["--threads", "1"]].concat());
    refine(&rules, &two, &[&flags[..], &["--threads", "2"]].concat());
    let bytes = |d: &Path| std::fs::read(d.join("rules.json")).unwrap();
    assert_eq!(bytes(&one), bytes(&two));
    assert_eq!(
        report_without_timing(&one.join("refine.json")),
        report_without_timing(&two.join("refine.json"))
    );
    let r = json(&one.join("refine.json"));
    assert_eq!(at(&r, "picked_on"), "validation");
    assert_eq!(at(&r, "settings.selection"), "pareto");
    assert_eq!(at(&r, "kept_input"), false, "{r}");
    let front = array_at(&r, "front");
    assert!(!front.is_empty(), "{r}");
    let scales = at(&r, "settings.scales");
    let points: Vec<(f64, [f64; 5])> = front.iter().map(|p| pareto_point(p, scales)).collect();
    let dominates = |a: &(f64, [f64; 5]), b: &(f64, [f64; 5])| {
        a.0 < b.0
            || (a.0 == b.0
                && a.1.iter().zip(&b.1).all(|(x, y)| x <= y)
                && a.1.iter().zip(&b.1).any(|(x, y)| x < y))
    };
    for (i, a) in points.iter().enumerate() {
        for (j, b) in points.iter().enumerate() {
            assert!(!dominates(b, a), "front point {j} dominates {i}: {r}");
        }
    }
    let input_completed = u64_at(&r, "input.completed");
    for p in front {
        assert!(u64_at(p, "completed") >= input_completed, "{p}");
        assert!(u64_at(p, "validation.runs") > 0, "{p}");
    }
    let picked: Vec<&serde_json::Value> = front.iter().filter(|p| p["picked"] == true).collect();
    assert_eq!(picked.len(), 1, "{r}");
    let v = at(picked[0], "validation");
    assert_eq!(at(&r, "chosen_picked_on"), v);
    assert_eq!(at(&r, "chosen.completed"), at(picked[0], "completed"));
    // The best on validation: completed runs first, then collisions.
    let key = |p: &serde_json::Value| {
        (
            std::cmp::Reverse(u64_at(p, "validation.completed")),
            u64_at(p, "validation.collisions"),
        )
    };
    assert!(front.iter().all(|p| key(p) >= key(picked[0])), "{r}");
    // And simulate drives the same runs there: it completes every one the
    // pick did (and may complete one the search stopped as stalled after
    // `settings.stall_s`, which simulate drives to its end).
    let (completed, runs) = completed_on(
        &one.join("rules.json"),
        "validation",
        &r,
        &dir.path().join("sim"),
    );
    assert_eq!(runs, u64_at(v, "runs"));
    assert!(completed >= u64_at(v, "completed"), "{completed} < {v}");
}
