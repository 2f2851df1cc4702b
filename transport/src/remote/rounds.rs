//! A learning workload on a worker, as the transport sees it: something
//! that runs some islands of a round from the round's encoded start,
//! handing the transport its emigrants at each migration boundary and
//! taking back their immigrants ([`PreparedRounds`]). What an island, a
//! start or a result is, the library says (its `irl::remote`); the
//! transport routes the migrants around the ring, watches the
//! coordinator, and sends the encoded results.

use std::path::Path;

use super::RemoteError;
use crate::farm::Payload;

/// Emigrants of one island at a migration boundary: the island, and its
/// migrants as grid-index genomes. Island `i` sends to `(i + 1) % K`.
pub type Emigrants = (u32, Vec<Vec<u16>>);

/// Routes one boundary's emigrants and gives back the immigrants of the
/// islands run here, once they came: called with the generation after
/// which they were sent. An error ends the round (the coordinator is
/// gone, or started it anew).
pub type Exchange<'a> = dyn FnMut(u32, Vec<Emigrants>) -> Result<Vec<Emigrants>, RemoteError> + 'a;

/// A learning workload a worker got ready for (its score tables built).
pub trait PreparedRounds: Send {
    /// Runs the islands `mine` (of `islands` in the round) of the round
    /// `start` encodes: each island's encoded result, with its index.
    /// `exchange` is called at every migration boundary. A start it cannot
    /// use is [`RemoteError::Setup`]; an error of `exchange` ends the
    /// round with it.
    fn run(
        &self,
        start: &[u8],
        islands: u32,
        mine: &[u32],
        exchange: &mut Exchange<'_>,
    ) -> Result<Vec<(u32, Payload)>, RemoteError>;

    /// Whether `genomes` could be one island's migrants in this workload
    /// (no more than a population of them, each well-formed): a worker
    /// drops a migration that could not.
    fn plausible(&self, genomes: &[Vec<u16>]) -> bool;
}

/// The coordinator's score tables, as its prepare offers them (opaque
/// here: the library's evaluator reads them).
#[derive(Debug, Clone, Copy, Default)]
pub struct SharedTables<'a> {
    /// A tables file on the coordinator's host.
    pub file: Option<&'a Path>,
    /// The same tables' bytes.
    pub bytes: Option<&'a [u8]>,
}

/// How a worker gets ready for a learning workload: from its encoded
/// spec ([`crate::messages::Workload::Learn`]), the tables the
/// coordinator offers, the workload's digest (which the tables carry) and
/// who it is in log lines. `Err`: why it cannot.
pub type LearningKind = fn(
    spec: &[u8],
    tables: SharedTables<'_>,
    digest: u64,
    who: &str,
) -> Result<Box<dyn PreparedRounds>, String>;
