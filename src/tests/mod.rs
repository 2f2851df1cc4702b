//! The library's stages on workers over the transport's in-memory
//! backend: a coordinator and worker threads that share nothing but bytes
//! give the in-process answer, so any backend that carries bytes
//! faithfully keeps the same promise. Learning rounds here; a
//! refinement's rule bases in [`refine`], a study's points in [`study`].

use std::sync::Arc;
use std::time::Duration;

use crate::InProcess;
use crate::fitness::tests::small_config;
use crate::fitness::{Evaluator, EvaluatorKind};
use crate::irl::Learner;
use crate::transport::memory::{Bus, MemoryLink, bus, endpoint, join_stopped};
use crate::transport::messages::{WorkerMsg, Workload};
use crate::transport::remote::*;

/// What the test workers can do: the library's.
const SKILLS: worker::Skills = crate::jobs::SKILLS;

/// Workers `0..n` serving endpoints `1..=n` of `bus` with `secret`.
fn spawn_workers<'s>(
    s: &'s std::thread::Scope<'s, '_>,
    bus: &Arc<Bus>,
    n: usize,
    secret: u64,
) -> Vec<std::thread::ScopedJoinHandle<'s, Result<WorkerExit, RemoteError>>> {
    crate::transport::memory::spawn_workers(s, bus, n, secret, SKILLS)
}

/// The learning workload of `config`.
fn learn(config: &crate::config::Config, evaluator: EvaluatorKind) -> Workload {
    crate::irl::remote::learn_workload(config, evaluator, None).unwrap()
}

/// The state after `rules` rounds of the same run in this process.
fn in_process(
    eval: &Evaluator,
    config: &crate::config::Config,
    rules: usize,
) -> crate::irl::LearnState {
    let mut l = Learner::new(eval, InProcess::new(eval, config)).max_rules(Some(rules));
    l.run(|_| Ok(())).unwrap();
    l.into_state()
}

#[test]
fn workers_over_bytes_alone_give_the_in_process_rule_base() {
    learn_on_two_workers(bus(2), |_, _, _| {});
}

/// The prepare lost on its way to one worker: the coordinator sends it
/// again until every worker is ready, and the run goes on.
#[test]
fn a_lost_prepare_is_sent_again() {
    let lossy = Arc::new(Bus {
        workers: 2,
        lose_first_coord: 1.into(),
        ..Bus::default()
    });
    learn_on_two_workers(Arc::clone(&lossy), |_, _, _| {});
    assert_eq!(
        lossy
            .lose_first_coord
            .load(std::sync::atomic::Ordering::SeqCst),
        0
    );
}

/// A migrant lost on a link that went down and came back (the backend
/// counts the loss): the coordinator sends the round's start again, the
/// workers send again what they sent for it, and the rule base is the
/// in-process one.
#[test]
fn a_round_with_a_lost_migrant_is_sent_again() {
    let lossy = Arc::new(Bus {
        workers: 2,
        lose_migrant: 15,
        ..Bus::default()
    });
    learn_on_two_workers(Arc::clone(&lossy), |_, _, _| {});
    assert_eq!(lossy.losses.load(std::sync::atomic::Ordering::SeqCst), 1);
    assert!(lossy.migrants.load(std::sync::atomic::Ordering::SeqCst) > 15);
}

/// A migrant lost with no trace at all (no link event, every worker
/// alive): the round stalls, the coordinator's stall watch sends its start
/// again after its floor (short here), the workers send again what they
/// sent, and the rule base is the in-process one. Without the watch the
/// run waited for the 600 s round timeout. With a floor this short a slow
/// round may be sent again for nothing too: that must not change the
/// answer either.
#[test]
fn a_migrant_lost_without_a_trace_is_sent_again_after_a_stall() {
    let lossy = Arc::new(Bus {
        workers: 2,
        lose_migrant: 15,
        lose_silently: true,
        stall_floor: Duration::from_millis(300),
        ..Bus::default()
    });
    learn_on_two_workers(Arc::clone(&lossy), |_, _, _| {});
    assert_eq!(lossy.losses.load(std::sync::atomic::Ordering::SeqCst), 0);
    assert!(lossy.migrants.load(std::sync::atomic::Ordering::SeqCst) > 15);
}

/// A worker's result lost with no trace: the stall watch sends the start
/// again, the worker (done with the round) sends its result again, and the
/// rule base is the in-process one.
#[test]
fn a_result_lost_without_a_trace_is_sent_again_after_a_stall() {
    let lossy = Arc::new(Bus {
        workers: 2,
        // Two readies, then the results of rounds 0 and 1 in some order.
        lose_result_at: 5,
        stall_floor: Duration::from_millis(300),
        ..Bus::default()
    });
    learn_on_two_workers(Arc::clone(&lossy), |_, _, _| {});
    assert!(lossy.result_sends.load(std::sync::atomic::Ordering::SeqCst) > 5);
}

/// Every migrant duplicated, delivered ahead of those still waiting, and
/// followed by a replay of one sent seven migrants before (past boundaries
/// and, across round ends, past rounds): none is used twice or out of
/// place, and the rule base is the in-process one.
#[test]
fn duplicated_reordered_and_replayed_migrants_do_not_change_the_rule_base() {
    let hostile = Arc::new(Bus {
        workers: 2,
        tamper_migrants: true,
        ..Bus::default()
    });
    learn_on_two_workers(Arc::clone(&hostile), |_, _, _| {});
    let sent = hostile.migrants_sent.lock().unwrap();
    let rounds: std::collections::BTreeSet<u32> = sent
        .iter()
        .map(|b| {
            crate::transport::messages::decode::<crate::transport::messages::Migration>(b)
                .unwrap()
                .round
        })
        .collect();
    // Migrants crossed between the workers in several rounds, so replays
    // reached later rounds.
    assert!(
        sent.len() > 20 && rounds.len() > 2,
        "{} {rounds:?}",
        sent.len()
    );
}

/// Six rules of the small config with K = 3 over two workers on an
/// in-memory bus, after `before` (given an extra endpoint on the bus, the
/// config and the evaluator) has sent what it likes: the in-process rule
/// base, messaging measured, both workers stopped.
fn learn_on_two_workers(
    bus: Arc<Bus>,
    before: impl FnOnce(&MemoryLink, &crate::config::Config, &Evaluator),
) {
    let mut config = small_config();
    config.islands.count = 3;
    config.islands.migration_interval = 10;
    let eval = Evaluator::build(config.problem(), config.delta, EvaluatorKind::Grid).unwrap();
    let secret = 0x5eed;
    let link = |me| endpoint(&bus, me);
    let reference = in_process(&eval, &config, 6);
    before(&link(0), &config, &eval);
    let exits = std::thread::scope(|s| {
        let workers = spawn_workers(s, &bus, 2, secret);
        let mut transport =
            RemoteTransport::new(link(0), 2, learn(&config, EvaluatorKind::Grid), secret);
        if !bus.stall_floor.is_zero() {
            transport.set_stall_floor(bus.stall_floor);
        }
        transport.prepare_workers(Duration::from_secs(60)).unwrap();
        let mut l = Learner::new(&eval, transport).max_rules(Some(6));
        l.run(|_| Ok(())).unwrap();
        let (state, mut transport) = l.into_parts();
        assert_eq!(state, reference);
        assert!(crate::Transport::messaging_s_per_round(&transport).is_some());
        crate::Transport::close(&mut transport).unwrap();
        workers
            .into_iter()
            .map(|w| w.join().unwrap().unwrap())
            .collect::<Vec<_>>()
    });
    assert_eq!(exits, vec![WorkerExit::Stopped; 2]);
}

/// Forged migrants for every island, every boundary and the coming
/// rounds, sent before the run starts (so they arrive before the genuine
/// ones) with a tag no start has: none is used, and the rule base is the
/// in-process one.
#[test]
fn forged_migrants_for_later_rounds_are_never_used() {
    use crate::transport::messages::Migration;
    learn_on_two_workers(bus(2), |intruder, config, eval| {
        let k = config.islands.count as u32;
        let forged = eval.seed_genome(0);
        for round in 0..6 {
            for generation in (0..config.ga.generations).step_by(10) {
                for to in 0..k {
                    let m = Migration {
                        round,
                        generation,
                        from: (to + k - 1) % k,
                        to,
                        tag: 0x0bad,
                        genomes: vec![forged.clone(); 2],
                    };
                    intruder.send(Channel::Migrate, &m).unwrap();
                }
            }
        }
    });
}

#[test]
fn a_start_without_the_secret_is_dropped() {
    let config = small_config();
    let bus = bus(1);
    let coordinator = endpoint(&bus, 0);
    let worker_link = endpoint(&bus, 1);
    // A forged prepare (wrong secret), then the real stop.
    coordinator
        .send(
            Channel::Coord,
            &crate::transport::messages::CoordMsg::Prepare {
                workload: learn(&config, EvaluatorKind::Grid),
                secret: 1,
                tables_file: None,
                tables: None,
            },
        )
        .unwrap();
    coordinator
        .send(Channel::Coord, &crate::transport::messages::CoordMsg::Stop)
        .unwrap();
    let exit = worker::serve(&worker_link, 0, 2, Duration::from_secs(30), SKILLS).unwrap();
    assert_eq!(exit, WorkerExit::Stopped);
    // The worker never said ready.
    assert!(
        coordinator
            .receive_bytes(Channel::Result)
            .unwrap()
            .is_empty()
    );
}

/// Workers started by hand join with a hello; two in one process (the
/// same process id, as two hosts may have) still get different indices.
#[test]
fn workers_that_join_by_hello_get_distinct_indices_and_the_same_answer() {
    let mut config = small_config();
    config.islands.count = 2;
    let eval = Evaluator::build(config.problem(), config.delta, EvaluatorKind::Scan).unwrap();
    let bus = bus(2);
    let link = |me| endpoint(&bus, me);
    let reference = in_process(&eval, &config, 4);
    std::thread::scope(|s| {
        let workers: Vec<_> = (1..=2)
            .map(|me| {
                let l = link(me);
                s.spawn(move || {
                    worker::join(
                        &l,
                        "test",
                        Duration::from_secs(60),
                        Duration::from_secs(30),
                        SKILLS,
                    )
                })
            })
            .collect();
        let mut transport =
            RemoteTransport::new(link(0), 2, learn(&config, EvaluatorKind::Scan), 7);
        transport.admit_workers(Duration::from_secs(60)).unwrap();
        transport.prepare_workers(Duration::from_secs(60)).unwrap();
        let mut l = Learner::new(&eval, transport).max_rules(Some(4));
        l.run(|_| Ok(())).unwrap();
        let (state, mut transport) = l.into_parts();
        assert_eq!(state, reference);
        crate::Transport::close(&mut transport).unwrap();
        for w in workers {
            assert_eq!(w.join().unwrap().unwrap(), WorkerExit::Stopped);
        }
    });
}

mod refine;
mod study;

/// A worker of another build (another protocol) is refused at its hello,
/// naming both protocols, instead of being waited for.
#[test]
fn a_worker_of_another_protocol_is_refused_at_its_hello() {
    let config = small_config();
    let bus = bus(1);
    let worker = endpoint(&bus, 1);
    let hello = WorkerMsg::Hello {
        pid: 77,
        nonce: 5,
        protocol: crate::transport::messages::PROTOCOL + 1,
    };
    worker.send(Channel::Result, &hello).unwrap();
    let mut transport =
        RemoteTransport::new(endpoint(&bus, 0), 1, learn(&config, EvaluatorKind::Scan), 7);
    let e = transport
        .admit_workers(Duration::from_secs(30))
        .unwrap_err()
        .to_string();
    assert!(e.contains("pid 77") && e.contains("protocol"), "{e}");
}
