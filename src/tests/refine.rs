//! The refine workload over the in-memory bus: the in-process state,
//! lost and forged shares.

use super::*;
use crate::farm::Farm;

/// Sends the workers a stop when dropped, so a failed assertion inside a
/// thread scope ends the worker threads instead of hanging the scope.
pub(super) struct StopOnDrop(pub(super) MemoryLink);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        let _ = self
            .0
            .send(Channel::Coord, &crate::transport::messages::CoordMsg::Stop);
    }
}

/// A quick refinement of a hand-made rule base on one shipped map.
fn small_refine_job() -> crate::refine::RefineJob {
    use crate::refine::objectives::SuiteMap;
    let rules = crate::refine::decode::tests::irl_like(12);
    let radius = rules.config.simulator.body_radius_m();
    let env = crate::sim::Environment::shipped(radius).unwrap().remove(0);
    let mut settings = crate::refine::RefineSettings::default();
    settings.search.population = 5;
    settings.generations = 2;
    settings.migration_interval = 1;
    settings.migrants = 1;
    settings.runs_per_map = 2;
    settings.stall_s = 5.0;
    crate::refine::RefineJob {
        rules,
        maps: vec![SuiteMap {
            env,
            route: crate::sim::route::Route::default(),
        }],
        settings,
        seed: 3,
    }
}

/// The refine stage over bytes alone: the coordinator's islands, its
/// rule bases driven by two workers, give the in-process state.
#[test]
fn refine_workers_over_bytes_alone_give_the_in_process_state() {
    use crate::refine::{RefineState, Refiner};
    let job = small_refine_job();
    let refiner = job.refiner("test").unwrap();
    let run = |farm: &mut Farm<'_>, r: &Refiner<'_>| -> RefineState {
        let mut state = r.init(farm).unwrap();
        while !r.done(&state) {
            r.step(&mut state, farm).unwrap();
        }
        state
    };
    let reference = run(&mut Farm::here(), &refiner);
    let bus = bus(2);
    let secret = 0xfeed;
    let link = |me| endpoint(&bus, me);
    std::thread::scope(|s| {
        let _stop = StopOnDrop(link(0));
        let workers = spawn_workers(s, &bus, 2, secret);
        let workload = crate::farm::workload_of(&job).unwrap();
        let mut transport = RemoteTransport::new(link(0), 2, workload, secret);
        transport.prepare_workers(Duration::from_secs(60)).unwrap();
        let state = run(&mut Farm::on(&mut transport, |_| {}), &refiner);
        assert_eq!(state, reference);
        // A learning round on a refining run is refused, not run.
        let start = crate::irl::rounds::RoundStart {
            round: 0,
            covered: crate::coverage::CoverageMask::new(3),
        };
        assert!(crate::Transport::run_round(&mut transport, &start).is_err());
        transport.stop().unwrap();
        join_stopped(workers);
    });
}

/// A share of rule bases lost on its way to a worker with no trace (no
/// link event, the worker alive): the coordinator's stall watch hands it
/// out again, and the state is the in-process one.
#[test]
fn a_share_lost_without_a_trace_is_handed_out_again() {
    // Message 1 is the prepare; 2 and 3 the first shares of the two
    // workers, in either order; the fifth is a share of a later one.
    let bus = refine_on_two_workers(5, Duration::from_millis(300));
    assert!(bus.coord_sends.load(std::sync::atomic::Ordering::SeqCst) > 5);
}

/// A stall floor far below the time a share takes: shares still under
/// way are taken for lost and handed out again, their first workers'
/// late answers are taken or dropped as duplicates, and the state is the
/// in-process one.
#[test]
fn shares_taken_for_lost_while_still_driven_do_not_change_the_state() {
    refine_on_two_workers(0, Duration::from_millis(1));
}

/// The small refinement driven by two workers over a bus that loses the
/// coordinator's message `lose_coord_at` to worker 1 (0: none), with the
/// stall floor `floor`: asserts the in-process state; the bus.
fn refine_on_two_workers(lose_coord_at: usize, floor: Duration) -> Arc<Bus> {
    use crate::refine::RefineState;
    let job = small_refine_job();
    let refiner = job.refiner("test").unwrap();
    let run = |farm: &mut Farm<'_>| -> RefineState {
        let mut state = refiner.init(farm).unwrap();
        while !refiner.done(&state) {
            refiner.step(&mut state, farm).unwrap();
        }
        state
    };
    let reference = run(&mut Farm::here());
    let bus = Arc::new(Bus {
        workers: 2,
        lose_coord_at,
        ..Bus::default()
    });
    let secret = 0xfeed;
    std::thread::scope(|s| {
        let _stop = StopOnDrop(endpoint(&bus, 0));
        let workers = spawn_workers(s, &bus, 2, secret);
        let workload = crate::farm::workload_of(&job).unwrap();
        let mut transport = RemoteTransport::new(endpoint(&bus, 0), 2, workload, secret);
        transport.set_stall_floor(floor);
        if floor < Duration::from_millis(10) {
            transport.stall_on_floor_alone();
        }
        transport.prepare_workers(Duration::from_secs(60)).unwrap();
        assert_eq!(run(&mut Farm::on(&mut transport, |_| {})), reference);
        transport.stop().unwrap();
        join_stopped(workers);
    });
    bus
}

/// A worker that answers gets its next share at once: the coordinator
/// takes the answers before it hands out shares, so it never waits out its
/// timeout with an idle worker. Before, it handed out, then took the
/// answer, then waited the full 100 ms for a message that could not come:
/// every share but the first cost a timed-out wait, and one worker of one
/// thread idled about as long as it drove. (A rule base here drives in
/// milliseconds, so a wait that times out is one that had nothing to wait
/// for; the bound leaves room for a loaded machine.)
#[test]
fn a_worker_gets_its_next_share_without_a_timed_out_wait() {
    use crate::refine::RefineState;
    use std::sync::atomic::Ordering;
    let job = small_refine_job();
    let refiner = job.refiner("test").unwrap();
    let bus = bus(1);
    let secret = 0xbeef;
    std::thread::scope(|s| {
        let _stop = StopOnDrop(endpoint(&bus, 0));
        let l = endpoint(&bus, 1);
        let w = s.spawn(move || worker::serve(&l, 0, secret, Duration::from_secs(30), SKILLS));
        let workload = crate::farm::workload_of(&job).unwrap();
        let mut transport = RemoteTransport::new(endpoint(&bus, 0), 1, workload, secret);
        transport.prepare_workers(Duration::from_secs(60)).unwrap();
        let mut farm = Farm::on(&mut transport, |_| {});
        let mut state: RefineState = refiner.init(&mut farm).unwrap();
        while !refiner.done(&state) {
            refiner.step(&mut state, &mut farm).unwrap();
        }
        drop(farm);
        transport.stop().unwrap();
        assert_eq!(w.join().unwrap().unwrap(), WorkerExit::Stopped);
    });
    // All but the prepare and the stop are shares.
    let shares = bus.coord_sends.load(Ordering::SeqCst).saturating_sub(2);
    let timeouts = bus.coordinator_timeouts.load(Ordering::SeqCst);
    assert!(shares >= 10, "{shares} shares");
    assert!(
        2 * timeouts < shares,
        "{timeouts} timed-out waits for {shares} shares"
    );
}

/// A worker drops rule bases that are not for it (a wrong secret,
/// another refinement), says a genome that does not fit cannot be
/// driven, and still answers a good share.
#[test]
fn a_worker_drops_forged_rule_bases() {
    use crate::farm::{Answer, Payload};
    use crate::transport::messages::{CoordMsg, TasksMsg, WorkerMsg, encode};
    let job = small_refine_job();
    let refiner = job.refiner("test").unwrap();
    let workload = crate::farm::workload_of(&job).unwrap();
    let digest = workload.digest();
    let good = refiner.base().genome(&vec![1; refiner.base().len()]);
    let bus = bus(1);
    let coordinator = endpoint(&bus, 0);
    let worker_link = endpoint(&bus, 1);
    let secret = 11;
    // Each share a batch of its own: a worker answers a task it was given
    // again in the same batch from what it did.
    let batches = std::cell::Cell::new(0);
    let msg = |secret, workload, genome: Vec<u8>| {
        batches.set(batches.get() + 1);
        CoordMsg::Tasks(TasksMsg {
            worker: 0,
            batch: batches.get(),
            workload,
            tasks: vec![(
                0,
                Payload(encode(&crate::refine::Candidate::full(genome)).unwrap()),
            )],
            secret,
        })
    };
    let mut too_wide = good.clone();
    too_wide[0] = 200;
    for m in [
        CoordMsg::Prepare {
            workload,
            secret,
            tables_file: None,
            tables: None,
        },
        msg(secret + 1, digest, good.clone()),
        msg(secret, digest ^ 1, good.clone()),
        msg(secret, digest, good[1..].to_vec()),
        msg(secret, digest, too_wide),
        msg(secret, digest, good.clone()),
        CoordMsg::Stop,
    ] {
        coordinator.send(Channel::Coord, &m).unwrap();
    }
    let exit = worker::serve(&worker_link, 0, secret, Duration::from_secs(30), SKILLS).unwrap();
    assert_eq!(exit, WorkerExit::Stopped);
    let answers: Vec<WorkerMsg> = coordinator.drain(Channel::Result, "test").unwrap();
    let evaluated: Vec<_> = answers
        .iter()
        .filter_map(|m| match m {
            WorkerMsg::Answers(e) => Some(&e.answers),
            _ => None,
        })
        .collect();
    assert_eq!(evaluated.len(), 3, "{answers:?}");
    for misfit in &evaluated[..2] {
        assert!(
            matches!(&misfit[..], [(0, Answer::Failed(why))] if why.contains("does not fit")),
            "{misfit:?}"
        );
    }
    let objectives = encode(&refiner.evaluate(&good)).unwrap();
    assert_eq!(evaluated[2], &vec![(0, Answer::Done(Payload(objectives)))]);
}
