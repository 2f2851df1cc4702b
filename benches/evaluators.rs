//! Rule evaluations per second of the `grid` and `scan` evaluators on the
//! paper's grid (27,360 examples, 697 actions), single thread.
//!
//! `cargo bench --bench evaluators`; the figure is criterion's throughput
//! (elements = rule evaluations).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use fuzzy_irl::ga::{Island, island_rng};
use fuzzy_irl::{Config, CoverageMask, Evaluator, EvaluatorKind};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::hint::black_box;

/// The population of a real GA round: one island of the paper's GA after
/// 25 generations, against a mask with every third example covered.
fn ga_population(eval: &Evaluator, config: &Config, covered: &CoverageMask) -> Vec<Vec<u16>> {
    let view = eval.view(covered);
    let mut isl = Island::new(eval, &view, &config.ga, island_rng(1, 0, 0));
    for _ in 0..25 {
        isl.step();
    }
    isl.genomes().map(<[u16]>::to_vec).collect()
}

/// Random genomes: seed rules of random examples grown by random mutations,
/// so their actions are spread over the whole action grid (cold caches).
fn random_population(eval: &Evaluator, n: usize) -> Vec<Vec<u16>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let layout = eval.layout();
    (0..n)
        .map(|_| {
            let l = rng.random_range(0..eval.examples().len());
            let mut g = eval.seed_genome(l);
            for _ in 0..rng.random_range(0..12) {
                for (i, gene) in g.iter_mut().enumerate() {
                    if rng.random_bool(0.4) {
                        *gene = match rng.random_range(0..2) {
                            0 => gene.saturating_sub(1),
                            _ => (*gene + 1).min(layout.max_index(i)),
                        };
                    }
                }
                layout.repair(&mut g);
            }
            g
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let config = Config::embedded_default().expect("embedded config");
    let problem = config.problem();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut group = c.benchmark_group("rule_evaluation");
    for kind in [EvaluatorKind::Grid, EvaluatorKind::Scan] {
        let eval = pool
            .install(|| Evaluator::build(problem.clone(), config.delta, kind))
            .expect("evaluator");
        let mut covered = CoverageMask::new(eval.examples().len());
        for l in (0..covered.len()).step_by(3) {
            covered.cover(l);
        }
        let view = eval.view(&covered);
        let n = if kind == EvaluatorKind::Grid {
            4096
        } else {
            64
        };
        let sets = [
            ("ga_population", ga_population(&eval, &config, &covered)),
            ("random_rules", random_population(&eval, n)),
        ];
        for (name, genomes) in &sets {
            let genomes = if kind == EvaluatorKind::Grid {
                genomes.clone()
            } else {
                genomes[..64].to_vec()
            };
            group.throughput(Throughput::Elements(genomes.len() as u64));
            group.bench_with_input(
                BenchmarkId::new(format!("fitness/{name}"), kind),
                &genomes,
                |b, gs| {
                    b.iter(|| {
                        let mut acc = 0u32;
                        for g in gs {
                            acc = acc.wrapping_add(eval.fitness(&view, black_box(g)).ff);
                        }
                        acc
                    })
                },
            );
        }
        let genomes = &sets[1].1;
        let genomes = &genomes[..if kind == EvaluatorKind::Grid { n } else { 64 }];
        group.throughput(Throughput::Elements(genomes.len() as u64));
        group.bench_with_input(
            BenchmarkId::new("asf/random_rules", kind),
            genomes,
            |b, gs| b.iter(|| gs.iter().map(|g| eval.asf(black_box(g))).sum::<f64>()),
        );
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
