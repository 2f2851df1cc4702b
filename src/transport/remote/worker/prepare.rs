//! Getting ready for a workload: the score tables built, mapped from the
//! coordinator's file or copied from its bytes ([`prepare`]), and the
//! islands a start gives this worker ([`islands_of`]).

use super::*;
use crate::problem::world_table::MeasuredTable;
use std::sync::Arc;

/// Checks a start against the prepared problem; the islands `index` runs.
pub(super) fn islands_of(
    start: &StartMsg,
    config: &Config,
    eval: &Evaluator,
    index: u32,
) -> Result<Vec<u32>, RemoteError> {
    if start.covered.len() != eval.examples().len() {
        return Err(RemoteError::Setup(format!(
            "mask of {} examples for a problem of {}",
            start.covered.len(),
            eval.examples().len()
        )));
    }
    let k = config.islands.count as u32;
    if start.workers.len() != k as usize {
        return Err(RemoteError::Setup(
            "island assignment does not match the island count".into(),
        ));
    }
    Ok((0..k)
        .filter(|&i| start.workers[i as usize] == index)
        .collect())
}

/// The coordinator's score tables, as a prepare offers them.
#[derive(Clone, Copy)]
pub(super) struct SharedTables<'a> {
    /// A tables file on the coordinator's host.
    pub(super) file: Option<&'a std::path::Path>,
    /// The same tables' bytes.
    pub(super) bytes: Option<&'a [u8]>,
}

/// Builds (or keeps) the score tables for `config` and `evaluator`; with
/// `tables` (what the coordinator offers and the workload digest it must
/// carry), maps the coordinator's file, or else copies its bytes, and
/// builds them only if neither can be used (a file on another host is
/// not there: said only when no bytes came with it).
pub(super) fn prepare(
    cached: &mut CachedEvaluator,
    config: &Config,
    evaluator: EvaluatorKind,
    tables: Option<(SharedTables<'_>, u64, Option<Arc<MeasuredTable>>)>,
    who: &str,
) -> Result<(), RemoteError> {
    let fresh = !matches!(cached, Some((c, k, _)) if c == config && *k == evaluator);
    if fresh {
        config
            .validate("<coordinator>")
            .map_err(|e| RemoteError::Setup(e.to_string()))?;
        // A measured run's problem needs the table its workload carried: a
        // round's start alone cannot prepare it.
        let measured = tables.as_ref().and_then(|t| t.2.clone());
        if config.examples.is_some() != measured.is_some() {
            return Err(RemoteError::Setup(
                "a measured configuration ([examples]) needs its table, and only it may carry one"
                    .into(),
            ));
        }
        let problem = config
            .problem_with(measured)
            .map_err(|e| RemoteError::Setup(format!("the measured table: {e}")))?;
        let mapped = tables.and_then(|(shared, digest, _)| {
            let problem = problem.clone();
            let from_file = shared.file.map(|path| {
                Evaluator::from_tables_file(problem.clone(), config.delta, evaluator, path, digest)
            });
            match (from_file, shared.bytes) {
                (Some(Ok(eval)), _) => Some(eval),
                (file, Some(bytes)) => {
                    let why = match file {
                        Some(Err(e)) => format!(" (its file is not usable here: {e})"),
                        _ => String::new(),
                    };
                    match Evaluator::from_tables_bytes(
                        problem,
                        config.delta,
                        evaluator,
                        bytes,
                        digest,
                    ) {
                        Ok(eval) => {
                            crate::say!(
                                "{who}: using the score tables the coordinator sent ({} bytes){why}",
                                bytes.len()
                            );
                            Some(eval)
                        }
                        Err(e) => {
                            crate::say!("{who}: building the score tables here{why}: {e}");
                            None
                        }
                    }
                }
                (Some(Err(e)), None) => {
                    crate::say!("{who}: building the score tables here: {e}");
                    None
                }
                (None, None) => None,
            }
        });
        let eval = match mapped {
            Some(eval) => eval,
            None => Evaluator::build_shared(problem, config.delta, evaluator)
                .map_err(|e| RemoteError::Setup(e.to_string()))?,
        };
        *cached = Some((config.clone(), evaluator, eval));
    }
    Ok(())
}
