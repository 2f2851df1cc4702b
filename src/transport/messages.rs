//! The messages of the island model, as plain values with a bincode
//! encoding. Every decoded message is checked before use.

use serde::{Deserialize, Serialize};

use crate::coverage::CoverageMask;

/// Starts a round: its number and the covered-example mask.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoundStart {
    /// Round number (the index of the rule being learned).
    pub round: u32,
    /// Examples covered by the rules committed so far.
    pub covered: CoverageMask,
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

/// Errors decoding a message.
#[derive(Debug, thiserror::Error)]
pub enum MessageError {
    /// Not a valid encoding.
    #[error("undecodable message: {0}")]
    Decode(String),
    /// Bytes left over after the message.
    #[error("{0} trailing bytes after the message")]
    Trailing(usize),
}

/// Encodes a message with bincode's standard configuration.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, MessageError> {
    bincode::serde::encode_to_vec(msg, bincode::config::standard())
        .map_err(|e| MessageError::Decode(e.to_string()))
}

/// Decodes a message; the whole slice must be one message.
pub fn decode<T: for<'de> Deserialize<'de>>(bytes: &[u8]) -> Result<T, MessageError> {
    let (msg, used) = bincode::serde::decode_from_slice(bytes, bincode::config::standard())
        .map_err(|e| MessageError::Decode(e.to_string()))?;
    if used != bytes.len() {
        return Err(MessageError::Trailing(bytes.len() - used));
    }
    Ok(msg)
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
        let mut c = CoverageMask::new(100);
        c.cover(7);
        let mut bytes = encode(&RoundStart {
            round: 3,
            covered: c,
        })
        .unwrap();
        bytes.push(0);
        assert!(matches!(
            decode::<RoundStart>(&bytes),
            Err(MessageError::Trailing(1))
        ));
        assert!(decode::<RoundStart>(&[0xff; 3]).is_err());
    }
}
