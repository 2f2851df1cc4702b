//! This build's farm and learning rounds against another build's, in one
//! run: `FUZZY_IRL_BASE_BIN=/path/to/other/fuzzy-irl cargo bench --bench
//! farm_compare` (each build uses its own `fuzzy-irl-worker`, found
//! beside it). Rows, each [`PAIRS`] pairs run back to back, which build
//! goes first alternating, so a slow minute slows both runs of a pair;
//! the ratio this / baseline per pair, its median and range:
//! - `learn messaging`: the embedded configuration, 2 workers of one
//!   thread, 2 islands, `learn.json`'s `messaging_s_per_round` (ms);
//! - `refine`: the rules `learn` gives, `--generations 3`, 2 workers of
//!   one thread, `refine.json`'s `wall_s`;
//! - `study`: 4 points (δ 0.3, 0.5, 0.7, 0.9; one seed; 2 runs each in a,
//!   b, c), 2 workers of one thread, the whole process's wall time.
//!
//! Both builds must give the same bytes: each pair's `rules.json` (and
//! `study.json`'s points but their learning times) are compared.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const BIN: &str = env!("CARGO_BIN_EXE_fuzzy-irl");

/// Pairs of runs per row.
const PAIRS: usize = 5;

/// Runs `c` to success; its wall time, s.
fn timed(mut c: Command) -> f64 {
    let t = Instant::now();
    let o = c.output().expect("fuzzy-irl runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    t.elapsed().as_secs_f64()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).expect("the report")).expect("JSON")
}

/// One measurement of `row` with the build `bin` into `out`.
fn measure(row: &str, bin: &str, out: &Path, rules: &Path, study: &Path) -> f64 {
    let _ = std::fs::remove_dir_all(out);
    let mut c = Command::new(bin);
    let workers = ["--workers", "2", "--threads", "1"];
    match row {
        "learn messaging" => {
            c.args(["learn", "--quiet", "--islands", "2", "--out"])
                .arg(out)
                .args(workers);
            timed(c);
            1e3 * json(&out.join("learn.json"))["messaging_s_per_round"]
                .as_f64()
                .unwrap_or(f64::NAN)
        }
        "refine" => {
            c.args(["refine", "--quiet", "--generations", "3", "--rules"])
                .arg(rules)
                .arg("--out")
                .arg(out)
                .args(workers);
            timed(c);
            json(&out.join("refine.json"))["wall_s"]
                .as_f64()
                .unwrap_or(f64::NAN)
        }
        _ => {
            c.args(["study", "--quiet", "--study"])
                .arg(study)
                .arg("--out")
                .arg(out)
                .args(workers);
            timed(c)
        }
    }
}

/// What must be the same bytes in both builds' outputs of `row`.
fn result_of(row: &str, out: &Path) -> Vec<u8> {
    match row {
        "study" => {
            let mut s = json(&out.join("study.json"));
            for p in s["points"].as_array_mut().into_iter().flatten() {
                p["learn_wall_s"] = serde_json::Value::Null;
            }
            s["points"].to_string().into_bytes()
        }
        _ => std::fs::read(out.join("rules.json")).expect("rules.json"),
    }
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn main() {
    let Ok(baseline) = std::env::var("FUZZY_IRL_BASE_BIN") else {
        println!("farm_compare: set FUZZY_IRL_BASE_BIN to another build's fuzzy-irl");
        return;
    };
    let dir: PathBuf =
        std::env::temp_dir().join(format!("fuzzy-irl-farmcompare-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let study = dir.join("study.toml");
    std::fs::write(
        &study,
        "deltas = [0.3, 0.5, 0.7, 0.9]\nseeds = 1\nruns_per_env = 2\n",
    )
    .expect("study file");
    let learned = dir.join("learned");
    let mut learn = Command::new(BIN);
    learn.args(["learn", "--quiet", "--out"]).arg(&learned);
    timed(learn);
    let rules = learned.join("rules.json");
    println!("| row | this build | baseline | ratio (median) | ratios |");
    // Units: ms per round for messaging, s for the others.
    println!("|---|---|---|---|---|");
    for row in ["learn messaging", "refine", "study"] {
        let (mut this, mut base, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
        for pair in 0..PAIRS {
            let (a, b) = (dir.join("this"), dir.join("base"));
            let order = if pair % 2 == 0 {
                [(BIN, &a), (baseline.as_str(), &b)]
            } else {
                [(baseline.as_str(), &b), (BIN, &a)]
            };
            let mut got = [0.0; 2];
            for (bin, out) in order {
                let x = measure(row, bin, out, &rules, &study);
                got[usize::from(bin != BIN)] = x;
            }
            assert_eq!(
                result_of(row, &a),
                result_of(row, &b),
                "{row}: the two builds' results differ"
            );
            this.push(got[0]);
            base.push(got[1]);
            ratios.push(got[0] / got[1]);
        }
        let shown: Vec<String> = ratios.iter().map(|r| format!("{r:.3}")).collect();
        println!(
            "| {row} | {:.3} | {:.3} | {:.3} | {} |",
            median(this),
            median(base),
            median(ratios.clone()),
            shown.join(", ")
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
