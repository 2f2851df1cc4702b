//! Reading files from outside (configurations, study files, environments,
//! rule bases): the one error type of a bad input file, which names the
//! file, the field and what was expected.

use std::path::Path;

/// An error in an input file: which file, which field, why.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be read.
    #[error("{file}: cannot read the file")]
    Io {
        /// The file.
        file: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not valid for its format (syntax, unknown key, type).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// The parser's message, with line, column and key where it has them.
        message: String,
    },
    /// The file is larger than what is read for its kind.
    #[error("{file}: larger than the {limit} limit of {what}; refused")]
    TooLarge {
        /// The file.
        file: String,
        /// The limit.
        limit: Limit,
        /// What kind of file it is.
        what: &'static str,
    },
    /// A value is not acceptable.
    #[error("{file}: field `{field}`: {reason}")]
    Invalid {
        /// The file (or the command-line flag that set the value).
        file: String,
        /// Dotted path of the field, e.g. `ga.population` or `wall[1].points_m[2]`.
        field: String,
        /// What is wrong: what was expected, and what was found.
        reason: String,
    },
}

impl InputError {
    /// An [`InputError::Invalid`] whose reason is "expected `expected`".
    pub fn expected(file: &str, field: &str, expected: impl std::fmt::Display) -> Self {
        Self::Invalid {
            file: file.to_string(),
            field: field.to_string(),
            reason: format!("expected {expected}"),
        }
    }
}

/// The most bytes read from one input file of a kind, and that kind's
/// name: a file beyond it is refused before it is parsed, so no input
/// makes the process take unbounded memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limit {
    /// Bytes.
    pub bytes: u64,
    /// What kind of file, for the message.
    pub what: &'static str,
}

impl Limit {
    /// A learner configuration or a study file (TOML): 1 MiB.
    pub const CONFIG: Limit = Limit {
        bytes: 1 << 20,
        what: "a configuration file",
    };
    /// A map (TOML): 4 MiB (a procedural map is a few kB).
    pub const MAP: Limit = Limit {
        bytes: 4 << 20,
        what: "a map file",
    };
    /// `rules.json` or `study.json`: 64 MiB.
    pub const JSON: Limit = Limit {
        bytes: 64 << 20,
        what: "a rules or study file",
    };
    /// A checkpoint: 1 GiB.
    pub const CHECKPOINT: Limit = Limit {
        bytes: 1 << 30,
        what: "a checkpoint",
    };
    /// `eval`'s CSV rows: 256 MiB.
    pub const ROWS: Limit = Limit {
        bytes: 256 << 20,
        what: "eval's input rows",
    };
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.bytes >= 1 << 30 {
            write!(f, "{} GiB", self.bytes >> 30)
        } else {
            write!(f, "{} MiB", self.bytes >> 20)
        }
    }
}

/// Reads at most `limit.bytes` from `reader` (named `file`).
pub fn read_bytes_limited(
    reader: impl std::io::Read,
    file: &str,
    limit: Limit,
) -> Result<Vec<u8>, InputError> {
    use std::io::Read;
    let mut bytes = Vec::new();
    reader
        .take(limit.bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|source| InputError::Io {
            file: file.into(),
            source,
        })?;
    if bytes.len() as u64 > limit.bytes {
        return Err(InputError::TooLarge {
            file: file.into(),
            limit,
            what: limit.what,
        });
    }
    Ok(bytes)
}

/// Reads an input file of at most `limit`: its name for errors and its
/// text (which must be UTF-8).
pub fn read_input(path: &Path, limit: Limit) -> Result<(String, String), InputError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|source| InputError::Io {
        file: file.clone(),
        source,
    })?;
    let bytes = read_bytes_limited(f, &file, limit)?;
    let text = String::from_utf8(bytes).map_err(|e| InputError::Parse {
        file: file.clone(),
        message: format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
    })?;
    Ok((file, text))
}

// The decoding limit of outside data is the wire's (the transport crate
// decodes its messages with it, the checkpoints here with the same).
pub use crate::wire::{DECODE_LIMIT_BYTES, bincode_decoding};
