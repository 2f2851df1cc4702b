use super::*;
use crate::config::Config;
use crate::problem::grid_values;
use crate::problem::toy::Toy;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The paper's setting on a coarser grid (840 examples, 81 actions).
pub(crate) fn small_config() -> Config {
    let mut c = Config::embedded_default().unwrap();
    for (v, p) in c
        .variables
        .iter_mut()
        .zip([0.6, 0.9, 150.0, 0.25, 0.25, 0.25])
    {
        v.precision = p;
    }
    c.validate("small").unwrap();
    c
}

fn random_genome(layout: &GenomeLayout, steps: &[usize], rng: &mut Xoshiro256PlusPlus) -> Vec<u16> {
    let mut g: Vec<u16> = (0..layout.genes())
        .map(|i| rng.random_range(0..steps[i / 2] as u16))
        .collect();
    layout.repair(&mut g);
    g
}

fn random_mask(n: usize, density: f64, rng: &mut Xoshiro256PlusPlus) -> CoverageMask {
    let mut m = CoverageMask::new(n);
    for l in 0..n {
        if rng.random_bool(density) {
            m.cover(l);
        }
    }
    m
}

fn assert_evaluators_agree<P: Problem + Clone + Send + Sync + 'static>(
    p: &P,
    delta: f64,
    seed: u64,
    trials: usize,
) {
    let grid = Evaluator::build(p.clone(), delta, EvaluatorKind::Grid).unwrap();
    let scan = Evaluator::build(p.clone(), delta, EvaluatorKind::Scan).unwrap();
    let steps: Vec<usize> = p
        .inputs()
        .iter()
        .chain(p.outputs())
        .map(|v| v.steps())
        .collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mask = random_mask(grid.examples().len(), rng.random_range(0.0..1.0), &mut rng);
    let (gv, sv) = (grid.view(&mask), scan.view(&mask));
    let mut valid = 0;
    for t in 0..trials {
        // Mix random boxes with point rules (which are often valid).
        let genes = if t % 2 == 0 {
            random_genome(grid.layout(), &steps, &mut rng)
        } else {
            let l = rng.random_range(0..grid.examples().len());
            let mut g = grid.seed_genome(l);
            for _ in 0..rng.random_range(0..4) {
                crate::ga::operators::mutate(&mut g, grid.layout(), 0.5, &mut rng);
                grid.layout().repair(&mut g);
            }
            g
        };
        let (fg, fs) = (grid.fitness(&gv, &genes), scan.fitness(&sv, &genes));
        assert_eq!(fg, fs, "genes {genes:?}");
        // Without a view, from the mask: the same answer.
        assert_eq!(grid.fitness_on(&mask, &genes), fg, "genes {genes:?}");
        assert_eq!(scan.fitness_on(&mask, &genes), fs, "genes {genes:?}");
        // The grid's box enumeration is the test of every example.
        let by_definition: Vec<usize> = (0..grid.examples().len())
            .filter(|&l| grid.layout().fires_on(&genes, grid.examples().example(l)))
            .collect();
        assert_eq!(
            grid.fired_examples(&genes),
            by_definition,
            "genes {genes:?}"
        );
        assert_eq!(
            grid.asf(&genes).to_bits(),
            scan.asf(&genes).to_bits(),
            "genes {genes:?}"
        );
        valid += usize::from(fg.valid);
    }
    assert!(
        valid > 0,
        "no valid rule among {trials} trials: the test would prove nothing"
    );
}

#[test]
fn toy_best_actions_are_the_ideal() {
    let t = Toy::new();
    let e = Evaluator::build(t.clone(), 1.0, EvaluatorKind::Grid).unwrap();
    assert_eq!(e.examples().len(), 55);
    for l in 0..55 {
        let x = t.inputs()[0].value(e.examples().example(l)[0]);
        let a = e.table().best_action[l] as u16;
        assert_eq!(t.outputs()[0].value(a), Toy::ideal(x));
        assert_eq!(e.table().max_sf[l], 1.0);
    }
}

#[test]
fn validity_and_ff_by_hand_on_the_toy() {
    let t = Toy::new();
    let e = Evaluator::build(t.clone(), 1.0, EvaluatorKind::Grid).unwrap();
    let mask = CoverageMask::new(55);
    let v = e.view(&mask);
    // x in [0, 0.4], any y, u = 0.5 (index 6): valid, covers 25.
    let left = vec![0, 4, 0, 4, 6, 6];
    assert_eq!(
        e.fitness(&v, &left),
        Fitness {
            valid: true,
            ff: 25
        }
    );
    assert_eq!(e.asf(&left), 1.0);
    // Reaching x = 0.5 makes it invalid at delta = 1.
    let wide = vec![0, 5, 0, 4, 6, 6];
    assert_eq!(
        e.fitness(&v, &wide),
        Fitness {
            valid: false,
            ff: 0
        }
    );
    // Covered examples do not count towards FF.
    let mut m = CoverageMask::new(55);
    for l in e.fired_examples(&[0, 0, 0, 4, 6, 6]) {
        m.cover(l);
    }
    assert_eq!(e.fitness(&e.view(&m), &left).ff, 20);
}

#[test]
fn low_delta_accepts_more_actions() {
    let t = Toy::new();
    let strict = Evaluator::build(t.clone(), 1.0, EvaluatorKind::Scan).unwrap();
    let lax = Evaluator::build(t.clone(), 0.05, EvaluatorKind::Scan).unwrap();
    let mask = CoverageMask::new(55);
    // u = 0.25 next to the ideal 0.5: SF 1/3.5, ratio 0.29.
    let near = vec![0, 4, 0, 4, 5, 5];
    assert!(!strict.fitness(&strict.view(&mask), &near).valid);
    assert!(lax.fitness(&lax.view(&mask), &near).valid);
}

#[test]
fn grid_refuses_example_lists() {
    let t = Toy::with_examples(&[vec![0, 0], vec![3, 2]]).unwrap();
    assert!(matches!(
        Evaluator::build(t.clone(), 0.5, EvaluatorKind::Grid),
        Err(FitnessError::NotAGrid)
    ));
    let s = Evaluator::build(t.clone(), 0.5, EvaluatorKind::Scan).unwrap();
    let v = s.view(&CoverageMask::new(2));
    assert_eq!(
        s.fitness(&v, &s.seed_genome(1)),
        Fitness { valid: true, ff: 1 }
    );
}

#[test]
fn evaluators_agree_on_the_small_wall_following_grid() {
    let p = small_config().problem();
    for (i, delta) in [0.06, 0.3, 0.9].into_iter().enumerate() {
        assert_evaluators_agree(&p, delta, 11 + i as u64, 400);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn evaluators_agree_on_random_toy_rules(seed in any::<u64>(), delta in 0.01f64..=1.0) {
        assert_evaluators_agree(&Toy::new(), delta, seed, 200);
    }
}

/// The score table and the grid tables of the paper's grid, built the
/// fast way (SF from the problem's cached situations and motions, two
/// passes, the integer rounding, a task per action), equal bit for bit a
/// construction by the definition: `Problem::score` on the grid values per
/// (example, action), `f64::round`, one cell at a time.
#[test]
fn the_paper_grid_tables_match_a_construction_by_the_definition() {
    let config = Config::embedded_default().unwrap();
    tables_match_the_definition(&config.problem(), &[config.delta], &[EvaluatorKind::Grid]);
}

/// Both evaluators' tables at δ from small to 1 (every SF key tie, an
/// example whose actions all score 0, a threshold equal to the max) on the
/// coarser grid.
#[test]
fn tables_match_the_definition_for_every_delta_and_both_evaluators() {
    tables_match_the_definition(
        &small_config().problem(),
        &[0.01, 0.06, 0.2, 0.5, 0.9, 1.0],
        &[EvaluatorKind::Grid, EvaluatorKind::Scan],
    );
}

/// The evaluators of `p` built at each of `deltas` (in parallel, from
/// 16-bit SF keys with exact ties, a task per action) equal bit for bit a
/// construction by the definition: `Problem::score` on the grid values
/// per (example, action), condition (3) one cell at a time.
fn tables_match_the_definition(p: &crate::WallFollowing, deltas: &[f64], kinds: &[EvaluatorKind]) {
    let (ex, actions) = (p.examples(), ActionGrid::new(p.outputs()));
    let n_out = p.outputs().len();
    let mut idx = vec![0u16; actions.len() * n_out];
    for (a, out) in idx.chunks_exact_mut(n_out).enumerate() {
        actions.decode(a, out);
    }
    let mut references: Vec<GridTables> = deltas
        .iter()
        .map(|_| GridTables::new(ex.dims(), actions.len()))
        .collect();
    let mut accepted: Vec<Vec<bool>> =
        vec![Vec::with_capacity(ex.len() * actions.len()); deltas.len()];
    let mut maxima = Vec::with_capacity(ex.len());
    for l in 0..ex.len() {
        let x = grid_values(p.inputs(), ex.example(l));
        let row: Vec<f64> = idx
            .chunks_exact(n_out)
            .map(|a| p.score(&x, &grid_values(p.outputs(), a)))
            .collect();
        let (mut m, mut best) = (f64::NEG_INFINITY, 0u32);
        for (a, &s) in row.iter().enumerate() {
            if s > m {
                (m, best) = (s, a as u32);
            }
        }
        maxima.push((m, best));
        for (d, &delta) in deltas.iter().enumerate() {
            for (a, &s) in row.iter().enumerate() {
                let pass = s > delta * m || s == m;
                references[d].set(a, l, pass);
                accepted[d].push(pass);
            }
        }
    }
    for (d, &delta) in deltas.iter().enumerate() {
        references[d].finish();
        for &kind in kinds {
            let eval = Evaluator::build(p.clone(), delta, kind).unwrap();
            for (l, &(m, best)) in maxima.iter().enumerate() {
                assert_eq!(eval.table().max_sf[l].to_bits(), m.to_bits(), "example {l}");
                assert_eq!(eval.table().best_action[l], best, "example {l}");
            }
            match &eval.tables {
                Tables::Grid(built) => {
                    assert!(
                        built.cells() == references[d].cells(),
                        "grid, delta {delta}"
                    );
                }
                Tables::Scan(built) => {
                    for (k, &pass) in accepted[d].iter().enumerate() {
                        let (l, a) = (k / actions.len(), k % actions.len());
                        assert_eq!(
                            built.accepts(a, l),
                            pass,
                            "scan, delta {delta}, example {l}, action {a}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn a_tables_file_maps_to_the_same_evaluator_and_a_foreign_one_is_refused() {
    let config = small_config();
    let dir = tempfile::tempdir().unwrap();
    for (kind, sent) in [
        (EvaluatorKind::Grid, false),
        (EvaluatorKind::Scan, false),
        (EvaluatorKind::Grid, true),
        (EvaluatorKind::Scan, true),
    ] {
        let built = Evaluator::build(config.problem(), config.delta, kind).unwrap();
        let path = dir.path().join(format!("{kind}.tables"));
        built.write_tables_file(&path, 42).unwrap();
        let file_bytes = std::fs::read(&path).unwrap();
        // The bytes a coordinator sends are the file's; received at an odd
        // address (a buffer need not be aligned), they read the same.
        let sent_bytes = built.tables_bytes(42, usize::MAX).unwrap();
        assert_eq!(sent_bytes, file_bytes);
        assert!(built.tables_bytes(42, file_bytes.len() - 1).is_none());
        let mut odd = vec![0u8];
        odd.extend_from_slice(&sent_bytes);
        let from = |digest, delta, bytes: Option<&[u8]>, path: &std::path::Path| {
            let problem = Arc::new(config.problem());
            match bytes {
                Some(b) => Evaluator::from_tables_bytes(problem, delta, kind, b, digest),
                None => Evaluator::from_tables_file(problem, delta, kind, path, digest),
            }
        };
        let mapped = from(42, config.delta, sent.then_some(&odd[1..]), &path).unwrap();
        assert_eq!(mapped.table().max_sf, built.table().max_sf);
        assert_eq!(mapped.table().best_action, built.table().best_action);
        let steps: Vec<usize> = config.variables.iter().map(|v| v.steps()).collect();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let mask = random_mask(built.examples().len(), 0.3, &mut rng);
        let (vb, vm) = (built.view(&mask), mapped.view(&mask));
        let mut valid = 0;
        for t in 0..300 {
            let genes = if t % 2 == 0 {
                random_genome(built.layout(), &steps, &mut rng)
            } else {
                built.seed_genome(rng.random_range(0..built.examples().len()))
            };
            let f = built.fitness(&vb, &genes);
            assert_eq!(mapped.fitness(&vm, &genes), f, "{kind} {genes:?}");
            assert_eq!(mapped.asf(&genes).to_bits(), built.asf(&genes).to_bits());
            valid += usize::from(f.valid);
        }
        assert!(valid > 0, "no valid rule: the comparison proves little");
        // Another workload's file, another δ, a cut file, a foreign file.
        // Another workload's tables, another δ, cut ones, foreign ones.
        let refused = |path: &std::path::Path, digest, delta| {
            let bytes = std::fs::read(path).unwrap_or_default();
            match from(digest, delta, sent.then_some(&bytes[..]), path) {
                Err(FitnessError::TablesFile { why, .. }) => why,
                other => panic!("{kind}: expected a refusal, got {other:?}"),
            }
        };
        assert!(refused(&path, 43, config.delta).contains("workload digest"));
        assert!(refused(&path, 42, config.delta + 0.1).contains("delta"));
        let cut = dir.path().join("cut.tables");
        std::fs::write(&cut, &file_bytes[..file_bytes.len() - 1]).unwrap();
        assert!(refused(&cut, 42, config.delta).contains("cut short"));
        std::fs::write(
            &cut,
            b"not a tables file at all, but long enough to hold a header..",
        )
        .unwrap();
        assert!(refused(&cut, 42, config.delta).contains("not a fuzzy-irl tables file"));
        let missing = refused(&dir.path().join("missing"), 42, config.delta);
        if sent {
            assert!(missing.contains("not a fuzzy-irl tables file"));
        } else {
            assert!(missing.contains("No such file"));
        }
        // Nothing half-written is left beside the file.
        assert!(!dir.path().join(format!("{kind}.tables.tmp")).exists());
    }
}

#[test]
fn tables_built_in_place_in_a_file_are_the_written_file_and_the_same_evaluator() {
    let config = small_config();
    let dir = tempfile::tempdir().unwrap();
    for kind in [EvaluatorKind::Grid, EvaluatorKind::Scan] {
        let built = Evaluator::build(config.problem(), config.delta, kind).unwrap();
        let written = dir.path().join(format!("{kind}.written"));
        built.write_tables_file(&written, 42).unwrap();
        let path = dir.path().join(format!("{kind}.tables"));
        let problem = Arc::new(config.problem());
        let mut in_place =
            Evaluator::build_into_file(problem.clone(), config.delta, kind, &path, 42).unwrap();
        // The same bytes as a file written from the built evaluator, and
        // the evaluator reads its cells from the file (no copy of its own).
        assert_eq!(
            std::fs::read(&path).unwrap(),
            std::fs::read(&written).unwrap()
        );
        assert!(in_place.tables_mapped());
        assert_eq!(in_place.table().max_sf, built.table().max_sf);
        assert_eq!(in_place.table().best_action, built.table().best_action);
        let mapped = Evaluator::from_tables_file(problem.clone(), config.delta, kind, &path, 42);
        assert!(mapped.is_ok(), "{mapped:?}");
        let steps: Vec<usize> = config.variables.iter().map(|v| v.steps()).collect();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mask = random_mask(built.examples().len(), 0.3, &mut rng);
        let (vb, vi) = (built.view(&mask), in_place.view(&mask));
        for _ in 0..200 {
            let genes = random_genome(built.layout(), &steps, &mut rng);
            assert_eq!(in_place.fitness(&vi, &genes), built.fitness(&vb, &genes));
        }
        assert!(!dir.path().join(format!("{kind}.tables.tmp")).exists());
        // A file that cannot be made leaves nothing behind and says why.
        let nowhere = dir.path().join("missing-dir").join("x.tables");
        match Evaluator::build_into_file(problem, config.delta, kind, &nowhere, 42) {
            Err(FitnessError::TablesFile { why, .. }) => assert!(why.contains("No such file")),
            other => panic!("expected a file error, got {other:?}"),
        }
    }
}

/// `scan` on a full grid walks the genome's box in runs of consecutive
/// examples, 64 bits at a time: the answer of testing every example, on
/// random boxes (whole dimensions among them, so runs merge) and masks,
/// on a five-input grid (FD in DQ's place beside it: the paper's grid
/// with one more distance) too.
#[test]
fn scan_by_runs_is_scan_by_example() {
    let mut five = small_config();
    let mut fd = five.variables[0].clone();
    fd.name = "FD".into();
    five.variables.insert(2, fd);
    five.validate("five").unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    for config in [small_config(), five] {
        let eval = Evaluator::build(config.problem(), 0.3, EvaluatorKind::Scan).unwrap();
        let Tables::Scan(scan) = &eval.tables else {
            panic!("scan")
        };
        let layout = eval.layout();
        let steps: Vec<usize> = config.variables.iter().map(|v| v.steps()).collect();
        let n = eval.examples().len();
        let mut valid = 0;
        for t in 0..400 {
            let mask = random_mask(n, [0.0, 0.3, 0.9][t % 3], &mut rng);
            let mut genes = random_genome(layout, &steps, &mut rng);
            // Some dimensions whole, some a point; every other box small.
            let point = t % 2 == 1;
            for j in 0..layout.n_inputs() {
                match rng.random_range(0..if point { 2 } else { 4 }) {
                    0 if point => genes[2 * j + 1] = genes[2 * j],
                    1 if point => {
                        genes[2 * j + 1] = genes[2 * j].saturating_add(1).min(steps[j] as u16 - 1)
                    }
                    0 => (genes[2 * j], genes[2 * j + 1]) = (0, steps[j] as u16 - 1),
                    1 => genes[2 * j + 1] = genes[2 * j],
                    _ => {}
                }
            }
            let action = eval.action_of(&genes);
            let by_runs = scan.fitness(eval.examples(), layout, &mask, &genes, action);
            let one_by_one =
                scan.fitness_by_example(eval.examples(), layout, &mask, &genes, action);
            assert_eq!(by_runs, one_by_one, "genes {genes:?}");
            valid += usize::from(by_runs.valid);
        }
        // Both answers are exercised.
        assert!((20..380).contains(&valid), "{valid} valid of 400");
    }
}
