//! Learning rounds on worker processes, over the transport crate that
//! knows nothing of them: the learning workload as it travels
//! ([`learn_workload`]), a worker's islands ([`prepare`], the
//! transport's [`PreparedRounds`]), and the coordinator's [`Transport`]
//! over [`RemoteTransport`], which carries a round's start out and its
//! islands' results back as bytes.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::fitness::{Evaluator, EvaluatorKind};
use crate::ga::archipelago::{IslandResult, run_islands};
use crate::irl::rounds::{RoundStart, Transport, TransportError};
use crate::problem::world_table::MeasuredTable;
use crate::transport::farm::Payload;
use crate::transport::messages::{MessageError, Workload};
use crate::transport::remote::coordinator::Round;
use crate::transport::remote::rounds::{Exchange, PreparedRounds, SharedTables};
use crate::transport::remote::{CoordinatorLink, RemoteError, RemoteTransport};
use crate::wire::{decode, encode};

/// What a learning workload's islands work on: the run's configuration,
/// its evaluator and, with `[examples]`, the measured table the examples
/// score by (built once, by the coordinator: a worker needs it for ASF).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnSpec {
    /// The run's configuration.
    pub config: Config,
    /// The evaluator.
    pub evaluator: EvaluatorKind,
    /// The measured table of a measured configuration.
    pub measured: Option<MeasuredTable>,
}

/// The workers' workload of a learning run of `config` with `evaluator`
/// (and `measured`, the table of a measured configuration).
pub fn learn_workload(
    config: &Config,
    evaluator: EvaluatorKind,
    measured: Option<&MeasuredTable>,
) -> Result<Workload, MessageError> {
    /// [`LearnSpec`] borrowed: the same encoding, without a copy of the
    /// table.
    #[derive(Serialize)]
    struct Borrowed<'a> {
        config: &'a Config,
        evaluator: EvaluatorKind,
        measured: Option<&'a MeasuredTable>,
    }
    let spec = encode(&Borrowed {
        config,
        evaluator,
        measured,
    })?;
    Ok(Workload::Learn {
        islands: config.islands.count as u32,
        spec: Payload(spec),
    })
}

/// A worker's islands of a learning workload: the configuration and the
/// evaluator built (or mapped) for it.
struct Islands {
    config: Config,
    eval: Evaluator,
}

/// Gets a worker ready for the learning workload `spec` (the transport's
/// [`crate::transport::remote::rounds::LearningKind`]): its score tables
/// mapped from the coordinator's file, or copied from its bytes, or
/// built here when neither can be used. `digest` is the workload's, which
/// the tables carry; `who` names the worker in log lines.
pub fn prepare(
    spec: &[u8],
    tables: SharedTables<'_>,
    digest: u64,
    who: &str,
) -> Result<Box<dyn PreparedRounds>, String> {
    let spec: LearnSpec = decode(spec).map_err(|e| format!("a learning workload: {e}"))?;
    let LearnSpec {
        config,
        evaluator,
        measured,
    } = spec;
    config
        .validate("<coordinator>")
        .map_err(|e| e.to_string())?;
    if config.examples.is_some() != measured.is_some() {
        return Err(
            "a measured configuration ([examples]) needs its table, and only it may carry one"
                .into(),
        );
    }
    let problem = config
        .problem_with(measured.map(Arc::new))
        .map_err(|e| format!("the measured table: {e}"))?;
    let eval = match offered_tables(&problem, (&config, evaluator), tables, digest, who) {
        Some(eval) => eval,
        None => {
            Evaluator::build_shared(problem, config.delta, evaluator).map_err(|e| e.to_string())?
        }
    };
    Ok(Box::new(Islands { config, eval }))
}

/// The evaluator of `problem` (for `config` and `evaluator`) over the
/// tables the coordinator offers, which carry the workload's `digest`:
/// its file mapped, or else its bytes copied; `None` if neither can be
/// used (a file on another host is not there: said only when no bytes
/// came with it).
fn offered_tables(
    problem: &Arc<dyn crate::problem::Problem + Send + Sync>,
    (config, evaluator): (&Config, EvaluatorKind),
    shared: SharedTables<'_>,
    digest: u64,
    who: &str,
) -> Option<Evaluator> {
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
                problem.clone(),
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
}

impl PreparedRounds for Islands {
    fn run(
        &self,
        start: &[u8],
        islands: u32,
        mine: &[u32],
        exchange: &mut Exchange<'_>,
    ) -> Result<Vec<(u32, Payload)>, RemoteError> {
        let start: RoundStart =
            decode(start).map_err(|e| RemoteError::Setup(format!("a round's start: {e}")))?;
        if start.covered.len() != self.eval.examples().len() {
            return Err(RemoteError::Setup(format!(
                "mask of {} examples for a problem of {}",
                start.covered.len(),
                self.eval.examples().len()
            )));
        }
        if islands as usize != self.config.islands.count {
            return Err(RemoteError::Setup(
                "island assignment does not match the island count".into(),
            ));
        }
        let view = self.eval.view(&start.covered);
        let spec = crate::irl::rounds::in_process::round_spec(&self.config, start.round, &view);
        let results = run_islands(&self.eval, spec, mine, |generation, out| {
            exchange(generation, out)
        })?;
        results
            .into_iter()
            .map(|r| {
                let bytes = encode(&r).map_err(|e| RemoteError::Message(e.to_string()))?;
                Ok((r.island, Payload(bytes)))
            })
            .collect()
    }

    fn plausible(&self, genomes: &[Vec<u16>]) -> bool {
        genomes.len() <= self.config.ga.population
            && genomes.iter().all(|g| self.eval.layout().is_valid(g))
    }
}

impl<L: CoordinatorLink> Transport for RemoteTransport<L> {
    fn run_round(&mut self, start: &RoundStart) -> Result<Vec<IslandResult>, TransportError> {
        let bytes = encode(start).map_err(|e| TransportError::Protocol(e.to_string()))?;
        let answers = self.run_learning_round(Round {
            round: start.round,
            start: &bytes,
        })?;
        answers
            .iter()
            .enumerate()
            .map(|(i, answer)| {
                let r: IslandResult = decode(&answer.0)
                    .map_err(|e| TransportError::Protocol(format!("island {i}'s result: {e}")))?;
                if r.island != i as u32 || r.round != start.round {
                    return Err(TransportError::Protocol(format!(
                        "island {i}'s result is island {}'s of round {}",
                        r.island, r.round
                    )));
                }
                Ok(r)
            })
            .collect()
    }

    fn close(&mut self) -> Result<(), TransportError> {
        Ok(self.stop()?)
    }

    fn messaging_s_per_round(&self) -> Option<f64> {
        Some(self.messaging_per_round_s())
    }
}

impl From<RemoteError> for TransportError {
    fn from(e: RemoteError) -> Self {
        match e {
            RemoteError::Timeout { what, seconds } => TransportError::Timeout { what, seconds },
            RemoteError::NotAdmitted { run, seconds } => TransportError::Timeout {
                what: format!("a coordinator of run {run} to admit this worker"),
                seconds,
            },
            RemoteError::NoWorkers => {
                TransportError::Unavailable(RemoteError::NoWorkers.to_string())
            }
            other => TransportError::Io(other.to_string()),
        }
    }
}
