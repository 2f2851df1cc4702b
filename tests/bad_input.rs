//! The whole bad-input surface in one table (issue 13): malformed
//! configurations, study files, maps, rule files, checkpoints, CSV rows and
//! flags, each with its expected outcome. Every case must exit 2 (a usage
//! or input error) with a message naming the file or flag and what was
//! expected, write nothing, and never panic or hang; inputs beyond the
//! documented limits are refused with a message naming the limit.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

mod common;
// The learner configurations' cases.
#[path = "bad_input/configs.rs"]
mod configs;

use common::{BIN, small, small_rules};

/// One malformed input: a file to write (name, content), the command
/// line (`{F}` stands for that file, `{D}` for the scratch folder, `{R}`
/// for a good rules file, `{O}` for an output folder that must stay
/// unwritten), and what the message must contain.
struct Case {
    what: &'static str,
    file: (&'static str, Content),
    args: &'static [&'static str],
    needles: &'static [&'static str],
}

/// A file's content, made when the case runs.
enum Content {
    None,
    Text(String),
    Bytes(Vec<u8>),
}

fn small_config() -> String {
    std::fs::read_to_string(small()).expect("tests/data/small.toml")
}

fn config_with(old: &str, new: &str) -> Content {
    let text = small_config();
    assert!(text.contains(old), "the small config lacks {old:?}");
    Content::Text(text.replacen(old, new, 1))
}

const MAP: &str = "name = \"m\"\nmax_time_s = 60.0\n[start]\nx_m = 1.0\ny_m = 0.6\nheading_deg = 0.0\n[[wall]]\npoints_m = [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]]\nclosed = true\n";

fn map_with(old: &str, new: &str) -> Content {
    assert!(MAP.contains(old), "the map lacks {old:?}");
    Content::Text(MAP.replacen(old, new, 1))
}

fn rules_json(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("learn/rules.json")).expect("rules")
}

fn cases(dir: &Path) -> Vec<Case> {
    let rules = rules_json(dir);
    let rules_with = |old: &str, new: &str| {
        assert!(rules.contains(old), "rules.json lacks {old:?}");
        Content::Text(rules.replacen(old, new, 1))
    };
    let checkpoint = std::fs::read(dir.join("learn/checkpoint.bin")).expect("checkpoint");
    let one_rule = {
        let v: serde_json::Value = serde_json::from_str(&rules).expect("json");
        serde_json::to_string(&v["rules"][0]).expect("a rule")
    };
    let million_rules = {
        let mut s = rules.clone();
        let at = s.find("\"rules\": [").expect("rules key") + "\"rules\": [".len();
        let extra = format!("{one_rule},").repeat(400_000);
        s.insert_str(at, &extra);
        s
    };
    let million_walls = {
        let pts: Vec<String> = (0..1_000_000)
            .map(|i| format!("[{}.0, {}.0]", i % 1000, i / 1000))
            .collect();
        MAP.replacen(
            "points_m = [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]]",
            &format!("points_m = [{}]", pts.join(", ")),
            1,
        )
    };
    let long_line = format!("RD,DQ,orientation,LV\n{}\n", "1".repeat(100 << 20));
    let c = |what, file, args, needles| Case {
        what,
        file,
        args,
        needles,
    };
    use Content::{Bytes, None, Text};
    let mut all = configs::cases();
    all.extend(vec![
        // Study files.
        c(
            "study without deltas",
            (
                "s.toml",
                Text("deltas = []\nseeds = 1\nruns_per_env = 1\n".into()),
            ),
            &["study", "--study", "{F}", "--out", "{O}"],
            &["s.toml", "deltas"],
        ),
        c(
            "study delta 2",
            (
                "s.toml",
                Text("deltas = [2.0]\nseeds = 1\nruns_per_env = 1\n".into()),
            ),
            &["study", "--study", "{F}", "--out", "{O}"],
            &["s.toml", "delta"],
        ),
        c(
            "study runs 0",
            (
                "s.toml",
                Text("deltas = [0.5]\nseeds = 1\nruns_per_env = 0\n".into()),
            ),
            &["study", "--study", "{F}", "--out", "{O}"],
            &["s.toml", "runs_per_env"],
        ),
        c(
            "study seeds a float",
            (
                "s.toml",
                Text("deltas = [0.5]\nseeds = 1.5\nruns_per_env = 1\n".into()),
            ),
            &["study", "--study", "{F}", "--out", "{O}"],
            &["s.toml", "seeds"],
        ),
        // Maps.
        c(
            "empty map",
            ("m.toml", Text(String::new())),
            &["simulate", "--baseline", "--env", "{F}", "--out", "{O}"],
            &["m.toml"],
        ),
        c(
            "map with a one-point wall",
            (
                "m.toml",
                map_with(
                    "[[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]]",
                    "[[0.0, 0.0]]",
                ),
            ),
            &["simulate", "--baseline", "--env", "{F}", "--out", "{O}"],
            &["m.toml", "wall[0]"],
        ),
        c(
            "map point with three coordinates",
            ("m.toml", map_with("[4.0, 0.0]", "[4.0, 0.0, 1.0]")),
            &["simulate", "--baseline", "--env", "{F}", "--out", "{O}"],
            &["m.toml", "3 coordinates"],
        ),
        c(
            "map point NaN",
            ("m.toml", map_with("[4.0, 0.0]", "[nan, 0.0]")),
            &["simulate", "--baseline", "--env", "{F}", "--out", "{O}"],
            &["m.toml", "wall[0]"],
        ),
        c(
            "map time negative",
            ("m.toml", map_with("max_time_s = 60.0", "max_time_s = -1.0")),
            &["simulate", "--baseline", "--env", "{F}", "--out", "{O}"],
            &["m.toml", "max_time_s"],
        ),
        c(
            "map time of a century",
            (
                "m.toml",
                map_with("max_time_s = 60.0", "max_time_s = 3.2e9"),
            ),
            &["simulate", "--baseline", "--env", "{F}", "--out", "{O}"],
            &["m.toml", "max_time_s", "86400"],
        ),
        c(
            "map start inside a wall",
            ("m.toml", map_with("y_m = 0.6", "y_m = 0.1")),
            &["simulate", "--baseline", "--env", "{F}", "--out", "{O}"],
            &["m.toml", "start"],
        ),
        c(
            "map with a bad name",
            ("m.toml", map_with("name = \"m\"", "name = \"../x\"")),
            &["simulate", "--baseline", "--env", "{F}", "--out", "{O}"],
            &["m.toml", "name"],
        ),
        c(
            "map with a million wall points",
            ("m.toml", Text(million_walls)),
            &["simulate", "--baseline", "--env", "{F}", "--out", "{O}"],
            &["m.toml", "4 MiB limit"],
        ),
        c(
            "empty suite folder",
            ("suite/.keep", Text(String::new())),
            &[
                "simulate",
                "--baseline",
                "--suite",
                "{D}/suite",
                "--out",
                "{O}",
            ],
            &["suite", "no .toml"],
        ),
        c(
            "a suite that is neither a name nor a folder",
            ("unused", None),
            &[
                "simulate",
                "--baseline",
                "--suite",
                "holdout",
                "--out",
                "{O}",
            ],
            &[
                "holdout",
                "expected a suite name (training, evaluation, validation;",
            ],
        ),
        // Rule files.
        c(
            "empty rules",
            ("r.json", Text(String::new())),
            &["simulate", "--rules", "{F}", "--out", "{O}"],
            &["r.json", "not a fuzzy-irl rules file"],
        ),
        c(
            "truncated rules",
            ("r.json", Text(rules[..rules.len() / 2].to_string())),
            &["simulate", "--rules", "{F}", "--out", "{O}"],
            &["r.json", "not a fuzzy-irl rules file"],
        ),
        c(
            "rules of another format",
            (
                "r.json",
                rules_with("fuzzy-irl/rules/1", "fuzzy-irl/rules/0"),
            ),
            &["simulate", "--rules", "{F}", "--out", "{O}"],
            &["r.json", "format"],
        ),
        c(
            "rules with an infinite number",
            ("r.json", rules_with("\"a\": ", "\"a\": 1e999, \"x\": ")),
            &["simulate", "--rules", "{F}", "--out", "{O}"],
            &["r.json"],
        ),
        c(
            "rules whose inputs are not its configuration's",
            ("r.json", rules_with("\"upper\": 3.0,", "\"upper\": 3.6,")),
            &["simulate", "--rules", "{F}", "--out", "{O}"],
            &["r.json", "variables", "own `config`"],
        ),
        c(
            "rules with a shoulder outside the universe",
            ("r.json", rules_with("\"b\": ", "\"b\": -99.0, \"_b\": ")),
            &["simulate", "--rules", "{F}", "--out", "{O}"],
            &["r.json"],
        ),
        c(
            "rules over 64 MiB (400,000 extra rules)",
            ("r.json", Text(million_rules)),
            &["simulate", "--rules", "{F}", "--out", "{O}"],
            &["r.json", "64 MiB limit"],
        ),
        c(
            "rules for export, not JSON",
            ("r.json", Bytes(vec![0x00; 16])),
            &[
                "export",
                "--rules",
                "{F}",
                "--format",
                "fll",
                "--output",
                "{O}/x.fll",
            ],
            &["r.json"],
        ),
        // Checkpoints.
        c(
            "empty checkpoint",
            ("ck/checkpoint.bin", Bytes(Vec::new())),
            &["learn", "--resume", "{D}/ck"],
            &["checkpoint.bin", "not a fuzzy-irl checkpoint"],
        ),
        c(
            "truncated checkpoint",
            (
                "ck/checkpoint.bin",
                Bytes(checkpoint[..checkpoint.len() / 2].to_vec()),
            ),
            &["learn", "--resume", "{D}/ck"],
            &["checkpoint.bin", "not a fuzzy-irl checkpoint"],
        ),
        c(
            "checkpoint with trailing bytes",
            (
                "ck/checkpoint.bin",
                Bytes([checkpoint.clone(), vec![0]].concat()),
            ),
            &["learn", "--resume", "{D}/ck"],
            &["checkpoint.bin", "trailing"],
        ),
        c(
            "checkpoint claiming 2^60 rules",
            (
                "ck/checkpoint.bin",
                Bytes([&[1u8][..], &[0xfd], &(1u64 << 60).to_le_bytes()].concat()),
            ),
            &["learn", "--resume", "{D}/ck"],
            &["checkpoint.bin"],
        ),
        c(
            "refine checkpoint of garbage",
            ("rk/checkpoint.bin", Bytes(b"garbage".to_vec())),
            &["refine", "--resume", "{D}/rk"],
            &["checkpoint.bin"],
        ),
        c(
            "simulate with an unknown perception",
            ("unused", None),
            &[
                "simulate",
                "--rules",
                "{R}",
                "--perception",
                "sideways",
                "--out",
                "{O}",
            ],
            &["--perception", "ties-by-index", "sideways"],
        ),
        // eval's CSV rows.
        c(
            "rows of the wrong width",
            ("x.csv", Text("0.5,1.0\n".into())),
            &["eval", "--rules", "{R}", "--input", "{F}"],
            &["x.csv", "line 1"],
        ),
        c(
            "a row that is not a number",
            ("x.csv", Text("0.5,1.0,0,0.2\n0.5,1.0,0,abc\n".into())),
            &["eval", "--rules", "{R}", "--input", "{F}"],
            &["x.csv", "abc"],
        ),
        c(
            "a header naming no input",
            ("x.csv", Text("RD,DQ,heading,LV\n0.5,1,0,0.2\n".into())),
            &["eval", "--rules", "{R}", "--input", "{F}"],
            &["x.csv", "heading"],
        ),
        c(
            "a 100 MB line",
            ("x.csv", Text(long_line)),
            &["eval", "--rules", "{R}", "--input", "{F}"],
            &["x.csv", "line 2"],
        ),
        // Flags.
        c(
            "max rules 0",
            ("unused", None),
            &["learn", "--max-rules", "0", "--out", "{O}"],
            &["--max-rules"],
        ),
        c(
            "threads 0",
            ("unused", None),
            &["learn", "--threads", "0", "--out", "{O}"],
            &["--threads"],
        ),
        c(
            "a negative seed",
            ("unused", None),
            &["learn", "--seed=-1", "--out", "{O}"],
            &["--seed"],
        ),
        c(
            "runs 0",
            ("unused", None),
            &["simulate", "--baseline", "--runs", "0", "--out", "{O}"],
            &["--runs"],
        ),
        c(
            "refine max rules 0",
            ("unused", None),
            &[
                "refine",
                "--rules",
                "{R}",
                "--max-rules",
                "0",
                "--out",
                "{O}",
            ],
            &["--max-rules"],
        ),
        c(
            "maps count 0",
            ("unused", None),
            &[
                "maps", "generate", "--count", "0", "--seed", "1", "--out", "{O}",
            ],
            &["--count"],
        ),
        c(
            "refine evaluations 0",
            ("unused", None),
            &[
                "refine",
                "--rules",
                "{R}",
                "--evaluations",
                "0",
                "--out",
                "{O}",
            ],
            &["--evaluations"],
        ),
        c(
            "refine an unknown selection",
            ("unused", None),
            &[
                "refine",
                "--rules",
                "{R}",
                "--selection",
                "nsga",
                "--out",
                "{O}",
            ],
            &["--selection", "nsga", "pareto"],
        ),
        c(
            "refine with no restart",
            ("unused", None),
            &[
                "refine",
                "--rules",
                "{R}",
                "--restarts",
                "0",
                "--out",
                "{O}",
            ],
            &["--restarts", "1 to 64", "got 0"],
        ),
        c(
            "refine racing neither on nor off",
            ("unused", None),
            &[
                "refine",
                "--rules",
                "{R}",
                "--racing",
                "sometimes",
                "--out",
                "{O}",
            ],
            &["--racing", "sometimes", "off"],
        ),
        c("an unknown command", ("unused", None), &["lern"], &["lern"]),
        // Measured examples (issue 30).
        c(
            "examples from an unknown suite",
            ("unused", None),
            &["learn", "--examples-from", "nosuch", "--out", "{O}"],
            &["--examples-from", "nosuch"],
        ),
        c(
            "examples from an empty folder",
            ("empty/notes.txt", Text("no maps here\n".into())),
            &["learn", "--examples-from", "{D}/empty", "--out", "{O}"],
            &["--examples-from", "empty"],
        ),
        c(
            "an exploration above 1",
            (
                "c.toml",
                Text(small_config() + "\n[examples]\nfrom = \"training\"\nexploration = 2.0\n"),
            ),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "examples.exploration"],
        ),
        c(
            "a study in an environment that is not shipped",
            ("unused", None),
            &["study", "--envs", "b,d", "--out", "{O}"],
            &["--envs", "`d`", "a, b or c"],
        ),
        c(
            "a study file with no environment",
            (
                "s.toml",
                Text("deltas = [0.5]\nseeds = 1\nenvs = []\n".into()),
            ),
            &["study", "--study", "{F}", "--out", "{O}"],
            &["s.toml", "envs", "at least one"],
        ),
        c(
            "a study from examples of an unknown suite",
            ("unused", None),
            &["study", "--examples-from", "nosuch", "--out", "{O}"],
            &["--examples-from", "nosuch"],
        ),
        c(
            "an unknown conjunction",
            ("unused", None),
            &[
                "simulate",
                "--rules",
                "{R}",
                "--conjunction",
                "max",
                "--out",
                "{O}",
            ],
            &["max"],
        ),
    ]);
    all
}

/// How many cases the table holds: docs/dev/testing.md says the same
/// number (checked below).
const CASES: usize = 72;

#[test]
fn the_testing_docs_give_the_number_of_cases() {
    let page =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/dev/testing.md"))
            .expect("docs/dev/testing.md");
    let said = format!("{CASES} malformed inputs");
    assert!(
        page.contains(&said),
        "docs/dev/testing.md does not say `{said}`"
    );
}

#[test]
fn every_malformed_input_exits_2_naming_what_was_expected_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("a temp dir");
    small_rules(dir.path());
    let good = dir.path().join("learn/rules.json");
    let all = cases(dir.path());
    assert_eq!(
        all.len(),
        CASES,
        "the table's size, as docs/dev/testing.md says"
    );
    for (i, case) in all.iter().enumerate() {
        let scratch = dir.path().join(format!("case{i}"));
        std::fs::create_dir_all(&scratch).expect("mkdir");
        let file = scratch.join(case.file.0);
        if let Some(parent) = file.parent() {
            std::fs::create_dir_all(parent).expect("mkdir");
        }
        match &case.file.1 {
            Content::None => {}
            Content::Text(t) => std::fs::write(&file, t).expect("writes"),
            Content::Bytes(b) => std::fs::write(&file, b).expect("writes"),
        }
        let out = scratch.join("out");
        let fill = |a: &str| {
            a.replace("{F}", file.to_str().expect("utf-8"))
                .replace("{D}", scratch.to_str().expect("utf-8"))
                .replace("{R}", good.to_str().expect("utf-8"))
                .replace("{O}", out.to_str().expect("utf-8"))
        };
        let args: Vec<String> = case.args.iter().map(|a| fill(a)).collect();
        let child = Command::new(BIN)
            .args(&args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starts");
        let o = common::Guard(Some(child)).wait(Duration::from_secs(60));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{}: {args:?}: {err}", case.what);
        assert!(!err.contains("panicked"), "{}: {err}", case.what);
        for n in case.needles {
            assert!(
                err.contains(n),
                "{}: the message lacks `{n}`: {err}",
                case.what
            );
        }
        assert!(
            !out.exists(),
            "{}: {} was written",
            case.what,
            out.display()
        );
    }
}

/// A learning checkpoint whose state is of another configuration than the
/// one it carries (issue 43: a four-input run's rules under a five-input
/// configuration, five-input rules under a four-input one, a coverage mask
/// of another grid): `learn --resume` exits 2 naming the file and the
/// field, and leaves the folder as it was.
#[test]
fn a_checkpoint_of_another_configuration_is_refused_naming_the_field() {
    use fuzzy_irl::config::Config;
    use fuzzy_irl::coverage::CoverageMask;
    use fuzzy_irl::irl::checkpoint::Checkpoint;

    let dir = tempfile::tempdir().expect("a temp dir");
    small_rules(dir.path());
    let bytes = std::fs::read(dir.path().join("learn/checkpoint.bin")).expect("checkpoint");
    let four = Checkpoint::from_bytes(&bytes, "checkpoint.bin").expect("a good checkpoint");
    assert!(
        !four.state.rules.is_empty(),
        "the small run committed rules"
    );
    let front = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/front.toml");
    let five_config = Config::load(&front).expect("configs/front.toml");

    let mut under_five = four.clone();
    under_five.config = five_config;
    let mut five_rules = four.clone();
    for r in &mut five_rules.state.rules {
        r.genes.splice(4..4, [0, 9]);
    }
    let mut other_mask = four.clone();
    other_mask.state.rules.clear();
    other_mask.state.covered = CoverageMask::new(four.state.covered.len() + 1);

    let cases: [(&str, Checkpoint, &[&str]); 3] = [
        (
            "four-input rules under a five-input configuration",
            under_five,
            &["state.rules[0].genes", "5 inputs", "another configuration"],
        ),
        (
            "five-input rules under a four-input configuration",
            five_rules,
            &["state.rules[0].genes", "4 inputs", "got 14 genes"],
        ),
        (
            "a coverage mask of another grid",
            other_mask,
            &["state.covered", "another configuration"],
        ),
    ];
    for (i, (what, cp, needles)) in cases.into_iter().enumerate() {
        let ck = dir.path().join(format!("ck{i}"));
        std::fs::create_dir_all(&ck).expect("mkdir");
        let path = ck.join("checkpoint.bin");
        cp.save(&path).expect("writes");
        let before = std::fs::read(&path).expect("reads");
        let o = Command::new(BIN)
            .args(["learn", "--quiet", "--resume", ck.to_str().expect("utf-8")])
            .stdin(Stdio::null())
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains("checkpoint.bin"), "{what}: {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: the message lacks `{n}`: {err}");
        }
        let left: Vec<_> = std::fs::read_dir(&ck)
            .expect("lists")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(left, ["checkpoint.bin"], "{what}: something was written");
        assert_eq!(std::fs::read(&path).expect("reads"), before, "{what}");
    }
}
