//! Quick refinements for the refine tests (`tests/refine.rs`,
//! `tests/refine_search.rs`).

use std::path::Path;

/// The arguments of a quick refinement: 2 islands of 4, `generations`
/// generations, 1 run on each of the 12 training maps, at most 20 rules.
pub fn refine_args(rules: &Path, out: &Path, generations: u32, extra: &[&str]) -> Vec<String> {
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
        "--suite",
        "training",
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
pub fn refine(rules: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let args = refine_args(rules, out, 3, extra);
    super::ok(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// refine.json without what depends on the machine (time, threads).
pub fn report_without_timing(p: &Path) -> serde_json::Value {
    let mut r = super::json(p);
    let o = r.as_object_mut().unwrap();
    o.remove("wall_s");
    o.remove("threads");
    o.remove("coordinator_threads");
    for pass in o["passes"].as_array_mut().unwrap() {
        pass.as_object_mut().unwrap().remove("wall_s");
    }
    r
}

/// Runs completed by `rules` driven by `simulate` on `suite` with the
/// runs per map and noise seed of `report`, and the runs in all.
pub fn completed_on(
    rules: &Path,
    suite: &str,
    report: &serde_json::Value,
    out: &Path,
) -> (u64, u64) {
    let runs = super::u64_at(report, "settings.runs_per_map").to_string();
    let seed = super::u64_at(report, "noise_seed").to_string();
    super::ok(&[
        "simulate",
        "--quiet",
        "--rules",
        rules.to_str().unwrap(),
        "--suite",
        suite,
        "--runs",
        &runs,
        "--seed",
        &seed,
        "--out",
        out.to_str().unwrap(),
    ]);
    let metrics = super::json(&out.join("metrics.json"));
    let n = super::array_at(&metrics, "runs").len();
    let completed = (0..n)
        .filter(|i| {
            let c = super::at(&metrics, &format!("runs.{i}.completed"));
            c.as_bool()
                .unwrap_or_else(|| panic!("runs.{i}.completed is {c}"))
        })
        .count() as u64;
    (completed, n as u64)
}
