//! End-to-end tests of `fuzzy-irl refine` through the binary, on a rule
//! base learned from the small test configuration.

mod common;

use std::path::Path;

use common::{json, ok, run, small_rules};

/// The arguments of a quick refinement: 2 islands of 4, `generations`
/// generations, 1 run per map, at most 20 rules.
fn refine_args(rules: &Path, out: &Path, generations: u32, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "refine",
        "--quiet",
        "--rules",
        rules.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--generations",
        &generations.to_string(),
        "--population",
        "4",
        "--runs",
        "1",
        "--max-rules",
        "20",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

/// A quick refinement of 3 generations.
fn refine(rules: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let args = refine_args(rules, out, 3, extra);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// refine.json without what depends on the machine (time, threads).
fn report_without_timing(p: &Path) -> serde_json::Value {
    let mut r = json(p);
    let o = r.as_object_mut().unwrap();
    o.remove("wall_s");
    o.remove("threads");
    o.remove("coordinator_threads");
    for pass in o["passes"].as_array_mut().unwrap() {
        pass.as_object_mut().unwrap().remove("wall_s");
    }
    r
}

#[test]
fn refine_is_byte_identical_across_threads_and_a_resume() {
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let (one, two, resumed) = (
        dir.path().join("t1"),
        dir.path().join("t2"),
        dir.path().join("r"),
    );
    refine(&rules, &one, &["--threads", "1"]);
    refine(&rules, &two, &["--threads", "2"]);
    let bytes = |d: &Path| std::fs::read(d.join("rules.json")).unwrap();
    let same_as_one = |d: &Path| {
        assert_eq!(bytes(&one), bytes(d));
        assert_eq!(
            report_without_timing(&one.join("refine.json")),
            report_without_timing(&d.join("refine.json"))
        );
    };
    same_as_one(&two);
    // Stopped after one generation (as a kill between checkpoints would),
    // then resumed: the same bytes.
    refine(&rules, &resumed, &["--stop-after", "1"]);
    assert!(resumed.join("checkpoint.bin").is_file() && !resumed.join("rules.json").exists());
    ok(&["refine", "--quiet", "--resume", resumed.to_str().unwrap()]);
    same_as_one(&resumed);
    // Stopped in the second pass (3 generations each), then resumed.
    let second = dir.path().join("r2");
    refine(&rules, &second, &["--stop-after", "5"]);
    assert!(second.join("pass-1/rules.json").is_file() && !second.join("rules.json").exists());
    ok(&["refine", "--quiet", "--resume", second.to_str().unwrap()]);
    same_as_one(&second);
    assert_eq!(bytes(&one.join("pass-1")), bytes(&second.join("pass-1")));
}

#[test]
fn rules_json_holds_exactly_the_selected_rules_and_never_completes_less() {
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let out = dir.path().join("r");
    refine(&rules, &out, &["--tune-outputs", "0"]);
    check_selection(&rules, &out, 0);
    // With output tuning (the default, 2 steps) the crisp values move at
    // most 2 grid steps.
    let tuned = dir.path().join("tuned");
    refine(&rules, &tuned, &[]);
    check_selection(&rules, &tuned, 2);
}

/// A refined rule base refined again starts from it as it drives: the
/// second refinement's input objectives are the first one's chosen ones
/// (same suite, same noise seeds), and it never completes fewer. Two
/// passes in one go are the same as refining twice.
#[test]
fn refining_a_refined_rule_base_starts_from_it_as_it_drives() {
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let (first, second) = (dir.path().join("first"), dir.path().join("second"));
    refine(&rules, &first, &["--passes", "1"]);
    refine(&first.join("rules.json"), &second, &["--passes", "1"]);
    let both = dir.path().join("both");
    refine(&rules, &both, &["--passes", "2"]);
    let bytes = |d: &Path| std::fs::read(d.join("rules.json")).unwrap();
    let two = json(&both.join("refine.json"));
    if two["passes"].as_array().unwrap().len() == 2 {
        assert_eq!(bytes(&both), bytes(&second));
        assert_eq!(bytes(&both.join("pass-1")), bytes(&first));
        // `kept` names the first input's rules: the passes' kept, composed.
        let kept = |r: &serde_json::Value| -> Vec<u64> {
            r["kept"]
                .as_array()
                .unwrap()
                .iter()
                .map(|k| k.as_u64().unwrap())
                .collect()
        };
        let (k1, k2) = (
            kept(&json(&first.join("refine.json"))),
            kept(&json(&second.join("refine.json"))),
        );
        let composed: Vec<u64> = k2.iter().map(|&i| k1[i as usize]).collect();
        assert_eq!(kept(&two), composed);
        assert_eq!(two["input"], json(&first.join("refine.json"))["input"]);
    } else {
        // The first pass kept its input: a second would only repeat it.
        assert_eq!(two["kept_input"], true);
        assert_eq!(bytes(&both), bytes(&first));
    }
    let (a, b) = (
        json(&first.join("refine.json")),
        json(&second.join("refine.json")),
    );
    let drove = if a["kept_input"] == true {
        &a["input"]
    } else {
        &a["chosen"]
    };
    assert_eq!(&b["input"], drove);
    assert!(b["chosen"]["completed"].as_u64() >= drove["completed"].as_u64());
}

fn check_selection(rules: &Path, out: &Path, shift: u8) {
    let input = json(rules);
    let refined = json(&out.join("rules.json"));
    let report = json(&out.join("refine.json"));
    let chosen = &report["chosen"];
    assert!(chosen["completed"].as_u64() >= report["input"]["completed"].as_u64());
    // Each pass may move an output `shift` steps.
    let passes = report["passes"].as_array().unwrap().len() as f64;
    assert!(passes >= 1.0);
    let kept: Vec<usize> = report["kept"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_u64().unwrap() as usize)
        .collect();
    let out_rules = refined["rules"].as_array().unwrap();
    assert_eq!(out_rules.len(), kept.len());
    assert_eq!(chosen["rules"].as_u64().unwrap() as usize, kept.len());
    if report["kept_input"] == false {
        assert!(kept.len() <= 20);
    }
    let precision: Vec<f64> = input["variables"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["role"] == "output")
        .map(|v| v["precision"].as_f64().unwrap())
        .collect();
    for (r, &k) in out_rules.iter().zip(&kept) {
        let i = &input["rules"][k];
        for f in ["ff", "asf"] {
            assert_eq!(r[f], i[f], "rule {k}: {f}");
        }
        for (q, (o, p)) in r["outputs"]
            .as_array()
            .unwrap()
            .iter()
            .zip(&precision)
            .enumerate()
        {
            let (x, y) = (
                o["value"].as_f64().unwrap(),
                i["outputs"][q]["value"].as_f64().unwrap(),
            );
            assert!(
                (x - y).abs() <= passes * f64::from(shift) * p + 1e-9,
                "rule {k}: output {q} moved {x} -> {y}"
            );
        }
        if shift == 0 {
            assert_eq!(r["outputs"], i["outputs"]);
            assert_eq!(r["genes"], i["genes"]);
        }
        for (t, u) in r["inputs"]
            .as_array()
            .unwrap()
            .iter()
            .zip(i["inputs"].as_array().unwrap())
        {
            assert_eq!(
                (&t["b"], &t["c"]),
                (&u["b"], &u["c"]),
                "rule {k}: the core moved"
            );
            assert!(t["a"].as_f64() <= u["a"].as_f64() && t["d"].as_f64() >= u["d"].as_f64());
        }
    }
    // The refined rules drive and export like learned ones.
    let sim = out.join("sim");
    ok(&[
        "simulate",
        "--quiet",
        "--rules",
        out.join("rules.json").to_str().unwrap(),
        "--runs",
        "1",
        "--out",
        sim.to_str().unwrap(),
    ]);
    let o = ok(&[
        "export",
        "--rules",
        out.join("rules.json").to_str().unwrap(),
        "--format",
        "fll",
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("RuleBlock"));
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let out = dir.path().join("out");
    let (r, o) = (rules.to_str().unwrap(), out.to_str().unwrap());
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let unsolvable = dir.path().join("unsolvable");
    std::fs::create_dir(&unsolvable).unwrap();
    std::fs::write(
        unsolvable.join("narrow.toml"),
        "name = \"narrow\"\nmax_time_s = 100.0\n[start]\nx_m = 1.0\ny_m = 0.35\nheading_deg = 0.0\n\
         [[wall]]\npoints_m = [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0]]\nclosed = true\n\
         [[wall]]\npoints_m = [[0.7, 0.7], [9.3, 0.7], [9.3, 7.3], [0.7, 7.3]]\nclosed = true\n",
    )
    .unwrap();
    let not_rules = dir.path().join("not_rules.json");
    std::fs::write(&not_rules, "{\"format\": \"something else\"}").unwrap();
    let mut toy = json(&rules);
    toy["variables"][0]["name"] = "X".into();
    for rule in toy["rules"].as_array_mut().unwrap() {
        rule["inputs"][0]["variable"] = "X".into();
    }
    let other_problem = dir.path().join("other.json");
    std::fs::write(&other_problem, serde_json::to_vec(&toy).unwrap()).unwrap();
    // A foot off the grid's steps (half a step further out).
    let mut odd = json(&rules);
    let precision = odd["variables"][1]["precision"].as_f64().unwrap();
    let a = odd["rules"][0]["inputs"][1]["a"].as_f64().unwrap();
    odd["rules"][0]["inputs"][1]["a"] = (a - 0.5 * precision).into();
    let odd_feet = dir.path().join("odd_feet.json");
    std::fs::write(&odd_feet, serde_json::to_vec(&odd).unwrap()).unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--rules", odd_feet.to_str().unwrap()],
            "rules[0].inputs[1]: expected shoulders",
        ),
        (vec!["--rules", r, "--max-rules", "0"], "--max-rules"),
        (vec!["--rules", r, "--population", "1"], "--population"),
        (vec!["--rules", r, "--islands", "0"], "--islands"),
        (vec!["--rules", r, "--passes", "0"], "--passes"),
        (
            vec!["--rules", r, "--suite", empty.to_str().unwrap()],
            "no .toml file",
        ),
        (
            vec!["--rules", r, "--suite", unsolvable.to_str().unwrap()],
            "not solvable",
        ),
        (vec!["--rules", r, "--suite", "holdout"], "holdout"),
        (
            vec!["--rules", not_rules.to_str().unwrap()],
            "not_rules.json",
        ),
        (
            vec!["--rules", other_problem.to_str().unwrap()],
            "wall-following variables",
        ),
        (
            vec!["--resume", dir.path().to_str().unwrap()],
            "checkpoint.bin",
        ),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["refine", "--quiet"];
        if !extra.contains(&"--resume") {
            args.extend(["--out", o]);
        }
        args.extend(extra.iter().copied());
        let res = run(&args);
        let err = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        if needle.starts_with("rules[0]") {
            assert_eq!(err.matches(needle).count(), 1, "said twice: {err}");
        }
        assert!(!out.exists(), "{args:?} wrote something");
    }
}

#[test]
fn a_refinement_killed_mid_run_resumes_to_the_same_bytes() {
    use fuzzy_irl::refine::RefineCheckpoint;
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let (whole, killed) = (dir.path().join("whole"), dir.path().join("killed"));
    let with_out = |out: &Path| refine_args(&rules, out, 8, &[]);
    ok(&with_out(&whole)
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    let mut child = std::process::Command::new(common::BIN)
        .args(with_out(&killed))
        .spawn()
        .unwrap();
    // Wait (polling the checkpoint, not the clock) until two generations
    // are done, then kill the process by PID with SIGKILL.
    let checkpoint = killed.join("checkpoint.bin");
    let mut killed_mid_run = false;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success());
            break;
        }
        if RefineCheckpoint::load(&checkpoint).is_ok_and(|c| c.state.generation >= 2) {
            child.kill().unwrap();
            child.wait().unwrap();
            killed_mid_run = true;
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    // A generation takes far longer than a poll, so the kill lands mid-run.
    assert!(
        killed_mid_run,
        "the refinement ended before it could be killed"
    );
    let c = RefineCheckpoint::load(&checkpoint).unwrap();
    assert!(
        c.state.generation < 8,
        "the kill came after the last generation"
    );
    assert!(!killed.join("rules.json").exists());
    ok(&["refine", "--quiet", "--resume", killed.to_str().unwrap()]);
    let bytes = |d: &Path| std::fs::read(d.join("rules.json")).unwrap();
    assert_eq!(bytes(&whole), bytes(&killed));
    assert_eq!(
        report_without_timing(&whole.join("refine.json")),
        report_without_timing(&killed.join("refine.json"))
    );
}

/// A checkpoint whose pass bookkeeping does not fit its input (a lineage
/// of the wrong length, a pass beyond the passes) is refused with exit 2,
/// never resumed.
#[test]
fn a_checkpoint_whose_passes_do_not_fit_is_refused() {
    use fuzzy_irl::refine::RefineCheckpoint;
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let out = dir.path().join("r");
    refine(&rules, &out, &["--stop-after", "1"]);
    let path = out.join("checkpoint.bin");
    let good = RefineCheckpoint::load(&path).unwrap();
    let mut short = good.clone();
    short.passes.lineage.pop();
    let mut beyond = good.clone();
    beyond.passes.pass = beyond.passes.passes + 1;
    for (bad, needle) in [(short, "passes.lineage"), (beyond, "pass 3 of 2")] {
        bad.save(&path).unwrap();
        let o = run(&["refine", "--quiet", "--resume", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "{err}");
        assert!(!out.join("rules.json").exists());
    }
}
