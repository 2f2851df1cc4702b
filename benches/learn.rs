//! A whole learning run with the paper's GA parameters (population 300,
//! 50 generations, one island) at δ = 0.06 on one thread, and the score-table
//! precomputation, both single thread.
//!
//! `cargo bench --bench learn`.

use criterion::{Criterion, criterion_group, criterion_main};
use fuzzy_irl::{Config, Evaluator, EvaluatorKind, InProcess, Learner, WallFollowing};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let config = Config::embedded_default().expect("embedded config");
    let problem = WallFollowing::new(&config);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let eval = pool
        .install(|| Evaluator::build(&problem, config.delta, EvaluatorKind::Grid))
        .expect("evaluator");
    let mut group = c.benchmark_group("learn");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    group.bench_function("paper_delta_0.06_grid_1_thread", |b| {
        b.iter(|| {
            pool.install(|| {
                let mut l = Learner::new(&eval, InProcess::new(&eval, &config));
                l.run(|_| Ok(())).expect("run");
                l.state().rules.len()
            })
        })
    });
    group.bench_function("precompute_grid_1_thread", |b| {
        b.iter(|| {
            pool.install(|| Evaluator::build(&problem, config.delta, EvaluatorKind::Grid))
                .map(|e| e.examples().len())
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
