//! The speed table of issue 11, in one run on this machine:
//!
//! * the `grid` evaluator alone: rule evaluations per second on a real GA
//!   population (one island of the paper's GA after 25 generations), one
//!   thread, median of 7 timings;
//! * whole `learn` processes of the paper's GA (one island) at δ = 0.06,
//!   0.2 and 0.9: process wall time, the learning rounds' cost per rule
//!   evaluation and its ratio to the evaluator alone, the score-table
//!   precompute (`precompute_s`, every core and one thread), and peak RSS;
//!   median of three runs.
//!
//! With `FUZZY_IRL_BASE_BIN=/path/to/an/older/fuzzy-irl` the same runs are
//! made with that binary too, alternating with this one, and the table
//! gives the ratios (older / this). The build before issue 11 is commit
//! d06cdb5: `git worktree add /tmp/base d06cdb5 && (cd /tmp/base &&
//! cargo build --release)`, then
//! `FUZZY_IRL_BASE_BIN=/tmp/base/target/release/fuzzy-irl cargo bench --bench speed`.
//!
//! Worker scaling (1 against 2 workers, `scan` and `grid`, processes against
//! in-process) is `cargo bench --bench scaling`.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use fuzzy_irl::ga::{Island, island_rng};
use fuzzy_irl::{Config, CoverageMask, Evaluator, EvaluatorKind};
use std::hint::black_box;

const BIN: &str = env!("CARGO_BIN_EXE_fuzzy-irl");

/// What one `learn` process reported.
#[derive(Debug, Clone, Copy)]
struct Run {
    process_s: f64,
    rounds_s: f64,
    precompute_s: f64,
    evaluations: f64,
    peak_rss_mb: f64,
}

fn learn(bin: &str, out: &Path, delta: f64, threads: Option<u32>) -> Run {
    let mut c = Command::new(bin);
    c.args(["learn", "--quiet", "--islands", "1", "--seed", "1"])
        .args(["--delta", &delta.to_string()])
        .arg("--out")
        .arg(out);
    if let Some(t) = threads {
        c.args(["--threads", &t.to_string()]);
    }
    let t0 = Instant::now();
    let status = c.status().expect("the binary runs");
    let process_s = t0.elapsed().as_secs_f64();
    assert!(status.success(), "{bin} learn --delta {delta} failed");
    let text = std::fs::read_to_string(out.join("learn.json")).expect("learn.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("learn.json is JSON");
    let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    Run {
        process_s,
        rounds_s: f("wall_s"),
        precompute_s: f("precompute_s"),
        evaluations: f("rule_evaluations"),
        peak_rss_mb: f("peak_rss_bytes") / 1e6,
    }
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Median per field of `n` runs of each binary, alternating.
fn learn_median(bins: &[&str], out: &Path, delta: f64, threads: Option<u32>, n: usize) -> Vec<Run> {
    let mut runs: Vec<Vec<Run>> = vec![Vec::new(); bins.len()];
    for _ in 0..n {
        for (b, bin) in bins.iter().enumerate() {
            runs[b].push(learn(bin, out, delta, threads));
        }
    }
    runs.into_iter()
        .map(|rs| {
            let m = |f: fn(&Run) -> f64| median(rs.iter().map(f).collect());
            Run {
                process_s: m(|r| r.process_s),
                rounds_s: m(|r| r.rounds_s),
                precompute_s: m(|r| r.precompute_s),
                evaluations: m(|r| r.evaluations),
                peak_rss_mb: m(|r| r.peak_rss_mb),
            }
        })
        .collect()
}

/// Nanoseconds per `grid` evaluation of a GA population, one thread.
fn evaluator_alone_ns() -> f64 {
    let config = Config::embedded_default().expect("embedded config");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let eval = pool
        .install(|| Evaluator::build(config.problem(), config.delta, EvaluatorKind::Grid))
        .expect("evaluator");
    let mut covered = CoverageMask::new(eval.examples().len());
    for l in (0..covered.len()).step_by(3) {
        covered.cover(l);
    }
    let view = eval.view(&covered);
    let mut isl = Island::new(&eval, &view, &config.ga, island_rng(1, 0, 0));
    for _ in 0..25 {
        isl.step();
    }
    let genomes: Vec<Vec<u16>> = isl.genomes().map(<[u16]>::to_vec).collect();
    let reps = 2000;
    let timings: Vec<f64> = (0..7)
        .map(|_| {
            let t = Instant::now();
            let mut acc = 0u32;
            for _ in 0..reps {
                for g in &genomes {
                    acc = acc.wrapping_add(eval.fitness(&view, black_box(g)).ff);
                }
            }
            black_box(acc);
            t.elapsed().as_secs_f64() * 1e9 / (reps * genomes.len()) as f64
        })
        .collect();
    median(timings)
}

fn main() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let base = std::env::var("FUZZY_IRL_BASE_BIN").ok();
    let mut bins = vec![BIN];
    if let Some(b) = &base {
        bins.push(b.as_str());
    }
    let alone_ns = evaluator_alone_ns();
    println!(
        "grid evaluator alone (GA population, 1 thread): {alone_ns:.1} ns per evaluation, {:.1} M evaluations/s",
        1e3 / alone_ns
    );
    println!();
    println!(
        "whole `learn` (paper's GA, 1 island, seed 1), median of 3; ratio = whole-run cost per evaluation / evaluator alone"
    );
    println!(
        "{:<7} {:>10} {:>10} {:>9} {:>8} {:>13} {:>13} {:>8}{}",
        "delta",
        "process s",
        "rounds s",
        "ns/eval",
        "ratio",
        "precompute s",
        "(1 thread) s",
        "RSS MB",
        if base.is_some() {
            "   older: process s, precompute s, RSS MB; speedup"
        } else {
            ""
        }
    );
    for delta in [0.06, 0.2, 0.9] {
        let all = learn_median(&bins, &out, delta, None, 3);
        let one = learn_median(&bins, &out, delta, Some(1), 1);
        let r = all[0];
        let ns = r.rounds_s * 1e9 / r.evaluations;
        let mut line = format!(
            "{:<7} {:>10.2} {:>10.2} {:>9.0} {:>8.1} {:>13.3} {:>13.3} {:>8.0}",
            delta,
            r.process_s,
            r.rounds_s,
            ns,
            ns / alone_ns,
            r.precompute_s,
            one[0].precompute_s,
            r.peak_rss_mb
        );
        if let (Some(o), Some(o1)) = (all.get(1), one.get(1)) {
            line += &format!(
                "   {:.2}, {:.3} ({:.3} on 1 thread), {:.0}; process {:.1}x, precompute {:.1}x ({:.1}x on 1 thread)",
                o.process_s,
                o.precompute_s,
                o1.precompute_s,
                o.peak_rss_mb,
                o.process_s / r.process_s,
                o.precompute_s / r.precompute_s,
                o1.precompute_s / one[0].precompute_s
            );
        }
        println!("{line}");
    }
}
