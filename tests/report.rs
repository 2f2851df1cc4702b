//! `report.html` of `reproduce`, `study` and `refine` folders: every
//! number the page shows equals the file it came from, and in headless
//! Chromium the page loads with no console message and renders something.
//!
//! Chromium is Debian's `chromium`, which `.ci/run` installs
//! (`scripts/install-chromium.sh`); `.ci/run` sets
//! `FUZZY_IRL_REQUIRE_CHROMIUM=1`, so there a missing browser fails the
//! test instead of skipping its browser half.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{json, ok, run, small};

/// Every `data-key="K">TEXT<` cell of a page.
fn keyed_cells(html: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(i) = rest.find("data-key=\"") {
        rest = &rest[i + 10..];
        let Some(q) = rest.find('"') else { break };
        let key = rest[..q].to_string();
        let Some(gt) = rest.find('>') else { break };
        let Some(lt) = rest[gt..].find('<') else {
            break;
        };
        out.push((key, rest[gt + 1..gt + lt].to_string()));
        rest = &rest[gt + lt..];
    }
    out
}

/// The value a `FOLDER/ENV/FIELD` key names in `dir/FOLDER/metrics.json`.
fn metrics_value(dir: &Path, key: &str) -> f64 {
    let parts: Vec<&str> = key.split('/').collect();
    assert_eq!(parts.len(), 3, "{key}");
    let m = json(&dir.join(parts[0]).join("metrics.json"));
    let env = m["environments"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["env"] == parts[1])
        .unwrap_or_else(|| panic!("{key}: no environment {}", parts[1]));
    let v = &env[parts[2]];
    v.get("mean")
        .unwrap_or(v)
        .as_f64()
        .unwrap_or_else(|| panic!("{key}: no number in {env}"))
}

/// `text` is `want` printed with `text`'s own decimals.
fn same_number(key: &str, text: &str, want: f64) {
    let decimals = text.split_once('.').map_or(0, |(_, d)| d.len());
    assert_eq!(
        text,
        format!("{want:.decimals$}"),
        "{key}: the page says {text}, the file {want}"
    );
}

/// A small `reproduce` folder: the IRL controller and the baseline on
/// (a), (b), (c), the IRL one on the evaluation suite; nothing refined.
fn small_reproduce(dir: &Path) {
    let d = |s: &str| dir.join(s).to_str().unwrap().to_string();
    let cfg = small();
    ok(&[
        "learn",
        "--quiet",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        &d("learn"),
    ]);
    let rules = d("learn/rules.json");
    ok(&[
        "simulate",
        "--quiet",
        "--rules",
        &rules,
        "--runs",
        "2",
        "--out",
        &d("simulate"),
    ]);
    ok(&[
        "simulate",
        "--quiet",
        "--baseline",
        "--runs",
        "2",
        "--out",
        &d("baseline"),
    ]);
    ok(&[
        "simulate",
        "--quiet",
        "--rules",
        &rules,
        "--runs",
        "1",
        "--suite",
        "evaluation",
        "--out",
        &d("evaluation"),
    ]);
}

/// Headless Chromium, if there is one (required where
/// `FUZZY_IRL_REQUIRE_CHROMIUM` is set).
fn chromium() -> Option<PathBuf> {
    let found = ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            std::env::var_os("PATH").and_then(|paths| {
                std::env::split_paths(&paths)
                    .map(|p| p.join(name))
                    .find(|p| p.is_file())
            })
        });
    if found.is_none() {
        assert!(
            std::env::var_os("FUZZY_IRL_REQUIRE_CHROMIUM").is_none(),
            "no chromium on PATH (scripts/install-chromium.sh installs it)"
        );
        // Past the harness's capture, so `cargo test` shows it.
        use std::io::Write;
        let _ = writeln!(
            std::io::stdout(),
            "skipped (the browser half): no chromium on PATH; the page was checked as text only"
        );
    }
    found
}

/// What Chromium makes of `page`: its stderr (console messages included)
/// and, with `shot`, a screenshot there; or the DOM with `dump`.
fn browse(chrome: &Path, page: &Path, profile: &Path, shot: Option<&Path>) -> (String, String) {
    let mut c = Command::new(chrome);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
        "--window-size=1280,1600",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    match shot {
        Some(p) => c.arg(format!("--screenshot={}", p.display())),
        None => c.arg("--dump-dom"),
    };
    let o = c
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "chromium: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The console messages in Chromium's log.
fn console_lines(log: &str) -> Vec<&str> {
    log.lines().filter(|l| l.contains(":CONSOLE")).collect()
}

/// Distinct colours, and the share of pixels that are not the page's
/// white, of a PNG screenshot.
fn picture(png_file: &Path) -> (usize, f64) {
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(png_file).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let px: Vec<&[u8]> = buf[..info.buffer_size()].chunks(channels).collect();
    let colours: std::collections::HashSet<&[u8]> = px.iter().copied().collect();
    let inked = px
        .iter()
        .filter(|p| p.iter().take(3).any(|&c| c < 200))
        .count();
    (colours.len(), inked as f64 / px.len() as f64)
}

#[test]
fn a_reproduce_report_shows_the_files_numbers_and_renders_in_chromium() {
    let dir = tempfile::tempdir().unwrap();
    let rp = dir.path().join("rp");
    small_reproduce(&rp);
    ok(&["report", "--quiet", rp.to_str().unwrap()]);
    let page = rp.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    // What is missing is said, not left blank.
    assert!(
        html.contains("refine/refine.json is missing"),
        "no note of the missing refinement"
    );
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "the page reaches out"
    );
    let cells = keyed_cells(&html);
    // 3 environments × 2 controllers × 6 figures, and 12 maps × 5.
    assert!(
        cells.len() >= 3 * 2 * 6 + 12 * 5,
        "only {} numbers on the page",
        cells.len()
    );
    for (key, text) in &cells {
        same_number(key, text, metrics_value(&rp, key));
    }
    // Every map has its trajectory cell, with the runs drawn.
    assert!(
        html.matches("class=\"run0\"").count() >= 3 * 2 + 12,
        "trajectories missing"
    );

    let Some(chrome) = chromium() else { return };
    let profile = dir.path().join("profile");
    // The console check sees a console message when there is one.
    let noisy = dir.path().join("noisy.html");
    std::fs::write(
        &noisy,
        "<html><body><script>console.error('boom')</script></body></html>",
    )
    .unwrap();
    let (_, log) = browse(&chrome, &noisy, &profile, None);
    assert!(
        !console_lines(&log).is_empty(),
        "the console check is blind: {log}"
    );
    // The page: no console message, the same numbers in the DOM, and a
    // screenshot that is not blank.
    let (dom, log) = browse(&chrome, &page, &profile, None);
    assert!(
        console_lines(&log).is_empty(),
        "console: {:?}",
        console_lines(&log)
    );
    let dom_cells = keyed_cells(&dom);
    assert_eq!(
        dom_cells, cells,
        "the browser's DOM has other numbers than the file"
    );
    let shot = dir.path().join("shot.png");
    let (_, log) = browse(&chrome, &page, &profile, Some(&shot));
    assert!(
        console_lines(&log).is_empty(),
        "console: {:?}",
        console_lines(&log)
    );
    let (colours, inked) = picture(&shot);
    assert!(
        colours > 20 && inked > 0.02,
        "a blank screenshot: {colours} colours, {inked:.3} inked"
    );
}

#[test]
fn study_and_refine_reports_show_their_files_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small();
    let st = dir.path().join("st");
    ok(&[
        "study",
        "--quiet",
        "--config",
        cfg.to_str().unwrap(),
        "--deltas",
        "0.3,0.9",
        "--seeds",
        "2",
        "--runs",
        "1",
        "--out",
        st.to_str().unwrap(),
    ]);
    let html = std::fs::read_to_string(st.join("report.html")).unwrap();
    let study = json(&st.join("study.json"));
    let cells = keyed_cells(&html);
    assert_eq!(cells.len(), 4 * 7, "{cells:?}");
    for (key, text) in &cells {
        let p: Vec<&str> = key.split('/').collect();
        let point = study["points"]
            .as_array()
            .unwrap()
            .iter()
            .find(|q| {
                q["delta"].as_f64() == p[1].parse().ok() && q["seed"].as_f64() == p[2].parse().ok()
            })
            .unwrap_or_else(|| panic!("{key}: no such point"));
        same_number(key, text, point[p[3]].as_f64().unwrap());
    }
    assert_eq!(
        html.matches("<svg class=\"plot\"").count(),
        4,
        "Fig. 3 has four panels"
    );

    // A refinement, and one stopped after its first generation (no
    // refine.json yet): that page says what is missing.
    let rules = st.join("points/delta-0.3-seed-1/rules.json");
    let rf = dir.path().join("rf");
    let base = [
        "refine",
        "--quiet",
        "--rules",
        rules.to_str().unwrap(),
        "--generations",
        "2",
        "--population",
        "4",
        "--runs",
        "1",
        "--suite",
        "training",
        "--max-rules",
        "20",
        "--passes",
        "1",
    ];
    ok(&[&base[..], &["--out", rf.to_str().unwrap()]].concat());
    let html = std::fs::read_to_string(rf.join("report.html")).unwrap();
    let report = json(&rf.join("refine.json"));
    let cells = keyed_cells(&html);
    assert!(cells.len() > 2 * 8, "{cells:?}");
    for (key, text) in &cells {
        let p: Vec<&str> = key.split('/').collect();
        let want = match p[1] {
            "input" | "chosen" => report[p[1]][p[2]].as_f64(),
            "pass" => None,
            "rule" => {
                json(&rf.join("rules.json"))["rules"][p[2].parse::<usize>().unwrap()][p[3]].as_f64()
            }
            _ if p[1].starts_with("pass ") => {
                let k: usize = p[1][5..].parse().unwrap();
                report["passes"][k - 1]["chosen"][p[2]].as_f64()
            }
            other => panic!("{key}: unknown key {other}"),
        };
        same_number(
            key,
            text,
            want.unwrap_or_else(|| panic!("{key}: not in refine.json")),
        );
    }
    let stopped = dir.path().join("stopped");
    ok(&[
        &base[..],
        &["--out", stopped.to_str().unwrap(), "--stop-after", "1"],
    ]
    .concat());
    let html = std::fs::read_to_string(stopped.join("report.html")).unwrap();
    assert!(html.contains("refine.json is missing"), "{html}");
}

#[test]
fn report_of_a_folder_that_is_none_of_these_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(&["report", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("expected a folder written by reproduce, study or refine"),
        "{err}"
    );
    assert!(!dir.path().join("report.html").exists());
    // A folder that is not there is said to be missing, and not made.
    let missing = dir.path().join("nonexistent");
    let o = run(&["report", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("nonexistent: no such folder"), "{err}");
    assert!(!missing.exists());
}

/// A study stopped by SIGTERM after its first point (in this process, so
/// it ends at once, exit 130) leaves a report.html that says it was
/// stopped and shows the point it had.
#[test]
fn a_study_stopped_by_a_signal_leaves_a_report_that_says_so() {
    use std::time::Duration;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("st");
    // The paper's grid: δ = 0.06 finishes in about a second, δ = 0.9 takes
    // several, so the stop lands while the second point is under way.
    let child = std::process::Command::new(common::BIN)
        .args([
            "study", "--quiet", "--deltas", "0.06,0.9", "--seeds", "1", "--runs", "1", "--out",
        ])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut guard = common::Guard(Some(child));
    // study.json is written at the start, then again after each point.
    let began = std::time::Instant::now();
    while std::fs::read(out.join("study.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .and_then(|v| v["points"].as_array().map(Vec::len))
        .unwrap_or(0)
        == 0
    {
        assert!(
            began.elapsed() < Duration::from_secs(120),
            "no point finished"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let pid = guard.0.as_ref().unwrap().id();
    common::signal("-TERM", pid);
    let mut child = guard.0.take().unwrap();
    let status = common::exit_within(
        &mut child,
        Duration::from_secs(30),
        "the study did not stop",
    );
    assert_eq!(status.code(), Some(130));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("did not finish (stopped by a signal)"),
        "{html}"
    );
    let study = json(&out.join("study.json"));
    let points = study["points"].as_array().unwrap().len();
    assert_eq!(points, 1, "the stop came after the second point: {study}");
    assert_eq!(keyed_cells(&html).len(), 7 * points);
    // The point under way is named, in the file and on the page, and the
    // stop says how to go on: the same command.
    assert_eq!(study["pending"][0]["delta"], 0.9, "{study}");
    assert!(
        html.contains("Not finished: 1 point (δ = 0.9, seed 1)"),
        "{html}"
    );
    let mut err = String::new();
    use std::io::Read;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let want = format!(
        "interrupted; resume with: fuzzy-irl study --quiet --deltas 0.06,0.9 --seeds 1 --runs 1 --out {}",
        out.display()
    );
    assert!(err.contains(&want), "{err}");
}

/// The headings of `html`'s sections.
fn headings(html: &str) -> Vec<&str> {
    html.split("<h2>")
        .skip(1)
        .filter_map(|s| s.split("</h2>").next())
        .collect()
}

/// `reproduce` on a tiny budget (1 run per map, no refine generation):
/// every count its page and its terminal print is its own run's, read
/// from its files, never the defaults' (10 runs, 2 passes).
#[test]
fn a_tiny_reproduce_says_the_counts_of_what_ran() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = Command::new(common::BIN)
        .args([
            "reproduce",
            "--runs",
            "1",
            "--refine-generations",
            "0",
            "--out",
        ])
        .arg(&out)
        .env("FUZZY_IRL_CACHE", dir.path().join("cache"))
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "{stderr}");
    let table2 = json(&out.join("simulate/metrics.json"));
    let evaluation = json(&out.join("evaluation/metrics.json"));
    let refine = json(&out.join("refine/refine.json"));
    let runs = common::u64_at(&table2, "runs_per_env");
    assert_eq!(runs, 1);
    assert_eq!(common::u64_at(&evaluation, "runs_per_env"), runs);
    let maps = common::array_at(&evaluation, "environments").len();
    let passes = common::array_at(&refine, "passes").len();
    let refine_maps = common::array_at(&refine, "maps").len();
    let generations = common::u64_at(&refine, "settings.generations");
    // With no generation the refinement keeps its input, and the passes end.
    assert_eq!((passes, generations), (1, 0));

    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let h = headings(&html);
    assert!(
        h.contains(&"Table 2 beside the paper (1 run per environment)"),
        "{h:?}"
    );
    let eval_heading = format!(
        "The evaluation suite ({maps} maps), per map and controller (1 run per environment)"
    );
    assert!(h.contains(&eval_heading.as_str()), "{h:?}");
    let refined = format!(
        "judged on {} ({refine_maps} maps, 1 pass of {generations} generations)",
        common::at(&refine, "suite").as_str().unwrap()
    );
    assert!(html.contains(&refined), "no `{refined}` in the page");
    assert!(!html.contains("10 runs"), "a default's count on the page");

    // The terminal says the same.
    assert!(
        stdout.contains("baseline: proportional;") && stdout.contains("; 1 run each"),
        "{stdout}"
    );
    // The five-input controllers beside the paper's four-input ones, in
    // the tables, in reproduce.json and on the page.
    let manifest = json(&out.join("reproduce.json"));
    let labels: Vec<&str> = common::array_at(&manifest, "controllers")
        .iter()
        .map(|c| c["label"].as_str().unwrap())
        .collect();
    assert_eq!(
        labels,
        [
            "IRL",
            "IRL meas.",
            "refined",
            "baseline",
            "IRL +FD",
            "refined +FD"
        ]
    );
    let front = json(&out.join("learn-front/rules.json"));
    let inputs: Vec<&str> = common::array_at(&front, "variables")
        .iter()
        .filter(|v| v["role"] == "input")
        .map(|v| v["name"].as_str().unwrap())
        .collect();
    assert_eq!(inputs, ["RD", "DQ", "FD", "orientation", "LV"]);
    for label in ["IRL +FD", "refined +FD"] {
        assert!(
            stdout.contains(&format!("\n{label} ")),
            "no robustness line of {label}: {stdout}"
        );
        assert!(
            html.contains(&format!("<div class=\"h\">{label}</div>")),
            "no trajectory column of {label}"
        );
    }
    assert!(
        stdout.contains("IRL +FD ") && stdout.contains("(RD, DQ, FD, orientation, LV)"),
        "{stdout}"
    );
    let front_eval = json(&out.join("evaluation-refined-front/metrics.json"));
    assert_eq!(
        common::array_at(&front_eval, "environments").len(),
        maps,
        "the five-input refined controller on the whole evaluation suite"
    );
    // Every controller also under each other reading of the perception.
    let variants: Vec<&str> = common::array_at(&manifest, "perception_variants")
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        variants,
        [
            "standard",
            "ties-by-index",
            "cone-from-centre",
            "axis-points"
        ]
    );
    let tied = json(&out.join("evaluation-refined-front-ties-by-index/metrics.json"));
    assert_eq!(common::at(&tied, "perception"), "ties-by-index");
    assert!(
        stdout.contains("Evaluation laps (collisions) under each reading of the perception"),
        "{stdout}"
    );
    assert!(
        h.contains(
            &"The evaluation suite under each reading of the perception (simulate --perception)"
        ),
        "{h:?}"
    );
    assert!(
        stdout.contains(&format!("Robustness on the evaluation suite ({maps} maps never used to choose anything, 1 run each;")),
        "{stdout}"
    );
    assert!(
        stdout.contains("the passes end after pass 1 of 2: it kept its input"),
        "{stdout}"
    );
    assert!(
        !stdout.contains("runs each") && !stderr.contains("two passes"),
        "{stdout}{stderr}"
    );
}
