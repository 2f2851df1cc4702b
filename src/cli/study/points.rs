//! Where a study's points run: on the farm of this process's threads
//! ([`in_process`]) or of worker processes ([`on_workers`], one point per
//! worker at a time, then this process's threads for the points left
//! when every worker is gone). Either way a point is the study job's
//! task ([`fuzzy_irl::study::StudyJob`] as a [`fuzzy_irl::farm::Job`]),
//! so its bytes are the same, and `finished` hears each one, one at a
//! time, after its rules are written.

use std::ops::ControlFlow;
use std::sync::Arc;

use anyhow::Context;

use fuzzy_irl::Problem;
use fuzzy_irl::farm::{Farm, FarmError};
use fuzzy_irl::files::write_atomic;
use fuzzy_irl::rules_file::RulesFile;
use fuzzy_irl::study::{PointKey, SharedProblem, StudyPoint};

use super::StudyContext;
use crate::cli::Failure;

/// What hears each finished point, with how many others are running.
pub(super) type Finished<'a> = dyn Fn(StudyPoint, usize) -> Result<(), Failure> + Sync + 'a;

/// Runs the `pending` points in this process: as many at once as `pool`
/// has threads. After the first error no point is started, the points
/// under way are still recorded, and the error is returned.
pub(super) fn in_process(
    pool: &rayon::ThreadPool,
    pending: &[PointKey],
    context: &StudyContext<'_>,
    finished: &Finished<'_>,
) -> Result<(), Failure> {
    pool.install(|| farm_points(&mut Farm::here(), pending, context, finished))
}

/// The problem the points share, this process's (`None` with
/// `[examples]`: each point's own table).
fn shared(sh: &StudyContext<'_>) -> SharedProblem {
    SharedProblem(match sh.job.config.examples {
        Some(_) => None,
        None => Some(sh.problem.clone() as Arc<dyn Problem + Send + Sync>),
    })
}

/// Runs the `pending` points on `farm`, writing each point's rules and
/// telling `finished` as they come.
fn farm_points(
    farm: &mut Farm<'_>,
    pending: &[PointKey],
    sh: &StudyContext<'_>,
    finished: &Finished<'_>,
) -> Result<(), Failure> {
    // A failure to record a point ends the farm; it is the error returned.
    let mut failure: Option<Failure> = None;
    let farmed = farm.run(sh.job, &shared(sh), pending, |i, outcome, progress| {
        let done = write_rules(sh, pending[i], &outcome.rules)
            .and_then(|()| finished(outcome.point, progress.running));
        match done {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                failure.get_or_insert(e);
                ControlFlow::Break(())
            }
        }
    });
    if let Some(e) = failure {
        return Err(e);
    }
    farmed.map_err(|e| match e {
        FarmError::Interrupted => anyhow::anyhow!(fuzzy_irl::interrupt::INTERRUPTED).into(),
        FarmError::Workers(why) => anyhow::anyhow!("the study's workers: {why}").into(),
        e => anyhow::anyhow!(e).into(),
    })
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

    if pending.is_empty() {
        return Ok(());
    }
    let quiet = args.run.quiet;
    let workload = fuzzy_irl::farm::workload_of(sh.job).map_err(|e| anyhow::anyhow!(e))?;
    // The transport lives on the pool's thread, where the farm falls back.
    pool.install(|| {
        let (opened, mut workers) = Crew::open(
            flags,
            workload,
            args.run.threads,
            quiet,
            OfferedTables::none(),
        )?;
        let farmed = on_transport!(opened, transport => {
            let mut transport = transport;
            let mut farm = Farm::on(&mut transport, |why: &str| {
                if !quiet {
                    fuzzy_irl::say!("coordinator: {why}");
                }
            });
            let r = farm_points(&mut farm, pending, sh, finished);
            drop(farm);
            if let Err(e) = transport.stop() {
                fuzzy_irl::say!("warning: could not tell the workers to stop: {e}");
            }
            r
        });
        finish_workers(&mut workers);
        farmed
    })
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
