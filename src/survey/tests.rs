use super::*;
use crate::config::{Continuation, ExamplesConfig, ScoreAt};
use crate::controller::FuzzyController;
use crate::farm::Job;
use crate::problem::ActionGrid;
use crate::survey::lookahead::Lookahead;

/// A corridor round a 4 m × 1 m block, the robot on its north side
/// heading east with the block on its right; 15 s per run.
fn tiny_map() -> Environment {
    let text = "name = \"tiny\"\nmax_time_s = 15.0\n[start]\nx_m = 2.0\ny_m = 1.6\nheading_deg = 0.0\n\
                [[wall]]\npoints_m = [[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]]\nclosed = true\n\
                [[wall]]\npoints_m = [[-1.5, -1.5], [5.5, -1.5], [5.5, 2.5], [-1.5, 2.5]]\nclosed = true\n";
    Environment::from_toml_str(text, "tiny.toml", 0.265).unwrap()
}

fn config(rounds: u32) -> Config {
    let mut c = Config::embedded_default().unwrap();
    c.examples = Some(ExamplesConfig {
        rounds,
        visits_per_cell: 2,
        ..ExamplesConfig::from_suite("tiny")
    });
    c
}

/// Every row is the mean, over the cell's kept visits, of each action's
/// look-ahead driven on its own against every wall (no culling, no
/// clearance shortcut): the table is what its definition says, for SF at
/// the horizon and for the forward model's SF where the stop after the
/// action is safe.
#[test]
fn the_table_is_the_mean_of_each_cells_look_aheads() {
    for (score, then) in [
        (ScoreAt::Horizon, Continuation::Action),
        (ScoreAt::ForwardModel, Continuation::Brake),
    ] {
        let mut c = config(1);
        if let Some(ex) = &mut c.examples {
            (ex.score, ex.then) = (score, then);
        }
        let ex = c.examples.clone().unwrap();
        let envs = [tiny_map()];
        let table = build_table(&c, &envs, |_| {}).unwrap();
        let base = c.problem();
        let rules = learn_rule_base(Arc::new(base.clone()), &c).unwrap();
        let visits = visit::visit_maps(&c, &envs, &FuzzyController::new(rules).unwrap(), 0);
        let walls = envs[0].segments();
        let mut la = Lookahead::new(
            Arc::new(base.clone()),
            walls.clone(),
            0.265,
            3.0,
            ex.horizon_s,
            score,
        );
        la.brake = then == Continuation::Brake;
        let actions = lookahead::action_values(base.outputs());
        let grid = ActionGrid::new(base.outputs());
        assert_eq!(table.visits_recorded as usize, visits[0].len());
        assert!(table.cells.len() > 10, "{} cells", table.cells.len());
        for (row, &cell) in table.cells.iter().enumerate() {
            let mut of_cell: Vec<&Visit> = visits[0].iter().filter(|v| v.cell == cell).collect();
            of_cell.sort_by_key(|v| v.priority);
            of_cell.truncate(2);
            assert_eq!(table.visits[row] as usize, of_cell.len());
            for (a, &(accel, omega)) in actions.iter().enumerate().step_by(37) {
                let mut direct: f64 = of_cell
                    .iter()
                    .map(|v| {
                        let s = la.score_action(&v.robot, accel, omega, &walls, &walls, 0.0, None);
                        f64::from(s as f32)
                    })
                    .sum::<f64>()
                    / of_cell.len() as f64;
                if score == ScoreAt::ForwardModel {
                    let mut action = [0u16; 2];
                    grid.decode(a, &mut action);
                    direct *= base.score_grid(base.examples().example(cell as usize), &action);
                }
                assert_eq!(
                    table.row(row)[a],
                    direct,
                    "{score:?}: cell {cell}, action {a}"
                );
            }
        }
        // And the problem reads it back: a visited cell's SF is the table's.
        let p =
            MeasuredProblem::new(base, Arc::new(table.clone()), Unvisited::ForwardModel).unwrap();
        let cell = table.cells[0] as usize;
        let example = p.examples().example(cell).to_vec();
        let mut action = [0u16; 2];
        grid.decode(5, &mut action);
        assert_eq!(p.score_grid(&example, &action), table.row(0)[5]);
        let mut column = vec![0.0; p.examples().len()];
        p.score_examples(&action, &mut column);
        assert_eq!(column[cell], table.row(0)[5]);
    }
}

/// Two rounds (the second driving the rule base learned from the first
/// round's table) give the same bytes on one thread and on two.
#[test]
fn the_table_is_the_same_on_one_thread_and_on_two() {
    let c = config(2);
    let envs = [tiny_map()];
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| build_table(&c, &envs, |_| {}).unwrap())
    };
    let one = on(1);
    assert_eq!(one, on(2));
    // The second round added visits of its own.
    let first = build_table(&config(1), &envs, |_| {}).unwrap();
    assert!(one.visits_recorded > first.visits_recorded);
}

/// Look-aheads driven elsewhere, in shares and out of order, give the
/// table built on this process's threads, byte for byte, also when they
/// follow each round's controller, which then travels with the job (the
/// case with most to get wrong: the second round's controller is another;
/// the default continuation is pinned through workers in
/// `tests/measured.rs`).
#[test]
fn look_aheads_driven_in_shares_elsewhere_give_the_same_table() {
    let mut c = config(2);
    if let Some(ex) = &mut c.examples {
        ex.then = Continuation::Controller;
    }
    let envs = [tiny_map()];
    let mut workers = crate::farm::testing::Elsewhere::new(7, crate::jobs::prepare);
    let mut farm = crate::farm::Farm::on(&mut workers, |why| panic!("{why}"));
    let elsewhere = build_table_with(&c, &envs, &mut farm, |_| {}).unwrap();
    drop(farm);
    assert_eq!(elsewhere, build_table(&c, &envs, |_| {}).unwrap());
    // Each round's controller is another job for the workers.
    assert_eq!(workers.prepared, 2);
}

/// A job is checked as a worker gets it: no maps, or a controller that
/// does not go with the configuration's continuation, is refused.
#[test]
fn a_measure_job_that_cannot_be_driven_is_refused() {
    let c = config(1);
    let job = |maps: Vec<Environment>, controller| MeasureJob {
        config: c.clone(),
        maps,
        controller,
    };
    assert!(job(vec![tiny_map()], None).check().is_ok());
    assert!(matches!(
        job(Vec::new(), None).check(),
        Err(MeasuredError::NoMaps(_))
    ));
    let rules = learn_rules_file(Arc::new(c.problem()), &c).unwrap();
    assert!(job(vec![tiny_map()], Some(rules)).check().is_err());
    let far = LookaheadStart {
        map: 1,
        x_m: 2.0,
        y_m: 1.6,
        heading_rad: 0.0,
        velocity_m_s: 0.0,
    };
    let one_map = job(vec![tiny_map()], None);
    let ready = one_map.ready().unwrap();
    let driven = crate::farm::Farm::here().map(&one_map, &ready, &[far]);
    assert!(
        matches!(&driven, Err(crate::farm::FarmError::TaskFailed(why)) if why.contains("map 1 of a suite of 1")),
        "{driven:?}"
    );
}

/// Leaving unvisited cells out makes the visited cells the examples, in
/// cell order, each scoring the table's row.
#[test]
fn omitting_unvisited_cells_keeps_only_the_visited_ones() {
    let c = config(1);
    let table = Arc::new(build_table(&c, &[tiny_map()], |_| {}).unwrap());
    let p = MeasuredProblem::new(c.problem(), table.clone(), Unvisited::Omit).unwrap();
    assert_eq!(p.examples().len(), table.cells.len());
    assert!(!p.examples().is_full_grid());
    let full = c.problem();
    let mut action = [3u16, 20u16];
    let mut column = vec![0.0; p.examples().len()];
    p.score_examples(&action, &mut column);
    let a = ActionGrid::new(p.outputs()).index(action);
    for (r, &cell) in table.cells.iter().enumerate() {
        assert_eq!(
            p.examples().example(r),
            full.examples().example(cell as usize)
        );
        assert_eq!(column[r], table.row(r)[a]);
    }
    action[1] = 0;
    assert_eq!(
        p.score_grid(p.examples().example(0), &action),
        table.row(0)[ActionGrid::new(p.outputs()).index(action)]
    );
}

#[test]
fn a_cached_table_is_refused_for_another_config_or_map() {
    let dir = tempfile::tempdir().unwrap();
    let c = config(1);
    let envs = [tiny_map()];
    let table = MeasuredTable {
        cells: vec![3],
        visits: vec![1],
        actions: 697,
        scores: vec![0.5; 697],
        visits_recorded: 1,
        lookaheads: 1,
    };
    let path = cache::path_in(dir.path(), &c, &envs);
    assert!(cache::load(&path, &c, &envs).unwrap().is_none());
    cache::save(&path, &c, &envs, &table).unwrap();
    assert_eq!(cache::load(&path, &c, &envs).unwrap(), Some(table));
    let mut other = c.clone();
    other.seed = 2;
    assert_ne!(cache::path_in(dir.path(), &other, &envs), path);
    let e = cache::load(&path, &other, &envs).unwrap_err().to_string();
    assert!(
        e.contains(&path.display().to_string()) && e.contains("config"),
        "{e}"
    );
    let mut moved = tiny_map();
    moved.start.x_m += 0.5;
    let e = cache::load(&path, &c, &[moved]).unwrap_err().to_string();
    assert!(e.contains("maps"), "{e}");
    std::fs::write(&path, b"not a table").unwrap();
    assert!(cache::load(&path, &c, &envs).is_err());
}
