//! A study's points farmed over the in-memory bus: the in-process
//! points, also when an answer is lost without a trace (the point is sent
//! to its worker again, which answers from what it did).

use super::*;
use crate::farm::{Farm, Job};
use crate::study::{PointKey, PointOutcome, StudyJob};
use refine::StopOnDrop;
use std::ops::ControlFlow;

/// A study of the coarse-grid configuration in environment (a), one run.
fn small_study_job() -> StudyJob {
    let config = crate::fitness::tests::small_config();
    let radius = config.simulator.body_radius_m();
    let env = crate::sim::Environment::shipped(radius).unwrap().remove(0);
    StudyJob {
        evaluator: crate::fitness::EvaluatorKind::Grid,
        envs: vec![env],
        routes: vec![None],
        runs_per_env: 1,
        sim_seed: 1,
        examples_maps: Vec::new(),
        table_cache: None,
        config,
    }
}

/// The study's points farmed over two workers on a bus that loses the
/// result message `lose_result_at` (from 1, the readies counted; 0:
/// none) with no trace; the outcomes, in order.
fn farmed(job: &StudyJob, keys: &[PointKey], lose_result_at: usize) -> Vec<PointOutcome> {
    let bus = Arc::new(Bus {
        workers: 2,
        lose_result_at,
        ..Bus::default()
    });
    let secret = 0x57d;
    std::thread::scope(|s| {
        let _stop = StopOnDrop(endpoint(&bus, 0));
        let workers = spawn_workers(s, &bus, 2, secret);
        let workload = crate::farm::workload_of(job).unwrap();
        let mut transport = RemoteTransport::new(endpoint(&bus, 0), 2, workload, secret);
        transport.set_stall_floor(Duration::from_millis(300));
        transport.prepare_workers(Duration::from_secs(60)).unwrap();
        let mut heard = 0;
        let mut answers = vec![None; keys.len()];
        let ready = job.ready().unwrap();
        Farm::on(&mut transport, |why| panic!("{why}"))
            .run(job, &ready, keys, |i, outcome, progress| {
                heard += 1;
                assert_eq!(progress.total, keys.len());
                assert_eq!(progress.done, heard);
                answers[i] = Some(outcome);
                ControlFlow::Continue(())
            })
            .unwrap();
        assert_eq!(heard, keys.len(), "each answer heard once");
        transport.stop().unwrap();
        join_stopped(workers);
        answers.into_iter().map(Option::unwrap).collect()
    })
}

/// Two workers give each point the bytes `run_point` gives it in this
/// process; with the first answer lost (message 3: the two readies come
/// first), the coordinator sends that point to its worker again and the
/// outcomes are the same (the figures but the learning time).
#[test]
fn points_over_workers_are_the_in_process_points_also_when_an_answer_is_lost() {
    let job = small_study_job();
    let keys = [
        PointKey {
            delta: 0.6,
            seed: 1,
        },
        PointKey {
            delta: 0.3,
            seed: 2,
        },
        PointKey {
            delta: 0.9,
            seed: 1,
        },
    ];
    let problem: Arc<dyn crate::problem::Problem + Send + Sync> = Arc::new(job.config.problem());
    let timeless = |mut o: PointOutcome| {
        o.point.learn_wall_s = 0.0;
        o
    };
    let reference: Vec<PointOutcome> = keys
        .iter()
        .map(|k| timeless(job.run_point(*k, problem.clone(), || Ok(())).unwrap()))
        .collect();
    for lose in [0, 3] {
        let got: Vec<PointOutcome> = farmed(&job, &keys, lose)
            .into_iter()
            .map(timeless)
            .collect();
        assert_eq!(got, reference, "losing result {lose}");
    }
}
