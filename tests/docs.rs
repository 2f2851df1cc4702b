//! The docs against the code: the README is short and undated, its links
//! and the manual's resolve, every configuration key is in
//! `docs/reference/config.md`, and every command of the README's code
//! blocks runs (with short budgets where a block is long).

mod common;

use std::path::PathBuf;
use std::process::Command;

#[cfg(feature = "zenoh")]
use std::time::Duration;

use common::BIN;
#[cfg(feature = "zenoh")]
use common::Guard;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

#[test]
fn the_readme_is_short_and_undated() {
    let readme = read("README.md");
    let lines = readme.lines().count();
    assert!(lines <= 250, "README.md has {lines} lines (at most 250)");
    for (i, line) in readme.lines().enumerate() {
        assert!(
            !line.contains("2026-")
                && !line.contains("this session")
                && !line.contains("old criterion"),
            "README.md:{}: a dated or trial line: {line}",
            i + 1
        );
    }
}

/// Every relative link `](path)` of the README and the manual names a
/// file or folder of the repository.
#[test]
fn every_relative_link_resolves() {
    let mut pages = vec![root().join("README.md")];
    let mut dirs = vec![root().join("docs")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                pages.push(p);
            }
        }
    }
    let mut checked = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for part in text.split("](").skip(1) {
            let Some(end) = part.find(')') else { continue };
            let target = &part[..end];
            if target.starts_with("http") || target.starts_with('#') || target.contains(' ') {
                continue;
            }
            let file = target.split('#').next().unwrap_or(target);
            let resolved = page.parent().unwrap().join(file);
            assert!(
                resolved.exists(),
                "{}: a link to {target}, which does not exist",
                page.display()
            );
            checked += 1;
        }
    }
    assert!(checked > 20, "only {checked} links checked");
}

/// Every key of the embedded configuration, at every depth, is named in
/// `docs/reference/config.md`.
#[test]
fn every_configuration_key_is_documented() {
    let doc = read("docs/reference/config.md");
    let config = fuzzy_irl::Config::embedded_default().unwrap();
    let value = toml::Value::try_from(&config).unwrap();
    fn keys(v: &toml::Value, out: &mut Vec<String>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    out.push(k.clone());
                    keys(v, out);
                }
            }
            toml::Value::Array(a) => a.iter().for_each(|v| keys(v, out)),
            _ => {}
        }
    }
    let mut all = Vec::new();
    keys(&value, &mut all);
    all.sort();
    all.dedup();
    assert!(all.len() > 30, "only {} keys", all.len());
    for k in &all {
        let named = doc.contains(&format!("`{k}`"))
            || doc.contains(&format!("[{k}]"))
            || doc.contains(&format!(".{k}]"))
            || doc.contains(&format!("[[{k}]]"));
        assert!(named, "docs/reference/config.md does not name `{k}`");
    }
}

#[cfg(feature = "zenoh")]
/// The shell words of the README's `sh` code blocks that run fuzzy-irl,
/// one command per entry (continuation lines joined, comments dropped).
fn readme_commands() -> Vec<Vec<String>> {
    let readme = read("README.md");
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending = String::new();
    for line in readme.lines() {
        if line.starts_with("```") {
            in_sh = line == "```sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        let code = line.split(" #").next().unwrap_or("").trim_end();
        if let Some(head) = code.strip_suffix('\\') {
            pending.push_str(head);
            pending.push(' ');
            continue;
        }
        pending.push_str(code);
        let words: Vec<String> = pending.split_whitespace().map(String::from).collect();
        pending.clear();
        let args = match words.iter().map(String::as_str).collect::<Vec<_>>()[..] {
            ["cargo", "run", "--release", "--", ..] => words[4..].to_vec(),
            ["fuzzy-irl", ..] => words[1..].to_vec(),
            _ => continue,
        };
        out.push(args);
    }
    out
}

#[cfg(feature = "zenoh")]
/// What each README command gets added so that it runs in seconds (the
/// same command, a smaller budget), or `None` for one that cannot run here
/// alone (the coordinator and its workers, which wait for each other: run
/// together, on this host).
fn short(args: &[String]) -> Option<Vec<&'static str>> {
    match args[0].as_str() {
        "reproduce" => Some(vec!["--runs", "1", "--refine-generations", "0", "--quiet"]),
        "learn" => Some(vec!["--max-rules", "20", "--quiet"]),
        "refine" => Some(vec![
            "--generations",
            "0",
            "--population",
            "4",
            "--runs",
            "1",
            "--suite",
            "training",
            "--passes",
            "1",
            "--quiet",
        ]),
        "simulate" => Some(vec!["--runs", "1", "--quiet"]),
        "coordinator" | "worker" => None,
        _ => Some(vec![]),
    }
}

/// Every fuzzy-irl command of the README's code blocks runs, in order, in
/// a fresh folder (the pipeline's outputs feed the next command), with a
/// short budget; the coordinator and worker lines, which wait for each
/// other across hosts, run together over Zenoh on this host.
#[cfg(feature = "zenoh")]
#[test]
fn every_readme_command_runs() {
    let commands = readme_commands();
    let names: Vec<&str> = commands.iter().map(|c| c[0].as_str()).collect();
    for want in [
        "reproduce",
        "learn",
        "refine",
        "simulate",
        "export",
        "coordinator",
        "worker",
    ] {
        assert!(
            names.contains(&want),
            "the README shows no `{want}`: {names:?}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let mut coordinator: Option<Vec<String>> = None;
    for args in &commands {
        let mut c = Command::new(BIN);
        // Measured tables (reproduce's second controller) stay in the
        // test's folder.
        c.current_dir(dir.path())
            .env("FUZZY_IRL_CACHE", dir.path().join("cache"))
            .args(args);
        match short(args) {
            Some(extra) => {
                let o = c.args(&extra).output().unwrap();
                assert!(
                    o.status.success(),
                    "README: fuzzy-irl {} failed: {}",
                    args.join(" "),
                    String::from_utf8_lossy(&o.stderr)
                );
            }
            // The coordinator waits for its workers: it starts here and
            // runs once the worker line comes, with as many workers (on
            // this host, HOST being loopback) as it asks for.
            None if args[0] == "coordinator" => coordinator = Some(args.clone()),
            None => {
                let coord = coordinator
                    .take()
                    .expect("the README's worker line comes after its coordinator");
                let workers: usize = coord
                    .iter()
                    .position(|a| a == "--workers")
                    .and_then(|i| coord.get(i + 1))
                    .and_then(|n| n.parse().ok())
                    .expect("the coordinator line says --workers N");
                let started = Command::new(BIN)
                    .current_dir(dir.path())
                    .args(&coord)
                    .args(["--max-rules", "3", "--quiet", "--out", "out/by-hand"])
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap();
                let coordinator_run = Guard(Some(started));
                // The workers read the key the coordinator writes.
                if let Some(i) = coord.iter().position(|a| a == "--key-file") {
                    common::wait_for_file(&dir.path().join(&coord[i + 1]), Duration::from_secs(60));
                }
                let worker_args: Vec<String> = args
                    .iter()
                    .map(|a| a.replace("HOST", "127.0.0.1"))
                    .collect();
                let hands: Vec<Guard> = (0..workers)
                    .map(|_| {
                        Guard(Some(
                            Command::new(BIN)
                                .current_dir(dir.path())
                                .args(&worker_args)
                                .arg("--quiet")
                                .stderr(std::process::Stdio::piped())
                                .spawn()
                                .unwrap(),
                        ))
                    })
                    .collect();
                let o = coordinator_run.wait(Duration::from_secs(120));
                assert!(
                    o.status.success(),
                    "README: fuzzy-irl {} failed: {}",
                    coord.join(" "),
                    String::from_utf8_lossy(&o.stderr)
                );
                for w in hands {
                    let o = w.wait(Duration::from_secs(60));
                    assert!(
                        o.status.success(),
                        "README: fuzzy-irl {} failed: {}",
                        args.join(" "),
                        String::from_utf8_lossy(&o.stderr)
                    );
                }
                assert!(dir.path().join("out/by-hand/rules.json").is_file());
            }
        }
    }
    assert!(
        coordinator.is_none(),
        "the README's coordinator line has no worker line after it"
    );
    assert!(dir.path().join("out/reproduce/report.html").is_file());
    assert!(dir.path().join("controller.fll").is_file());
    assert!(dir.path().join("out/sim/metrics.json").is_file());
}

/// The example rule base of the guide drives (a), (b), (c) and exports.
#[test]
fn the_example_rule_base_drives_and_exports() {
    let rules = root().join("examples/refined-rules.json");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let o = Command::new(BIN)
        .args(["simulate", "--quiet", "--runs", "1", "--rules"])
        .arg(&rules)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["rule_count"], 85, "{m}");
    let o = Command::new(BIN)
        .args(["export", "--format", "text", "--rules"])
        .arg(&rules)
        .output()
        .unwrap();
    assert!(o.status.success() && !o.stdout.is_empty());
}

/// docs/method.md's worked example of the perception ("The perception,
/// exactly") is the code's: the library's noise-free sonar on the
/// example's walls gives its readings, and the perception its RD,
/// orientation, LD and FD, to the digits printed.
#[test]
fn the_perception_worked_example_is_the_code() {
    use fuzzy_irl::sim::SimulatorConfig;
    use fuzzy_irl::sim::geometry::{Segment, Vec2};
    use fuzzy_irl::sim::perception::Perceiver;
    use fuzzy_irl::sim::robot::RobotState;
    use fuzzy_irl::sim::sonar::SonarRing;
    use rand::SeedableRng;

    let text = std::fs::read_to_string(root().join("docs/method.md")).unwrap();
    let start = text
        .find("```text perception-example\n")
        .expect("docs/method.md has the perception's worked example");
    let block = &text[start..];
    let block = &block[block.find('\n').unwrap() + 1..block[3..].find("```").unwrap() + 3];
    let field = |name: &str| -> Vec<f64> {
        let line = block
            .lines()
            .find_map(|l| l.strip_prefix(&format!("{name}: ")))
            .unwrap_or_else(|| panic!("the example has no `{name}:` line"));
        line.replace([';', ','], " ")
            .split_whitespace()
            .filter_map(|w| w.parse().ok())
            .collect()
    };
    let walls: Vec<Segment> = field("walls")
        .chunks(4)
        .map(|c| Segment {
            a: Vec2::new(c[0], c[1]),
            b: Vec2::new(c[2], c[3]),
        })
        .collect();
    let pose = field("pose");
    let velocity = field("velocity")[0];
    let mut sim = SimulatorConfig::default();
    sim.sonar.noise_sd_m = 0.0;
    let ring = SonarRing::new(&sim.sonar, sim.body_radius_m());
    let robot = RobotState {
        position: Vec2::new(pose[0], pose[1]),
        heading_rad: pose[2].to_radians(),
        velocity_m_s: velocity,
    };
    let mut readings = Vec::new();
    ring.read(
        &walls,
        &robot,
        &mut rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0),
        &mut readings,
    );
    let want = field("readings");
    assert_eq!(readings.len(), want.len());
    for (k, (r, w)) in readings.iter().zip(&want).enumerate() {
        let r = r.expect("every sensor has an echo in the example");
        assert!((r - w).abs() <= 5e-5, "sensor {k}: {r} against {w}");
    }
    let p = Perceiver::new(&sim.perception, &sim.sonar, sim.body_radius_m())
        .perceive(&readings, velocity);
    let right = block.lines().find(|l| l.starts_with("right: ")).unwrap();
    assert_eq!(right.contains("fitted"), p.right_fitted, "{right}");
    let [rd, orientation] = field("right")[..] else {
        panic!("`right:` gives RD and the orientation")
    };
    assert!((p.rd_m - rd).abs() <= 5e-5, "RD {}", p.rd_m);
    assert!(
        (p.orientation_tenths_deg - orientation).abs() <= 5e-3,
        "orientation {}",
        p.orientation_tenths_deg
    );
    assert!((p.ld_m - field("LD")[0]).abs() <= 5e-5, "LD {}", p.ld_m);
    assert!((p.fd_m - field("FD")[0]).abs() <= 5e-5, "FD {}", p.fd_m);
}
