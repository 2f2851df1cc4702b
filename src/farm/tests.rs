use std::ops::ControlFlow;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::testing::Elsewhere;
use super::*;

/// Doubles numbers; fails on `fail_on`; counts the tasks running at once.
#[derive(Debug, Default, Serialize, Deserialize)]
struct Double {
    fail_on: Option<u64>,
    shares: Option<u32>,
    #[serde(skip)]
    running: AtomicUsize,
    #[serde(skip)]
    most_at_once: AtomicUsize,
}

impl Job for Double {
    const KIND: &'static str = "double";
    const TASKS: &'static str = "numbers";
    type Task = u64;
    type Answer = u64;
    type Ready<'a> = ();
    type Scratch = u32;

    fn ready(&self) -> Result<(), String> {
        Ok(())
    }

    fn scratch((): &()) -> u32 {
        0
    }

    fn run(
        &self,
        (): &(),
        runs: &mut u32,
        &n: &u64,
        carry_on: &CarryOn<'_>,
    ) -> Result<u64, String> {
        carry_on()?;
        *runs += 1;
        let now = self.running.fetch_add(1, Ordering::AcqRel) + 1;
        self.most_at_once.fetch_max(now, Ordering::AcqRel);
        // Some parallel work of its own, as a study point's islands.
        let inner: u64 = (0..2000u64).into_par_iter().map(|x| x % 3).sum();
        self.running.fetch_sub(1, Ordering::AcqRel);
        if self.fail_on == Some(n) {
            return Err(format!("{n} fails"));
        }
        Ok(2 * n + inner - inner)
    }

    fn shares(&self) -> Shares {
        self.shares.map_or(Shares::OneAtATime, Shares::PerThread)
    }
}

fn kinds(kind: &str, spec: &[u8]) -> Result<Box<dyn PreparedJob>, String> {
    match kind {
        "double" => prepare::<Double>(spec),
        other => Err(format!("no {other}")),
    }
}

fn elsewhere(share: usize, dies_after: Option<usize>) -> Elsewhere {
    Elsewhere {
        dies_after,
        ..Elsewhere::new(share, kinds)
    }
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

const TASKS: [u64; 10] = [5, 1, 9, 3, 3, 0, 7, 2, 8, 4];

#[test]
fn answers_are_in_task_order_on_any_threads_and_on_workers() {
    let job = Double::default();
    let want: Vec<u64> = TASKS.iter().map(|n| 2 * n).collect();
    for threads in [1, 3] {
        let got = pool(threads).install(|| Farm::here().map(&job, &(), &TASKS).unwrap());
        assert_eq!(got, want, "{threads} threads");
    }
    let mut workers = elsewhere(3, None);
    let got = Farm::on(&mut workers, |_| panic!("no switch")).map(&job, &(), &TASKS);
    assert_eq!(got.unwrap(), want);
    assert_eq!((workers.answered, workers.prepared), (10, 1));
}

#[test]
fn when_every_worker_dies_the_tasks_left_run_here_and_it_is_said_once() {
    let job = Double::default();
    let mut workers = elsewhere(3, Some(4));
    let mut said = Vec::new();
    let mut farm = Farm::on(&mut workers, |why: &str| said.push(why.to_string()));
    let mut heard = Vec::new();
    farm.run(&job, &(), &TASKS, |i, a, _| {
        heard.push((i, a));
        ControlFlow::Continue(())
    })
    .unwrap();
    assert!(!farm.on_workers());
    // A second batch runs here at once.
    assert_eq!(farm.map(&job, &(), &[6]).unwrap(), [12]);
    drop(farm);
    heard.sort_unstable();
    let want: Vec<(usize, u64)> = TASKS.iter().map(|n| 2 * n).enumerate().collect();
    assert_eq!(heard, want, "each task heard once");
    assert_eq!(
        said,
        ["every worker has died; the 6 numbers left now run in the coordinator"]
    );
    assert_eq!(workers.answered, 4);
}

#[test]
fn a_failed_task_ends_the_batch_with_its_reason_here_and_on_workers() {
    let job = Double {
        fail_on: Some(3),
        ..Double::default()
    };
    let here = pool(1).install(|| Farm::here().map(&job, &(), &TASKS));
    assert!(
        matches!(here, Err(FarmError::TaskFailed(ref why)) if why == "3 fails"),
        "{here:?}"
    );
    let mut workers = elsewhere(2, None);
    let there = Farm::on(&mut workers, |_| {}).map(&job, &(), &TASKS);
    assert!(
        matches!(there, Err(FarmError::TaskFailed(ref why)) if why == "3 fails"),
        "{there:?}"
    );
}

#[test]
fn a_caller_that_says_stop_hears_no_more() {
    let job = Double::default();
    for threads in [1, 2] {
        let mut heard = 0;
        let r = pool(threads).install(|| {
            Farm::here().run(&job, &(), &TASKS, |_, _, _| {
                heard += 1;
                ControlFlow::Break(())
            })
        });
        assert!(matches!(r, Err(FarmError::Stopped)), "{r:?}");
        assert_eq!(heard, 1, "{threads} threads");
    }
}

/// Tasks with parallel work of their own never run more at once than
/// the pool has threads (a thread waiting inside one never starts
/// another).
#[test]
fn no_more_tasks_run_at_once_than_the_pool_has_threads() {
    let job = Double::default();
    let many: Vec<u64> = (0..64).collect();
    pool(2).install(|| Farm::here().map(&job, &(), &many).unwrap());
    let most = job.most_at_once.load(Ordering::Acquire);
    assert!((1..=2).contains(&most), "{most} at once");
}

#[test]
fn a_job_of_a_kind_a_worker_does_not_know_is_refused_with_its_name() {
    let err = crate::jobs::prepare("paint", &[]).err().unwrap();
    assert!(err.contains("\"paint\""), "{err}");
    let err = kinds("double", &[0xff, 0xff]).err().unwrap();
    assert!(err.starts_with("double job:"), "{err}");
}
