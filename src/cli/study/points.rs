//! Where a study's points run: in this process ([`in_process`], as many
//! at once as the pool has threads) or farmed over worker processes
//! ([`on_workers`], one point per worker at a time). Either way a point
//! is [`fuzzy_irl::study::StudyJob::run_point`], so its bytes are the
//! same, and `finished` hears each one on this thread, which alone
//! writes the study's files.

use std::sync::Arc;

use anyhow::Context;

use fuzzy_irl::Problem;
use fuzzy_irl::files::write_atomic;
use fuzzy_irl::rules_file::RulesFile;
use fuzzy_irl::study::{PointKey, StudyPoint};

use super::StudyContext;
use crate::cli::Failure;

/// What hears each finished point, with how many others are running.
pub(super) type Finished<'a> = dyn Fn(StudyPoint, usize) -> Result<(), Failure> + Sync + 'a;

/// Runs the `pending` points in this process: as many at once as `pool`
/// has threads, each on the pool. The points wait in a queue (a
/// crossbeam channel) that each driver thread takes the next from; their
/// results come back on another, and this thread tells `finished` of
/// each as it comes. After the first error no point is started (the
/// drivers see the stop channel closed), the points under way are still
/// recorded, and the error is returned.
pub(super) fn in_process(
    pool: &rayon::ThreadPool,
    pending: &[PointKey],
    context: &StudyContext<'_>,
    finished: &Finished<'_>,
) -> Result<(), Failure> {
    use crossbeam_channel::{TryRecvError, unbounded};
    let (queue_tx, queue) = unbounded::<PointKey>();
    for k in pending {
        // The receiver is alive here: the send cannot fail.
        let _ = queue_tx.send(*k);
    }
    drop(queue_tx);
    let (done_tx, done) = unbounded::<Result<StudyPoint, Failure>>();
    let (stop_tx, stop) = unbounded::<()>();
    let drivers = pool.current_num_threads().min(pending.len()).max(1);
    let mut first_error = None;
    std::thread::scope(|s| {
        for _ in 0..drivers {
            let (queue, stop, done_tx) = (queue.clone(), stop.clone(), done_tx.clone());
            s.spawn(move || {
                // The queue is full and closed: taking from it never waits.
                while matches!(stop.try_recv(), Err(TryRecvError::Empty)) {
                    let Ok(k) = queue.try_recv() else { break };
                    let r = pool.install(|| point_in_process(context, k));
                    // A driver whose point failed stops at once; the others
                    // when this thread closes the stop channel.
                    let failed = r.is_err();
                    if done_tx.send(r).is_err() || failed {
                        break;
                    }
                }
            });
        }
        drop(done_tx);
        let mut stop_tx = Some(stop_tx);
        for (n, r) in done.iter().enumerate() {
            let running = (pending.len() - n - 1).min(drivers);
            if let Err(e) = r.and_then(|p| finished(p, running)) {
                first_error.get_or_insert(e);
                // Closing the stop channel: no driver starts another point.
                stop_tx = None;
            }
        }
        drop(stop_tx);
    });
    match first_error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Learns point `k` in this process and drives it.
fn point_in_process(sh: &StudyContext<'_>, k: PointKey) -> Result<StudyPoint, Failure> {
    let config = sh.job.point_config(k).map_err(super::usage)?;
    // With `[examples]`, the point's own measured table (cached).
    let problem: Arc<dyn Problem + Send + Sync> = match &config.examples {
        None => sh.problem.clone(),
        Some(_) => {
            crate::cli::examples::problem(&config, sh.table_cache, sh.examples_flag, true)?.0
        }
    };
    let outcome = sh
        .job
        .run_point(k, problem, || Ok(()))
        .map_err(|e| anyhow::anyhow!(e))?;
    write_rules(sh, k, &outcome.rules)?;
    Ok(outcome.point)
}

/// Writes point `k`'s `points/<point>/rules.json`.
fn write_rules(sh: &StudyContext<'_>, k: PointKey, rules: &RulesFile) -> Result<(), Failure> {
    let dir = sh.out.join("points").join(k.dir_name());
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    fuzzy_irl::files::remove_stale_temporaries(&dir);
    let mut bytes = serde_json::to_vec_pretty(rules).context("cannot encode JSON")?;
    bytes.push(b'\n');
    let path = dir.join("rules.json");
    write_atomic(&path, &bytes).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Farms the `pending` points over the workers of `flags` (started here,
/// or by hand for `coordinator --study`): each worker gets one point at a
/// time, and its rules and figures are recorded as they come. A dead
/// worker's point goes to another; when every worker is gone, the points
/// left run in this process, on `pool`.
#[cfg(feature = "iceoryx2")]
pub(super) fn on_workers(
    flags: &crate::cli::procs::WorkerFlags,
    pending: &[PointKey],
    sh: &StudyContext<'_>,
    finished: &Finished<'_>,
    (pool, args): (&rayon::ThreadPool, &super::StudyArgs),
) -> Result<(), Failure> {
    use crate::cli::crew::{Crew, OfferedTables, finish_workers, on_transport};
    use fuzzy_irl::transport::messages::{Answer, Task, Workload};
    use fuzzy_irl::transport::remote::RemoteError;

    if pending.is_empty() {
        return Ok(());
    }
    let quiet = args.quiet;
    let workload = Workload::Study(Box::new(sh.job.clone()));
    let (opened, mut workers) =
        Crew::open(flags, workload, args.threads, quiet, OfferedTables::none())?;
    let tasks: Vec<Task> = pending.iter().map(|k| Task::Point(*k)).collect();
    let mut recorded = vec![false; pending.len()];
    // A failure to record a point ends the farm; it is the error returned.
    let mut failure: Option<Failure> = None;
    let farmed = on_transport!(opened, transport => {
        let mut transport = transport;
        let r = transport.farm(&tasks, |i, answer, progress| {
            let Answer::Point(outcome) = answer else {
                return Err(RemoteError::Message("a rule base's objectives for a point".into()));
            };
            let k = pending[i as usize];
            let done = write_rules(sh, k, &outcome.rules)
                .and_then(|()| finished(outcome.point.clone(), progress.running));
            match done {
                Ok(()) => {
                    recorded[i as usize] = true;
                    Ok(())
                }
                Err(e) => {
                    failure = Some(e);
                    Err(RemoteError::Message("a point could not be recorded".into()))
                }
            }
        });
        if let Err(e) = transport.stop() {
            fuzzy_irl::say!("warning: could not tell the workers to stop: {e}");
        }
        r
    });
    finish_workers(&mut workers);
    if let Some(e) = failure {
        return Err(e);
    }
    match farmed {
        Ok(_) => Ok(()),
        Err(RemoteError::NoWorkers) => {
            let left: Vec<PointKey> = pending
                .iter()
                .zip(&recorded)
                .filter(|(_, r)| !**r)
                .map(|(k, _)| *k)
                .collect();
            if !quiet {
                fuzzy_irl::say!(
                    "coordinator: every worker is gone; the {} point(s) left run in this process",
                    left.len()
                );
            }
            in_process(pool, &left, sh, finished)
        }
        Err(RemoteError::Interrupted) => {
            Err(anyhow::anyhow!(fuzzy_irl::interrupt::INTERRUPTED).into())
        }
        Err(e) => Err(anyhow::anyhow!("the study's workers: {e}").into()),
    }
}

/// Without a worker transport no worker starts.
#[cfg(not(feature = "iceoryx2"))]
pub(super) fn on_workers(
    _flags: &crate::cli::procs::WorkerFlags,
    _pending: &[PointKey],
    _sh: &StudyContext<'_>,
    _finished: &Finished<'_>,
    _with: (&rayon::ThreadPool, &super::StudyArgs),
) -> Result<(), Failure> {
    Err(crate::cli::usage_msg(
        "--workers: this fuzzy-irl was built without a worker transport".into(),
    ))
}
