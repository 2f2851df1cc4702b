use super::*;
use crate::config::Config;
use crate::fitness::EvaluatorKind;
use crate::fitness::tests::small_config;
use crate::irl::rounds::InProcess;
use crate::problem::toy::Toy;
use crate::problem::{ExampleSet, Problem, Role, Variable};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The small wall-following grid at a δ that needs a dozen or more rules.
fn small() -> Config {
    let mut c = small_config();
    c.delta = 0.5;
    c
}

fn toy_config(islands: usize) -> Config {
    let mut c = small_config();
    c.delta = 1.0;
    c.ga.population = 40;
    c.ga.generations = 30;
    c.islands.count = islands;
    c.islands.migration_interval = 5;
    c.islands.migrants = 2;
    c
}

fn learn_all<P: Problem + Clone + Send + Sync + 'static>(
    p: &P,
    c: &Config,
    kind: EvaluatorKind,
) -> LearnState {
    let eval = Evaluator::build(p.clone(), c.delta, kind).unwrap();
    let mut l = Learner::new(&eval, InProcess::new(&eval, c));
    assert_eq!(l.run(|_| Ok(())).unwrap(), Stop::Complete);
    l.into_state()
}

#[test]
fn toy_learns_its_known_two_rule_base() {
    let t = Toy::new();
    let s = learn_all(&t, &toy_config(1), EvaluatorKind::Grid);
    assert_eq!(s.rules.len(), 2, "{:?}", s.rules);
    let eval = Evaluator::build(t.clone(), 1.0, EvaluatorKind::Grid).unwrap();
    let mut rules: Vec<(Vec<u16>, u16)> = s
        .rules
        .iter()
        .map(|r| {
            (
                r.genes[..4].to_vec(),
                eval.layout().output_index(&r.genes, 0),
            )
        })
        .collect();
    rules.sort();
    // x in [0, 0.4] -> u = 0.5 (index 6); x in [0.5, 1] -> u = -0.5 (index 2); y ignored.
    assert_eq!(rules, vec![(vec![0, 4, 0, 4], 6), (vec![5, 10, 0, 4], 2)]);
}

#[test]
fn every_committed_rule_is_valid_and_covers_something_new() {
    let p = small().problem();
    let c = small();
    let eval = Evaluator::build(p.clone(), c.delta, EvaluatorKind::Grid).unwrap();
    let mut l = Learner::new(&eval, InProcess::new(&eval, &c));
    let mut before = l.state().covered.clone();
    while l.stopped().is_none() {
        let view = eval.view(&before);
        let rule = l.step().unwrap().clone();
        let f = eval.fitness(&view, &rule.genes);
        assert!(f.valid && f.ff > 0 && f.ff == rule.ff, "{rule:?} {f:?}");
        let now = &l.state().covered;
        assert_eq!(now.covered(), before.covered() + rule.ff as usize);
        assert!((0..now.len()).all(|i| !before.is_covered(i) || now.is_covered(i)));
        before = now.clone();
    }
}

#[test]
fn same_seed_same_rules_whatever_the_thread_count() {
    let p = small().problem();
    let mut c = small();
    c.islands.count = 3;
    c.islands.migration_interval = 7;
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| learn_all(&p, &c, EvaluatorKind::Grid))
    };
    let one = run(1);
    assert_eq!(one, run(3));
    // Islands matter: a different K gives a different (still complete) run.
    c.islands.count = 1;
    let k1 = learn_all(&p, &c, EvaluatorKind::Grid);
    assert_ne!(one.rules, k1.rules);
}

#[test]
fn grid_and_scan_learn_the_same_rule_base() {
    let p = small().problem();
    let mut c = small();
    c.islands.count = 2;
    let g = learn_all(&p, &c, EvaluatorKind::Grid);
    let s = learn_all(&p, &c, EvaluatorKind::Scan);
    assert!(g.rules.len() > 3);
    assert_eq!(g, s);
}

#[test]
fn resume_gives_the_uninterrupted_result() {
    let p = small().problem();
    let c = small();
    let eval = Evaluator::build(p.clone(), c.delta, EvaluatorKind::Grid).unwrap();
    let full = learn_all(&p, &c, EvaluatorKind::Grid);
    let mut first = Learner::new(&eval, InProcess::new(&eval, &c)).max_rules(Some(3));
    assert_eq!(first.run(|_| Ok(())).unwrap(), Stop::MaxRules);
    let saved = first.into_state();
    assert_eq!(saved.rules.len(), 3);
    let mut second = Learner::resume(&eval, InProcess::new(&eval, &c), saved).unwrap();
    assert_eq!(second.run(|_| Ok(())).unwrap(), Stop::Complete);
    assert_eq!(second.into_state(), full);
}

#[test]
fn resume_rejects_foreign_state() {
    let p = small().problem();
    let c = small();
    let eval = Evaluator::build(p.clone(), c.delta, EvaluatorKind::Grid).unwrap();
    let err = Learner::resume(&eval, InProcess::new(&eval, &c), LearnState::new(5)).unwrap_err();
    assert!(matches!(err, IrlError::Mismatch(_)));
}

/// A problem with arbitrary scores, for termination on any input.
#[derive(Debug, Clone)]
struct TableProblem {
    inputs: Vec<Variable>,
    outputs: Vec<Variable>,
    examples: ExampleSet,
    scores: Vec<f64>,
    n_actions: usize,
}

impl TableProblem {
    fn random(rng: &mut Xoshiro256PlusPlus) -> Self {
        let v = |name: &str, role, steps: u16| Variable {
            name: name.into(),
            role,
            lower: 0.0,
            upper: f64::from(steps - 1),
            precision: 1.0,
            unit: String::new(),
        };
        let n_in = rng.random_range(1..=3);
        let inputs: Vec<Variable> = (0..n_in)
            .map(|j| v(&format!("x{j}"), Role::Input, rng.random_range(2..6)))
            .collect();
        let outputs = vec![v("u", Role::Output, rng.random_range(1..5))];
        let examples = ExampleSet::full_grid(&inputs);
        let n_actions = outputs[0].steps();
        // Some scores 0 everywhere for an example, some ties, some random.
        let scores = (0..examples.len() * n_actions)
            .map(|_| match rng.random_range(0..4) {
                0 => 0.0,
                1 => 1.0,
                _ => rng.random::<f64>(),
            })
            .collect();
        Self {
            inputs,
            outputs,
            examples,
            scores,
            n_actions,
        }
    }
}

impl Problem for TableProblem {
    fn name(&self) -> &str {
        "table"
    }
    fn inputs(&self) -> &[Variable] {
        &self.inputs
    }
    fn outputs(&self) -> &[Variable] {
        &self.outputs
    }
    fn examples(&self) -> &ExampleSet {
        &self.examples
    }
    fn score(&self, inputs: &[f64], outputs: &[f64]) -> f64 {
        let mut l = 0usize;
        for (x, v) in inputs.iter().zip(&self.inputs) {
            l = l * v.steps() + *x as usize;
        }
        self.scores[l * self.n_actions + outputs[0] as usize]
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// The IRL loop terminates with every example covered on any problem and
    /// any GA setting, elitism 0 included.
    #[test]
    fn irl_terminates_on_every_input(seed in any::<u64>()) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let p = TableProblem::random(&mut rng);
        let mut c = small_config();
        c.seed = seed;
        c.delta = rng.random_range(0.01..=1.0);
        c.ga.population = rng.random_range(2..12);
        c.ga.generations = rng.random_range(1..5);
        c.ga.elitism = rng.random_range(0..2usize).min(c.ga.population - 1);
        c.ga.crossover_probability = rng.random::<f64>();
        c.ga.mutation_probability = rng.random::<f64>();
        c.islands.count = rng.random_range(1..4);
        c.islands.migration_interval = 1;
        c.islands.migrants = rng.random_range(0..2);
        let kind = if seed % 2 == 0 { EvaluatorKind::Grid } else { EvaluatorKind::Scan };
        let eval = Evaluator::build(p.clone(), c.delta, kind).unwrap();
        let mut l = Learner::new(&eval, InProcess::new(&eval, &c));
        let mut rounds = 0usize;
        let stop = l.run(|_| { rounds += 1; Ok(()) }).unwrap();
        prop_assert_eq!(stop, Stop::Complete);
        prop_assert!(rounds <= eval.examples().len());
        prop_assert!(l.state().covered.is_complete());
    }
}

/// A checkpointed run writes, after its last rule, the state it ends
/// with, whatever its interval; heard after every rule; its wall time
/// counts the invocations before; and a run that resumes from its
/// checkpoint at any rule ends with the same state.
#[test]
fn a_checkpointed_run_leaves_its_last_state_and_resumes_to_the_same_one() {
    use crate::irl::checkpoint::Checkpoint;
    use crate::irl::run::CheckpointedRun;
    let c = small();
    let eval = Evaluator::build(c.problem(), c.delta, EvaluatorKind::Grid).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("checkpoint.bin");
    let whole = learn_all(&c.problem(), &c, EvaluatorKind::Grid);
    assert!(whole.rules.len() >= 3, "{} rules", whole.rules.len());
    for interval_s in [0.0, 3600.0] {
        let run = CheckpointedRun {
            config: &c,
            path: &path,
            interval: std::time::Duration::from_secs_f64(interval_s),
            prior_wall_s: 5.0,
        };
        // Two rules, then stopped by the rule limit.
        let learner = Learner::new(&eval, InProcess::new(&eval, &c)).max_rules(Some(2));
        let mut heard = 0;
        let first = run.run(learner, |_| heard += 1);
        assert_eq!(first.stop.unwrap(), Stop::MaxRules);
        assert_eq!(heard, 2);
        assert!(first.wall_s >= 5.0);
        let cp = Checkpoint::load(&path).unwrap();
        assert_eq!(cp.state, first.state, "interval {interval_s} s");
        assert!(cp.learn_wall_s >= 5.0);
        // Resumed from it, to the end: the uninterrupted run's state.
        let resumed = Learner::resume(&eval, InProcess::new(&eval, &c), cp.state).unwrap();
        let end = run.run(resumed, |_| {});
        assert_eq!(end.stop.unwrap(), Stop::Complete);
        assert_eq!(end.state, whole);
        assert_eq!(Checkpoint::load(&path).unwrap().state, whole);
    }
}
