//! The one encoding of everything that crosses a process boundary (the
//! transport's messages, a farmed job's payloads): bincode's standard
//! configuration, decoded with [`bincode_decoding`]'s size
//! limit and refused unless in its one canonical form.

use serde::{Deserialize, Serialize};

/// Errors decoding a message or payload.
#[derive(Debug, thiserror::Error)]
pub enum WireError {
    /// Not a valid encoding.
    #[error("undecodable message: {0}")]
    Decode(String),
    /// Bytes left over after the message.
    #[error("{0} trailing bytes after the message")]
    Trailing(usize),
    /// A valid message in a form `encode` never writes (a number in more
    /// bytes than it needs): refused, so each message has one encoding.
    #[error("a message not in its one canonical encoding")]
    NotCanonical,
}

/// Encodes a value with bincode's standard configuration.
pub fn encode<T: Serialize + ?Sized>(msg: &T) -> Result<Vec<u8>, WireError> {
    bincode::serde::encode_to_vec(msg, bincode::config::standard())
        .map_err(|e| WireError::Decode(e.to_string()))
}

/// Decodes a value; the whole slice must be one value, in the one
/// encoding [`encode`] gives it (bincode's varints also read numbers
/// written in more bytes than needed; those are refused), so a decoded
/// value always re-encodes to the bytes it came from.
pub fn decode<T: Serialize + for<'de> Deserialize<'de>>(bytes: &[u8]) -> Result<T, WireError> {
    let (msg, used) = bincode::serde::decode_from_slice(bytes, bincode_decoding())
        .map_err(|e| WireError::Decode(e.to_string()))?;
    if used != bytes.len() {
        return Err(WireError::Trailing(bytes.len() - used));
    }
    if encode(&msg)? != bytes {
        return Err(WireError::NotCanonical);
    }
    Ok(msg)
}

/// The most bytes a bincode decoder of outside data (a checkpoint, a
/// transport message) may claim for what it decodes: without a limit a
/// length prefix of 2^60 makes bincode allocate that much before it finds
/// the input too short (the fuzz campaign's first find).
pub const DECODE_LIMIT_BYTES: usize = 256 << 20;

/// The bincode configuration of every decoder of outside data: the
/// standard encoding (what every encoder writes) with
/// [`DECODE_LIMIT_BYTES`]; a claim beyond it is a decode error.
pub fn bincode_decoding() -> bincode::config::Configuration<
    bincode::config::LittleEndian,
    bincode::config::Varint,
    bincode::config::Limit<DECODE_LIMIT_BYTES>,
> {
    bincode::config::standard().with_limit::<DECODE_LIMIT_BYTES>()
}

/// FNV-1a of `bytes`: stable across processes, hosts and builds (the
/// digests of workloads and starts, and the keyed random streams).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}
