//! End-to-end tests of `fuzzy-irl refine` through the binary, on a rule
//! base learned from the small test configuration.

mod common;

use std::path::Path;

use common::refine::{completed_on, refine, refine_args, report_without_timing};
use common::{array_at, at, f64_at, json, ok, run, small_rules, u64_at, u64s_at};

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
/// passes in one go are the same as refining twice, `kept` composed. The
/// configuration is fixed so that the first pass cannot keep its input:
/// the small configuration's rule base completes none of the training
/// runs (asserted), so any refined one completes as many.
#[test]
fn two_passes_are_two_refinements_with_kept_composed() {
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let (first, second) = (dir.path().join("first"), dir.path().join("second"));
    refine(&rules, &first, &["--passes", "1"]);
    let a = json(&first.join("refine.json"));
    assert_eq!(u64_at(&a, "input.completed"), 0, "{a}");
    assert_eq!(at(&a, "kept_input"), false);
    refine(&first.join("rules.json"), &second, &["--passes", "1"]);
    let both = dir.path().join("both");
    refine(&rules, &both, &["--passes", "2"]);
    let bytes = |d: &Path| std::fs::read(d.join("rules.json")).unwrap();
    let two = json(&both.join("refine.json"));
    assert_eq!(array_at(&two, "passes").len(), 2, "{two}");
    assert_eq!(bytes(&both), bytes(&second));
    assert_eq!(bytes(&both.join("pass-1")), bytes(&first));
    // `kept` names the first input's rules: the passes' kept, composed.
    let kept = |r: &serde_json::Value| u64s_at(r, "kept");
    let b = json(&second.join("refine.json"));
    let (k1, k2) = (kept(&a), kept(&b));
    let composed: Vec<u64> = k2.iter().map(|&i| k1[i as usize]).collect();
    assert_eq!(kept(&two), composed);
    assert_eq!(at(&two, "input"), at(&a, "input"));
    // The second refinement starts from the first's result as it drives.
    assert_eq!(at(&b, "input"), at(&a, "chosen"));
    assert!(u64_at(&b, "chosen.completed") >= u64_at(&a, "chosen.completed"));
}

/// A pass that keeps its input ends the passes, and rules.json is the
/// input byte for byte. Fixed to take that branch: the input is a refined
/// rule base that completes runs (asserted), and the search may keep one
/// rule (`--max-rules 1`), which completes none.
#[test]
fn a_pass_that_keeps_its_input_ends_the_passes() {
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let first = dir.path().join("first");
    refine(&rules, &first, &["--passes", "1"]);
    let a = json(&first.join("refine.json"));
    assert!(u64_at(&a, "chosen.completed") > 0, "{a}");
    let kept = dir.path().join("kept");
    let mut args = refine_args(&first.join("rules.json"), &kept, 3, &["--passes", "2"]);
    let at_max = args.iter().position(|a| a == "--max-rules").unwrap() + 1;
    args[at_max] = "1".into();
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let r = json(&kept.join("refine.json"));
    assert_eq!(at(&r, "kept_input"), true, "{r}");
    assert_eq!(array_at(&r, "passes").len(), 1, "{r}");
    assert!(!kept.join("pass-1").exists());
    assert_eq!(at(&r, "chosen"), at(&r, "input"));
    assert_eq!(at(&r, "input"), at(&a, "chosen"));
    let n = array_at(&json(&first.join("rules.json")), "rules").len() as u64;
    let all: Vec<u64> = (0..n).collect();
    assert_eq!(at(&r, "kept"), &serde_json::json!(all));
    assert_eq!(
        std::fs::read(kept.join("rules.json")).unwrap(),
        std::fs::read(first.join("rules.json")).unwrap()
    );
}

/// Runs completed by `rules` driven by `simulate` on the runs of the
/// search that `report` (a refine.json) describes: its suite, runs per
/// map and noise seed.
fn completed_by_simulate(rules: &Path, report: &serde_json::Value, out: &Path) -> u64 {
    let suite = at(report, "suite").as_str().expect("a suite name");
    let (completed, runs) = completed_on(rules, suite, report, out);
    assert_eq!(runs, u64_at(report, "input.runs"));
    completed
}

fn check_selection(rules: &Path, out: &Path, shift: u8) {
    let input = json(rules);
    let refined = json(&out.join("rules.json"));
    let report = json(&out.join("refine.json"));
    // Never fewer completed runs: by refine.json's own count, and by an
    // independent `simulate` of the input and of the result on the
    // search's runs, which must agree with it.
    let (was, now) = (
        u64_at(&report, "input.completed"),
        u64_at(&report, "chosen.completed"),
    );
    assert!(now >= was, "{report}");
    assert_eq!(
        completed_by_simulate(rules, &report, &out.join("sim-input")),
        was
    );
    assert_eq!(
        completed_by_simulate(&out.join("rules.json"), &report, &out.join("sim-output")),
        now
    );
    // Each pass may move an output `shift` steps.
    let passes = array_at(&report, "passes").len() as f64;
    assert!(passes >= 1.0);
    let kept: Vec<usize> = u64s_at(&report, "kept")
        .into_iter()
        .map(|k| k as usize)
        .collect();
    let out_rules = array_at(&refined, "rules");
    assert_eq!(out_rules.len(), kept.len());
    assert_eq!(u64_at(&report, "chosen.rules") as usize, kept.len());
    if at(&report, "kept_input") == false {
        assert!(kept.len() <= 20);
    }
    let variables = array_at(&input, "variables");
    let precision: Vec<f64> = (0..variables.len())
        .filter(|&v| at(&variables[v], "role") == "output")
        .map(|v| f64_at(&variables[v], "precision"))
        .collect();
    assert!(!precision.is_empty());
    for (r, &k) in out_rules.iter().zip(&kept) {
        let i = at(&input, &format!("rules.{k}"));
        for f in ["ff", "asf"] {
            assert_eq!(at(r, f), at(i, f), "rule {k}: {f}");
        }
        assert_eq!(array_at(r, "outputs").len(), precision.len());
        for (q, p) in precision.iter().enumerate() {
            let (x, y) = (
                f64_at(r, &format!("outputs.{q}.value")),
                f64_at(i, &format!("outputs.{q}.value")),
            );
            assert!(
                (x - y).abs() <= passes * f64::from(shift) * p + 1e-9,
                "rule {k}: output {q} moved {x} -> {y}"
            );
        }
        if shift == 0 {
            assert_eq!(at(r, "outputs"), at(i, "outputs"));
            assert_eq!(at(r, "genes"), at(i, "genes"));
        }
        let inputs = array_at(r, "inputs").len();
        assert_eq!(inputs, array_at(i, "inputs").len());
        assert!(inputs > 0);
        for v in 0..inputs {
            let (t, u) = (at(r, &format!("inputs.{v}")), at(i, &format!("inputs.{v}")));
            assert_eq!(
                (f64_at(t, "b"), f64_at(t, "c")),
                (f64_at(u, "b"), f64_at(u, "c")),
                "rule {k}: the core moved"
            );
            // The feet only widen.
            assert!(f64_at(t, "a") <= f64_at(u, "a"), "rule {k}, input {v}");
            assert!(f64_at(t, "d") >= f64_at(u, "d"), "rule {k}, input {v}");
        }
    }
    // The refined rules export like learned ones.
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
    let precision = f64_at(&odd, "variables.1.precision");
    let a = f64_at(&odd, "rules.0.inputs.1.a");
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
            // Its variables are not its own configuration's: refused when
            // the file is read, at the field.
            vec!["--rules", other_problem.to_str().unwrap()],
            "field `variables`",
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

/// `--evaluations N` stops the search before the generation that would
/// start past N rule bases' runs driven (over all passes), and starts no
/// pass after; a budget never reached changes nothing.
#[test]
fn an_evaluation_budget_ends_the_search_once_spent() {
    let dir = tempfile::tempdir().unwrap();
    let rules = small_rules(dir.path());
    let (free, capped, roomy) = (
        dir.path().join("free"),
        dir.path().join("capped"),
        dir.path().join("roomy"),
    );
    refine(&rules, &free, &[]);
    refine(&rules, &roomy, &["--evaluations", "1000000"]);
    let bytes = |d: &Path| std::fs::read(d.join("rules.json")).unwrap();
    assert_eq!(bytes(&free), bytes(&roomy));
    let report = json(&free.join("refine.json"));
    let per_base = u64_at(&report, "input.runs");
    let all = u64_at(&report, "runs_driven");
    let first_pass = array_at(&report, "passes")[0]["runs_driven"]
        .as_u64()
        .expect("the first pass's runs");
    // A budget spent within the first pass's generations.
    let budget = first_pass / per_base / 2;
    assert!(budget > 0 && budget * per_base <= all);
    refine(&rules, &capped, &["--evaluations", &budget.to_string()]);
    let r = json(&capped.join("refine.json"));
    let spent = u64_at(&r, "runs_driven");
    assert!(
        spent >= budget * per_base,
        "{spent} < {budget} × {per_base}"
    );
    assert!(spent < first_pass, "{spent} >= {first_pass}");
    assert_eq!(array_at(&r, "passes").len(), 1, "no pass after the budget");
    assert!(!capped.join("pass-1").exists());
    assert_eq!(u64_at(&r, "settings.max_evaluations"), budget);
}
