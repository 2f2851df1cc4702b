//! End-to-end tests of `fuzzy-irl export` and `fuzzy-irl eval`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_fuzzy-irl");

/// A rule base learned with the small config, shared by the tests of this
/// file (learned once per test; it takes a fraction of a second).
fn learned(dir: &Path) -> PathBuf {
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small.toml");
    let o = Command::new(BIN)
        .args(["learn", "--quiet", "--config"])
        .arg(cfg)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir.join("rules.json")
}

fn run(args: &[&str], stdin: &str) -> Output {
    let mut c = Command::new(BIN)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    c.stdin.take().unwrap().write_all(stdin.as_bytes()).unwrap();
    c.wait_with_output().unwrap()
}

#[test]
fn every_format_goes_to_stdout_or_to_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let rules = learned(&dir.path().join("l"));
    let rules = rules.to_str().unwrap();
    let n_rules = serde_json::from_slice::<serde_json::Value>(&std::fs::read(rules).unwrap())
        .unwrap()["rules"]
        .as_array()
        .unwrap()
        .len();
    for (format, marker, per_rule) in [
        ("fll", "RuleBlock: rules", "  rule: if "),
        ("fcl", "FUNCTION_BLOCK wall_following", "    RULE "),
        ("text", "Database", ". IF "),
    ] {
        let o = run(&["export", "--rules", rules, "--format", format], "");
        assert!(
            o.status.success(),
            "{format}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let text = String::from_utf8(o.stdout).unwrap();
        assert!(text.contains(marker), "{format}");
        assert_eq!(
            text.lines().filter(|l| l.contains(per_rule)).count(),
            n_rules,
            "{format}: one line per rule"
        );
        let file = dir.path().join(format!("out.{format}"));
        let o = run(
            &[
                "export",
                "--rules",
                rules,
                "--format",
                format,
                "--output",
                file.to_str().unwrap(),
            ],
            "",
        );
        assert!(o.status.success() && o.stdout.is_empty());
        assert_eq!(std::fs::read_to_string(&file).unwrap(), text);
    }
}

#[test]
fn eval_reads_csv_from_stdin_or_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let rules = learned(&dir.path().join("l"));
    let rules = rules.to_str().unwrap();
    let rows = "RD,DQ,orientation,LV\n0.5,1.2,0,0.5\n0.3,2.7,-200,0.25\n";
    let o = run(&["eval", "--rules", rules], rows);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "linear_acceleration,angular_velocity,fired");
    assert_eq!(lines.len(), 3);
    for l in &lines[1..] {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), 3);
        if f[2] == "1" {
            for y in &f[..2] {
                let y: f64 = y.parse().unwrap();
                assert!((-1.0..=1.0).contains(&y), "{l}");
            }
        } else {
            assert_eq!(&f[..2], ["0.0", "0.0"], "{l}");
        }
    }
    let input = dir.path().join("in.csv");
    std::fs::write(&input, rows).unwrap();
    let o = run(
        &["eval", "--rules", rules, "--input", input.to_str().unwrap()],
        "",
    );
    assert_eq!(String::from_utf8(o.stdout).unwrap(), out);
}

#[test]
fn bad_input_is_a_usage_error_that_says_where() {
    let dir = tempfile::tempdir().unwrap();
    let rules = learned(&dir.path().join("l"));
    let rules = rules.to_str().unwrap();
    let broken = dir.path().join("broken.json");
    std::fs::write(&broken, "{\"format\": \"something else\"}").unwrap();
    let out = dir.path().join("never.fll");
    for (args, stdin, needle) in [
        (
            vec!["export", "--rules", rules, "--format", "pdf"],
            "",
            "--format: expected fll, fcl or text, got `pdf`",
        ),
        (
            vec![
                "export",
                "--rules",
                "/nonexistent/rules.json",
                "--format",
                "fll",
            ],
            "",
            "/nonexistent/rules.json",
        ),
        (
            vec![
                "export",
                "--rules",
                broken.to_str().unwrap(),
                "--format",
                "fll",
                "--output",
                out.to_str().unwrap(),
            ],
            "",
            "broken.json",
        ),
        (
            vec![
                "export",
                "--rules",
                rules,
                "--format",
                "fll",
                "--conjunction",
                "max",
            ],
            "",
            "--conjunction",
        ),
        (
            vec!["eval", "--rules", rules],
            "0.5,1.2,0\n",
            "stdin: line 1: expected 4 comma-separated values",
        ),
        (
            vec!["eval", "--rules", rules],
            "0.5,1.2,0,0.5\n0.5,x,0,0.5\n",
            "stdin: line 2, column 2 (`DQ`)",
        ),
        (
            vec!["eval", "--rules", rules, "--input", "/nonexistent/in.csv"],
            "",
            "/nonexistent/in.csv",
        ),
    ] {
        let o = run(&args, stdin);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    assert!(!out.exists(), "a failed export wrote its output");
}
