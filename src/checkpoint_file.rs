//! The one reader and writer of the project's bincode state files: the
//! learning checkpoint (`irl::checkpoint`), the refine checkpoint
//! (`refine::checkpoint`) and the world-table cache (`survey::cache`).
//! Each is a value whose first field is its format tag (a version number
//! or a name), so a file of another format is named as such rather than
//! failing somewhere in its fields; each is read within
//! [`Limit::CHECKPOINT`], decoded in its one canonical encoding and whole
//! (no trailing bytes), and written atomically.

use std::fmt::Display;
use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::files::write_atomic;
use crate::input::{InputError, Limit, bincode_decoding, read_bytes_limited};

/// What kind of state file is read: its name in errors and its format tag.
#[derive(Debug, Clone, Copy)]
pub struct Kind<'a, H> {
    /// How errors name it: `a fuzzy-irl checkpoint`, `a refine checkpoint`,
    /// `a measured table`.
    pub what: &'a str,
    /// The format tag the file must lead with.
    pub format: H,
    /// What to do with a file of another format (`; delete it to
    /// rebuild`), or empty.
    pub other_format: &'a str,
}

/// Why a state file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The file could not be read or written.
    #[error("{file}: cannot access the file: {source}")]
    Io {
        /// The file.
        file: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The bytes are not a state file of the kind and format expected.
    #[error("{file}: {message}")]
    Format {
        /// The file.
        file: String,
        /// What was wrong.
        message: String,
    },
}

impl From<CheckpointError> for InputError {
    fn from(e: CheckpointError) -> Self {
        match e {
            CheckpointError::Io { file, source } => InputError::Io { file, source },
            CheckpointError::Format { file, message } => InputError::Parse { file, message },
        }
    }
}

/// Reads the state file at `path` of `kind`; `Ok(None)` when there is no
/// such file.
pub fn read_if_there<T, H>(path: &Path, kind: Kind<'_, H>) -> Result<Option<T>, CheckpointError>
where
    T: DeserializeOwned,
    H: DeserializeOwned + PartialEq + Display,
{
    let file = path.display().to_string();
    let f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(CheckpointError::Io { file, source }),
    };
    let bytes =
        read_bytes_limited(f, &file, Limit::CHECKPOINT).map_err(|e| CheckpointError::Format {
            file: file.clone(),
            message: e.to_string(),
        })?;
    decode(&bytes, &file, kind).map(Some)
}

/// Reads the state file at `path` of `kind` (a missing file is an error).
pub fn read<T, H>(path: &Path, kind: Kind<'_, H>) -> Result<T, CheckpointError>
where
    T: DeserializeOwned,
    H: DeserializeOwned + PartialEq + Display,
{
    read_if_there(path, kind)?.ok_or_else(|| CheckpointError::Io {
        file: path.display().to_string(),
        source: std::io::Error::from(std::io::ErrorKind::NotFound),
    })
}

/// Decodes the bytes of a state file of `kind` read from `file`: its
/// format tag first, then the whole value.
pub fn decode<T, H>(bytes: &[u8], file: &str, kind: Kind<'_, H>) -> Result<T, CheckpointError>
where
    T: DeserializeOwned,
    H: DeserializeOwned + PartialEq + Display,
{
    let format = |message: String| CheckpointError::Format {
        file: file.into(),
        message,
    };
    let (tag, _): (H, usize) = bincode::serde::decode_from_slice(bytes, bincode_decoding())
        .map_err(|e| format(format!("not {}: {e}", kind.what)))?;
    if tag != kind.format {
        return Err(format(format!(
            "not {} of this build (format {tag}, expected {}){}",
            kind.what, kind.format, kind.other_format
        )));
    }
    let (value, used): (T, usize) = bincode::serde::decode_from_slice(bytes, bincode_decoding())
        .map_err(|e| format(format!("not {}: {e}", kind.what)))?;
    if used != bytes.len() {
        return Err(format(format!(
            "not {}: {} trailing bytes",
            kind.what,
            bytes.len() - used
        )));
    }
    Ok(value)
}

/// Writes `value` to `path` as a state file (bincode, atomically).
pub fn write<T: Serialize>(path: &Path, value: &T) -> Result<(), CheckpointError> {
    let file = path.display().to_string();
    let bytes = bincode::serde::encode_to_vec(value, bincode::config::standard()).map_err(|e| {
        CheckpointError::Format {
            file: file.clone(),
            message: format!("cannot encode: {e}"),
        }
    })?;
    write_atomic(path, &bytes).map_err(|source| CheckpointError::Io { file, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, serde::Deserialize)]
    struct State {
        format: u32,
        n: u64,
    }

    const KIND: Kind<'static, u32> = Kind {
        what: "a test state",
        format: 3,
        other_format: "; delete it",
    };

    #[test]
    fn a_state_file_round_trips_and_each_fault_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.bin");
        assert!(read_if_there::<State, u32>(&path, KIND).unwrap().is_none());
        assert!(matches!(
            read::<State, u32>(&path, KIND),
            Err(CheckpointError::Io { .. })
        ));
        let s = State { format: 3, n: 42 };
        write(&path, &s).unwrap();
        assert_eq!(read::<State, u32>(&path, KIND).unwrap(), s);
        let bytes = std::fs::read(&path).unwrap();
        let e = decode::<State, u32>(&[bytes.clone(), vec![0]].concat(), "f", KIND)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "f: not a test state: 1 trailing bytes");
        let other = State { format: 2, n: 1 };
        write(&path, &other).unwrap();
        let e = read::<State, u32>(&path, KIND).unwrap_err().to_string();
        assert!(
            e.ends_with("not a test state of this build (format 2, expected 3); delete it"),
            "{e}"
        );
        let e = decode::<State, u32>(&[], "f", KIND)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("f: not a test state: "), "{e}");
    }
}
