//! Control steps per second of the simulator on environment (b): sonar ring
//! (16 sensors × 5 rays), perception and controller, one thread.
//!
//! `cargo bench --bench simulator`; criterion's throughput is in control
//! steps (elements) per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use fuzzy_irl::controller::FuzzyController;
use fuzzy_irl::fuzzy::Conjunction;
use fuzzy_irl::output::RulesFile;
use fuzzy_irl::sim::episode::run_episode;
use fuzzy_irl::sim::{Controller, Environment};
use fuzzy_irl::{Config, Evaluator, EvaluatorKind, InProcess, Learner, Problem};

fn learned(config: &Config) -> FuzzyController {
    let problem = config.problem();
    let eval =
        Evaluator::build(problem.clone(), config.delta, EvaluatorKind::Grid).expect("evaluator");
    let mut l = Learner::new(&eval, InProcess::new(&eval, config));
    l.run(|_| Ok(())).expect("learning");
    let s = l.into_state();
    let file = RulesFile::new(
        problem.name(),
        config,
        &eval,
        problem.inputs(),
        problem.outputs(),
        &s.rules,
        s.covered.covered(),
    );
    FuzzyController::new(file.rule_base(Conjunction::Product)).expect("wall-following rules")
}

fn bench(c: &mut Criterion) {
    let config = Config::embedded_default().expect("config");
    let envs = Environment::shipped(config.simulator.body_radius_m()).expect("environments");
    let env = &envs[1];
    let setup = config.batch_setup().run_setup(env);
    let fuzzy = learned(&config);
    let baseline = config.baseline();
    let mut group = c.benchmark_group("simulator_env_b");
    let mut run = |name: &str, make: &dyn Fn() -> Box<dyn Controller>| {
        let steps = run_episode(setup, make().as_mut(), 0, 1).metrics.steps;
        group.throughput(Throughput::Elements(steps as u64));
        group.bench_function(format!("{name}_{steps}_steps"), |b| {
            b.iter(|| run_episode(setup, make().as_mut(), 0, 1).metrics.steps)
        });
    };
    run("fuzzy", &|| Box::new(fuzzy.clone()));
    run("baseline", &|| Box::new(baseline.clone()));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
