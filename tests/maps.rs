//! End-to-end tests of `fuzzy-irl maps` and of the shipped suites.

mod common;

use std::path::Path;

use common::{json, ok, run};

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

#[test]
fn the_shipped_suites_are_what_their_seeds_generate() {
    let dir = tempfile::tempdir().unwrap();
    for suite in ["training", "evaluation", "validation"] {
        let out = dir.path().join(suite);
        ok(&[
            "maps",
            "generate",
            "--suite",
            suite,
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("configs/suites")
            .join(suite);
        let (got, want) = (files(&out), files(&shipped));
        assert_eq!(got.len(), 12, "{suite}");
        assert_eq!(
            got.iter().map(|f| &f.0).collect::<Vec<_>>(),
            want.iter().map(|f| &f.0).collect::<Vec<_>>()
        );
        for (g, w) in got.iter().zip(&want) {
            assert!(
                g.1 == w.1,
                "{suite}/{}: differs from what its seed generates",
                g.0
            );
        }
    }
    // No map is in two suites: training, validation and evaluation are
    // pairwise disjoint (the walls and start compared, the header lines
    // with the name and seed left out).
    let body = |x: &[u8]| {
        String::from_utf8_lossy(x)
            .lines()
            .skip(3)
            .collect::<Vec<_>>()
            .join("\n")
    };
    let suites = ["training", "validation", "evaluation"];
    let maps: Vec<Vec<String>> = suites
        .iter()
        .map(|s| {
            files(&dir.path().join(s))
                .iter()
                .map(|(_, b)| body(b))
                .collect()
        })
        .collect();
    for i in 0..suites.len() {
        assert_eq!(maps[i].len(), 12);
        for j in i + 1..suites.len() {
            for (n, a) in maps[i].iter().enumerate() {
                assert!(
                    a.contains("[[wall]]"),
                    "{}: map {n} has no walls",
                    suites[i]
                );
                for (m, b) in maps[j].iter().enumerate() {
                    assert_ne!(a, b, "{} map {n} is {} map {m}", suites[i], suites[j]);
                }
            }
        }
    }
}

#[test]
fn generate_is_deterministic_and_show_checks_what_it_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for out in [&a, &b] {
        ok(&[
            "maps",
            "generate",
            "--count",
            "4",
            "--seed",
            "9",
            "--style",
            "corridors",
            "--out",
            out.to_str().unwrap(),
            "--svg",
            "--quiet",
        ]);
    }
    assert_eq!(files(&a), files(&b));
    assert!(a.join("map-03.svg").is_file() && a.join("map-03.toml").is_file());
    let o = ok(&["maps", "show", a.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(text.matches(": solvable;").count(), 4, "{text}");
    assert!(text.contains('#'), "a sketch of the walls: {text}");
    // Corridor loops are 0.8-1.6 m wide, and `show` measures them so.
    let widths: Vec<f64> = text
        .lines()
        .filter_map(|l| l.split("narrowest passage ").nth(1))
        .map(|w| w.trim_end_matches(" m").parse().unwrap())
        .collect();
    assert_eq!(widths.len(), 4, "{text}");
    assert!(
        widths.iter().all(|w| (0.79..=1.61).contains(w)),
        "{widths:?}"
    );
    // A suite by name, drawn as SVG.
    let svg = dir.path().join("svg");
    ok(&[
        "maps",
        "show",
        "evaluation",
        "--svg",
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read_dir(&svg).unwrap().count(), 12);
}

#[test]
fn show_reports_an_unsolvable_map_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    // A loop corridor 0.7 m wide: narrower than the body with its margin.
    let narrow = r#"
name = "narrow"
max_time_s = 100.0
[start]
x_m = 1.0
y_m = 0.35
heading_deg = 0.0
[[wall]]
points_m = [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0]]
closed = true
[[wall]]
points_m = [[0.7, 0.7], [9.3, 0.7], [9.3, 7.3], [0.7, 7.3]]
closed = true
"#;
    let p = dir.path().join("narrow.toml");
    std::fs::write(&p, narrow).unwrap();
    let o = run(&["maps", "show", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("NOT solvable") && text.contains("narrower than 0.73"),
        "{text}"
    );
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o_str = out.to_str().unwrap();
    for (args, needle) in [
        (
            vec![
                "maps", "generate", "--count", "0", "--seed", "1", "--out", o_str,
            ],
            "--count",
        ),
        (
            vec![
                "maps", "generate", "--count", "2", "--seed", "1", "--style", "caves", "--out",
                o_str,
            ],
            "caves",
        ),
        (
            vec![
                "maps", "generate", "--count", "2", "--seed", "1", "--prefix", "a/b", "--out",
                o_str,
            ],
            "--prefix",
        ),
        (
            vec!["maps", "generate", "--suite", "holdout", "--out", o_str],
            "holdout",
        ),
        (
            vec!["maps", "generate", "--seed", "1", "--out", o_str],
            "--count",
        ),
        (
            vec!["maps", "generate", "--suite", "training:0", "--out", o_str],
            "expected NAME:N with N a count of maps from 1 to 1000, got `0`",
        ),
        (
            vec![
                "simulate",
                "--baseline",
                "--suite",
                "training:x",
                "--out",
                o_str,
            ],
            "training:x: expected NAME:N",
        ),
        (
            vec![
                "learn",
                "--examples-from",
                "validation:1001",
                "--out",
                o_str,
            ],
            "got `1001`",
        ),
    ] {
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote something");
    }
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = run(&["maps", "show", empty.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no .toml file"));
    let o = run(&["maps", "show", dir.path().join("nope").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn simulate_runs_a_suite_by_name() {
    let dir = tempfile::tempdir().unwrap();
    // The baseline driven once on each map of `suite`: its metrics.json.
    let drive = |suite: &str| {
        let out = dir.path().join(suite.replace(':', "-"));
        let out = out.to_str().unwrap();
        ok(&[
            "simulate",
            "--baseline",
            "--suite",
            suite,
            "--runs",
            "1",
            "--quiet",
            "--out",
            out,
        ]);
        json(&Path::new(out).join("metrics.json"))
    };
    let m = drive("training");
    let names: Vec<&str> = m["environments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["env"].as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 12);
    assert_eq!(names[0], "train-00");
    // `training:14`: the same 12 maps, driven the same, and two more.
    let m14 = drive("training:14");
    let envs = m14["environments"].as_array().unwrap();
    assert_eq!(envs.len(), 14);
    assert_eq!(envs[13]["env"], "train-13");
    assert_eq!(envs[..12], m["environments"].as_array().unwrap()[..]);
}
