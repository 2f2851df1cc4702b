//! `learn --examples-from` (issue 30): the score table measured in a
//! suite's maps is built once, cached and read back with the same bytes;
//! built with worker processes' help (also when one is killed with its
//! share of look-aheads) it is the in-process table, and gives the same
//! rule base; a cached table of another configuration is refused.

use std::path::Path;
use std::process::Command;

mod common;

use common::{BIN, small};

/// A corridor round a 4 m × 1 m block: short runs, a quick table.
const MAP: &str = "name = \"tiny\"\nmax_time_s = 15.0\n[start]\nx_m = 2.0\ny_m = 1.6\nheading_deg = 0.0\n\
[[wall]]\npoints_m = [[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]]\nclosed = true\n\
[[wall]]\npoints_m = [[-1.5, -1.5], [5.5, -1.5], [5.5, 2.5], [-1.5, 2.5]]\nclosed = true\n";

/// The maps folder and cache folder of a test in `dir`.
fn setup(dir: &Path) -> (String, String) {
    let maps = dir.join("maps");
    std::fs::create_dir_all(&maps).unwrap();
    std::fs::write(maps.join("tiny.toml"), MAP).unwrap();
    let cache = dir.join("cache");
    (
        maps.to_str().unwrap().to_string(),
        cache.to_str().unwrap().to_string(),
    )
}

/// `learn` on the small configuration from the maps, with the cache.
fn learn(maps: &str, cache: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(BIN)
        .arg("learn")
        .arg("--config")
        .arg(small())
        .args(["--examples-from", maps, "--table-cache", cache, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn cached(cache: &str) -> Vec<std::path::PathBuf> {
    let mut files: Vec<_> = std::fs::read_dir(cache)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "bin"))
        .collect();
    files.sort();
    files
}

#[test]
fn the_table_is_built_once_cached_and_read_back_with_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (maps, cache) = setup(dir.path());
    let first = learn(&maps, &cache, &dir.path().join("a"), &[]);
    let said = String::from_utf8_lossy(&first.stderr);
    assert!(first.status.success(), "{said}");
    assert!(said.contains("examples: measured in"), "{said}");
    assert_eq!(cached(&cache).len(), 1, "one table in the cache");
    let again = learn(&maps, &cache, &dir.path().join("b"), &[]);
    let said = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{said}");
    assert!(said.contains("from the cache"), "{said}");
    assert!(!said.contains("examples: round"), "{said}");
    let rules = |d: &str| std::fs::read(dir.path().join(d).join("rules.json")).unwrap();
    assert_eq!(rules("a"), rules("b"));
    // learn.json says what the table held.
    let report = common::json(&dir.path().join("a/learn.json"));
    assert_eq!(
        common::at(&report, "examples.from").as_str(),
        Some(maps.as_str())
    );
    let cells = common::u64_at(&report, "examples.cells");
    assert!(cells > 0);
    assert!(common::u64_at(&report, "examples.cells_changed") <= cells);
    assert!(
        common::u64_at(&report, "examples.visits_recorded")
            >= common::u64_at(&report, "examples.lookaheads")
    );
}

#[test]
fn a_cached_table_of_another_configuration_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (maps, cache) = setup(dir.path());
    for (seed, out) in [("1", "s1"), ("2", "s2")] {
        let o = learn(
            &maps,
            &cache,
            &dir.path().join(out),
            &["--seed", seed, "--quiet"],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let files = cached(&cache);
    assert_eq!(files.len(), 2);
    // Seed 2's table replaced by seed 1's: refused, nothing written.
    let of_seed_1 = std::fs::read(dir.path().join("s1/rules.json")).unwrap();
    assert!(!of_seed_1.is_empty());
    let (a, b) = (&files[0], &files[1]);
    let bytes_a = std::fs::read(a).unwrap();
    std::fs::write(b, &bytes_a).unwrap();
    let mut refused = 0;
    for seed in ["1", "2"] {
        let out = dir.path().join(format!("again{seed}"));
        let o = learn(&maps, &cache, &out, &["--seed", seed, "--quiet"]);
        let said = String::from_utf8_lossy(&o.stderr);
        if o.status.success() {
            continue;
        }
        assert_eq!(o.status.code(), Some(2), "{said}");
        assert!(said.contains(b.to_str().unwrap()), "{said}");
        assert!(said.contains("config"), "{said}");
        assert!(!out.exists(), "nothing written");
        refused += 1;
    }
    assert_eq!(refused, 1, "exactly the seed whose file was replaced");
}

/// With workers and no table in the cache, the table is built with their
/// help (its look-aheads farmed to them), and both the table and the rule
/// base are the in-process ones; a second run reads the table back and
/// learns the same bytes through the workers.
#[cfg(feature = "iceoryx2")]
#[test]
fn workers_build_and_learn_from_the_in_process_measured_table() {
    use common::workers::learn_with;
    let dir = tempfile::tempdir().unwrap();
    let (maps, cache) = setup(dir.path());
    let farmed_cache = dir.path().join("farmed-cache");
    let farmed_cache = farmed_cache.to_str().unwrap();
    let extra = |cache| ["--examples-from", maps.as_str(), "--table-cache", cache];
    let in_process = learn_with(&dir.path().join("w0"), 0, "measured0", &extra(&cache));
    let two = learn_with(&dir.path().join("w2"), 2, "measured2", &extra(farmed_cache));
    assert_eq!(two, in_process);
    let table = std::fs::read(&cached(&cache)[0]).unwrap();
    assert_eq!(std::fs::read(&cached(farmed_cache)[0]).unwrap(), table);
    let again = learn_with(
        &dir.path().join("w2b"),
        2,
        "measured2b",
        &extra(farmed_cache),
    );
    assert_eq!(again, in_process);
}

/// A worker SIGKILLed with a share of the table's look-aheads (fault
/// point `worker-mid-measure`): its share is driven by the other, and
/// the table and the rule base are the in-process ones.
#[cfg(feature = "iceoryx2")]
#[test]
fn a_worker_killed_mid_lookahead_does_not_change_the_table() {
    use common::workers::{
        coordinator, finish_after_killing_pids, learn_with, run_id, spawn_logged, wait_for_pids,
    };
    let dir = tempfile::tempdir().unwrap();
    let (maps, cache) = setup(dir.path());
    let in_process = learn_with(
        &dir.path().join("w0"),
        0,
        "measuredk0",
        &["--examples-from", &maps, "--table-cache", &cache],
    );
    let killed_cache = dir.path().join("killed-cache");
    let killed_cache = killed_cache.to_str().unwrap();
    let out = dir.path().join("killed");
    let id = run_id("measuredkill");
    let mut c = coordinator(
        &out,
        2,
        &id,
        &["--examples-from", &maps, "--table-cache", killed_cache],
    );
    c.env("FUZZY_IRL_FAULT", "worker-mid-measure:1");
    let (guard, lines, log) = spawn_logged(c);
    let pid = wait_for_pids(&lines, "fault: pid ", 1)
        .unwrap_or_else(|e| panic!("worker 1 reaches the fault: {e}"))[0];
    let log = finish_after_killing_pids((guard, log), &[pid], &out, &id, &in_process);
    assert!(log.contains("worker 1 is gone"), "{log}");
    assert_eq!(
        std::fs::read(&cached(killed_cache)[0]).unwrap(),
        std::fs::read(&cached(&cache)[0]).unwrap()
    );
}

/// `study --examples-from`: every point learns from its own table (its
/// δ and seed), cached, and has the bytes `learn` gives that point, which
/// then reads the point's table from the cache; a second study reads them
/// all back, and so do a study's workers.
#[test]
fn a_study_learns_each_point_from_its_own_cached_table() {
    let dir = tempfile::tempdir().unwrap();
    let (maps, cache) = setup(dir.path());
    let study = |out: &str, extra: &[&str]| {
        let o = Command::new(BIN)
            .args(["study", "--quiet", "--deltas", "0.6", "--seeds", "2"])
            .args(["--runs", "1", "--config"])
            .arg(small())
            .args(["--examples-from", &maps, "--table-cache", &cache, "--out"])
            .arg(dir.path().join(out))
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        common::json(&dir.path().join(out).join("study.json"))
    };
    let first = study("s1", &[]);
    assert_eq!(
        common::at(&first, "config.examples.from").as_str(),
        Some(maps.as_str())
    );
    assert_eq!(cached(&cache).len(), 2, "one table per point");
    let points = first["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    for p in points {
        let seed = common::u64_at(p, "seed").to_string();
        let name = format!("delta-0.6-seed-{seed}");
        let alone = dir.path().join(format!("learn-{seed}"));
        let o = learn(&maps, &cache, &alone, &["--delta", "0.6", "--seed", &seed]);
        let said = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{said}");
        assert!(said.contains("from the cache"), "{said}");
        let in_study = std::fs::read(dir.path().join("s1/points").join(&name).join("rules.json"));
        assert_eq!(
            in_study.unwrap(),
            std::fs::read(alone.join("rules.json")).unwrap(),
            "{name}"
        );
    }
    let second = study("s2", &[]);
    assert_eq!(cached(&cache).len(), 2, "the tables were read back");
    // Farmed over workers, each point's worker reads its table from the
    // cache the study names, and the points are the same.
    study("s3", &["--workers", "2"]);
    assert_eq!(cached(&cache).len(), 2, "the workers read the tables back");
    for seed in ["1", "2"] {
        let rules = |s: &str| {
            let point = format!("{s}/points/delta-0.6-seed-{seed}/rules.json");
            std::fs::read(dir.path().join(point)).unwrap()
        };
        assert_eq!(rules("s3"), rules("s1"), "seed {seed}");
    }
    let rules = |p: &serde_json::Value| common::u64_at(p, "rules");
    let again = second["points"].as_array().unwrap();
    assert_eq!(
        points.iter().map(rules).collect::<Vec<_>>(),
        again.iter().map(rules).collect::<Vec<_>>()
    );
}
