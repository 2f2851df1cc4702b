//! A whole learning run with the paper's GA parameters (population 300,
//! 50 generations, one island) at the paper's δ = 0.06 and at the default
//! δ, and the score-table precomputation, all single thread.
//!
//! `cargo bench --bench learn`.

use criterion::{Criterion, criterion_group, criterion_main};
use fuzzy_irl::{Config, Evaluator, EvaluatorKind, InProcess, Learner};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let config = Config::embedded_default().expect("embedded config");
    let problem = config.problem();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut group = c.benchmark_group("learn");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20));
    for delta in [0.06, config.delta] {
        let mut cfg = config.clone();
        cfg.delta = delta;
        let eval = pool
            .install(|| Evaluator::build(problem.clone(), delta, EvaluatorKind::Grid))
            .expect("evaluator");
        group.bench_function(format!("paper_ga_delta_{delta}_grid_1_thread"), |b| {
            b.iter(|| {
                pool.install(|| {
                    let mut l = Learner::new(&eval, InProcess::new(&eval, &cfg));
                    l.run(|_| Ok(())).expect("run");
                    l.state().rules.len()
                })
            })
        });
    }
    group.bench_function("precompute_grid_1_thread", |b| {
        b.iter(|| {
            pool.install(|| Evaluator::build(problem.clone(), config.delta, EvaluatorKind::Grid))
                .map(|e| e.examples().len())
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
