//! The messages of the island model, as plain values with a bincode
//! encoding: the protocol between a coordinator and its worker processes ([`CoordMsg`],
//! [`WorkerMsg`], [`Migration`]), the same whatever carries the bytes.
//! Every decoded message is checked before use.

use serde::{Deserialize, Serialize};

pub use crate::farm::{Answer, Payload};
use crate::wire::fnv1a;
pub use crate::wire::{WireError as MessageError, decode, encode};

/// What the workers of a run work on: the two GA stages share the
/// workers, their admission, their supervision and the channels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Workload {
    /// The IRL stage: islands evolve the next rule each round. The
    /// worker's [`crate::remote::worker::Skills::learning`] gets it ready.
    Learn {
        /// The islands of each round.
        islands: u32,
        /// What the islands work on (the library's configuration,
        /// evaluator and measured table), encoded.
        spec: Payload,
    },
    /// A farmed job (the library's `farm::Job`: a refinement's rule bases, a
    /// study's points, a world table's look-aheads), as bytes: the
    /// worker's [`crate::farm::JobKinds`] gets it ready by its kind.
    Job {
        /// The job's kind.
        kind: String,
        /// The job, encoded.
        spec: Payload,
    },
}

impl Workload {
    /// The workload of a farmed job as the workers get it: its kind and
    /// its encoding.
    pub fn of_job(job: &crate::farm::WireJob) -> Self {
        Workload::Job {
            kind: job.kind.to_string(),
            spec: job.spec.clone(),
        }
    }

    /// A digest of the workload (FNV-1a of its encoding), echoed in every
    /// message about it.
    pub fn digest(&self) -> u64 {
        fnv1a(&encode(self).unwrap_or_default())
    }
}

/// The version of these messages, sent in every hello: a coordinator
/// refuses a worker of another (a binary of another build) at once,
/// rather than waiting on answers it cannot read. Raised whenever a
/// message changes (9: the library's job specifications carry the forward
/// model's `front_horizon_s`; 8: a learning workload and its rounds' starts and
/// results are bytes the transport does not read; 7: every farmed job is one opaque workload, its
/// tasks and answers bytes; 6: a measured table's look-aheads are tasks; 5: work
/// is handed out as typed tasks, and a study is a workload; 4: a refine batch carries racing bounds; 3: the refine settings say the selection; 2: the
/// learning workload carries a measured table).
pub const PROTOCOL: u32 = 9;

/// Tasks for one worker (a share of a batch).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TasksMsg {
    /// The worker that is to do them (the others ignore the message).
    pub worker: u32,
    /// The batch they belong to (refining: one per generation; a study:
    /// one for all its points), counting up.
    pub batch: u64,
    /// [`Workload::digest`] of the prepared workload.
    pub workload: u64,
    /// `(index in the batch, encoded task)`.
    pub tasks: Vec<(u32, Payload)>,
    /// The run's secret.
    pub secret: u64,
}

/// A worker's answers for a [`TasksMsg`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnswersMsg {
    /// The worker.
    pub worker: u32,
    /// The batch.
    pub batch: u64,
    /// `(index in the batch, answer)`.
    pub answers: Vec<(u32, Answer)>,
}

/// Migrants sent from one island to its neighbour.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Migration {
    /// Round they belong to.
    pub round: u32,
    /// Generation after which they were sent.
    pub generation: u32,
    /// Sending island.
    pub from: u32,
    /// Receiving island.
    pub to: u32,
    /// Identifies the round start the migrants belong to (a digest), so
    /// migrants of another start are never applied.
    pub tag: u64,
    /// Grid-index genomes.
    pub genomes: Vec<Vec<u16>>,
}

/// Messages from the coordinator to the workers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum CoordMsg {
    /// Get ready for this workload now (for learning: build the score
    /// tables, so the rounds do not include them), and say
    /// [`WorkerMsg::Ready`].
    Prepare {
        /// What the run works on.
        workload: Workload,
        /// The run's secret.
        secret: u64,
        /// A file holding the learning workload's score tables, written by
        /// the coordinator on its host (`Evaluator::write_tables_file`): a
        /// worker that can read it maps it instead of building its own;
        /// one that cannot (another host) builds them.
        #[serde(default)]
        tables_file: Option<String>,
        /// The same tables' bytes (`Evaluator::tables_bytes`), sent over
        /// a transport that may reach other hosts when they are small (the
        /// `scan` evaluator's), so a worker that cannot map the file uses
        /// them instead of building its own; `None` otherwise.
        #[serde(default, with = "serde_bytes")]
        tables: Option<Vec<u8>>,
    },
    /// Run a round (learning).
    Start(Box<StartMsg>),
    /// Do these tasks (refining, a study).
    Tasks(TasksMsg),
    /// Exit.
    Stop,
    /// Admits a worker that said [`WorkerMsg::Hello`].
    Welcome {
        /// The worker's nonce from its hello.
        nonce: u64,
        /// Its index.
        index: u32,
        /// The number of workers.
        workers: u32,
        /// The run's secret.
        secret: u64,
    },
    /// Tells a worker it was taken for dead (it was stopped, or silent,
    /// too long) and its islands were given to others: it is to exit
    /// without answering anything more.
    Dismiss {
        /// The worker.
        worker: u32,
        /// The run's secret.
        secret: u64,
    },
}

/// Messages from a worker to the coordinator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum WorkerMsg {
    /// The worker's score tables are built.
    Ready {
        /// The worker.
        worker: u32,
        /// Its threads (how many rule bases it drives at once).
        threads: u32,
    },
    /// A round's results.
    Result(ResultMsg),
    /// Answers to tasks it was sent.
    Answers(AnswersMsg),
    /// A worker started by hand asks to join.
    Hello {
        /// Its process id.
        pid: u32,
        /// A number to recognise the answer by.
        nonce: u64,
        /// The [`PROTOCOL`] it speaks: a coordinator refuses another.
        protocol: u32,
    },
}

/// Everything a worker needs to run its islands of one round.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartMsg {
    /// Round number.
    pub round: u32,
    /// [`Workload::digest`] of the learning workload it is a round of.
    pub workload: u64,
    /// What the round starts from (the library's round start: the
    /// examples covered so far), encoded.
    pub start: Payload,
    /// `workers[k]` is the worker that runs island `k`.
    pub workers: Vec<u32>,
    /// The run's secret, known to the coordinator and the workers it
    /// starts (environment variable [`crate::supervise::SECRET_ENV`]); a start without it is
    /// dropped. Not security, but it keeps a stray or misbehaving process
    /// that publishes plausible messages from driving the workers.
    pub secret: u64,
}

impl StartMsg {
    /// A digest of what the round's results depend on (round, workload,
    /// start, assignment), echoed in every result, so a
    /// result computed for another start is never applied.
    pub fn digest(&self) -> u64 {
        fnv1a(&encode(self).unwrap_or_default())
    }
}

/// A worker's answer for a round.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResultMsg {
    /// The worker.
    pub worker: u32,
    /// The round.
    pub round: u32,
    /// [`StartMsg::digest`] of the start it answers.
    pub digest: u64,
    /// Seconds the worker spent on the round, from receiving the start to
    /// sending this (evolution, plus waiting for migrants).
    pub compute_s: f64,
    /// One result per island the worker ran: `(island, encoded result)`.
    pub results: Vec<(u32, Payload)>,
}

/// Checks a run id: ASCII letters, digits, `-`, `_`, `.`; 1 to 64 characters.
pub fn check_run_id(id: &str) -> Result<(), String> {
    let ok = !id.is_empty()
        && id.len() <= 64
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "expected 1 to 64 ASCII letters, digits, '-', '_' or '.', got {id:?}"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn migration_round_trips(round in any::<u32>(), generation in any::<u32>(),
                                 genomes in proptest::collection::vec(proptest::collection::vec(any::<u16>(), 12), 0..6)) {
            let m = Migration { round, generation, from: 1, to: 2, tag: 9, genomes };
            let back: Migration = decode(&encode(&m).unwrap()).unwrap();
            prop_assert_eq!(back, m);
        }
    }

    #[test]
    fn garbage_and_trailing_bytes_are_rejected() {
        let m = Migration {
            round: 3,
            generation: 1,
            from: 0,
            to: 1,
            tag: 7,
            genomes: vec![vec![1, 2, 3]],
        };
        let mut bytes = encode(&m).unwrap();
        bytes.push(0);
        assert!(matches!(
            decode::<Migration>(&bytes),
            Err(MessageError::Trailing(1))
        ));
        assert!(decode::<Migration>(&[0xff; 3]).is_err());
    }

    #[test]
    fn a_number_in_more_bytes_than_it_needs_is_refused() {
        let m = Migration {
            round: 5,
            generation: 1,
            from: 0,
            to: 1,
            tag: 2,
            genomes: vec![vec![3; 12]],
        };
        let bytes = encode(&m).unwrap();
        assert_eq!(bytes[0], 5);
        // Round 5 as a two-byte varint (marker 251, then 5 as a u16).
        let long = [&[251, 5, 0][..], &bytes[1..]].concat();
        let (lenient, _): (Migration, usize) =
            bincode::serde::decode_from_slice(&long, bincode::config::standard()).unwrap();
        assert_eq!(lenient, m, "bincode alone reads it");
        assert!(matches!(
            decode::<Migration>(&long),
            Err(MessageError::NotCanonical)
        ));
        assert_eq!(decode::<Migration>(&bytes).unwrap(), m);
    }
}
