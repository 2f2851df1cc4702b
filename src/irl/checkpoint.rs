//! Checkpoints: after each committed rule the coordinator's state is
//! written as bincode (temp file, then rename), so `learn --resume DIR`
//! continues exactly where the run stopped.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::files::write_atomic;
use crate::irl::LearnState;

/// Format version of the checkpoint file (2: the configuration's
/// `[examples]`).
pub const CHECKPOINT_VERSION: u32 = 2;

/// File name of the checkpoint inside a run directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// Everything needed to resume a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// [`CHECKPOINT_VERSION`] when written.
    pub version: u32,
    /// The configuration of the run (with command-line overrides applied).
    pub config: Config,
    /// The coordinator's state after the last committed rule.
    pub state: LearnState,
    /// Learning wall time spent before this checkpoint, s.
    pub learn_wall_s: f64,
}

/// Errors reading or writing a checkpoint.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The file could not be read or written.
    #[error("{file}: cannot access the checkpoint")]
    Io {
        /// The file.
        file: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not a checkpoint of this version.
    #[error("{file}: not a fuzzy-irl checkpoint: {message}")]
    Format {
        /// The file.
        file: String,
        /// What was wrong.
        message: String,
    },
}

impl Checkpoint {
    /// Writes the checkpoint atomically.
    pub fn save(&self, path: &Path) -> Result<(), CheckpointError> {
        let file = path.display().to_string();
        let bytes =
            bincode::serde::encode_to_vec(self, bincode::config::standard()).map_err(|e| {
                CheckpointError::Format {
                    file: file.clone(),
                    message: e.to_string(),
                }
            })?;
        write_atomic(path, &bytes).map_err(|source| CheckpointError::Io { file, source })
    }

    /// Reads and checks a checkpoint.
    pub fn load(path: &Path) -> Result<Self, CheckpointError> {
        let file = path.display().to_string();
        let f = std::fs::File::open(path).map_err(|source| CheckpointError::Io {
            file: file.clone(),
            source,
        })?;
        let bytes = crate::input::read_bytes_limited(f, &file, crate::input::Limit::CHECKPOINT)
            .map_err(|e| CheckpointError::Format {
                file: file.clone(),
                message: e.to_string(),
            })?;
        Self::from_bytes(&bytes, &file)
    }

    /// Decodes and checks the bytes of a checkpoint read from `file`.
    pub fn from_bytes(bytes: &[u8], file: &str) -> Result<Self, CheckpointError> {
        let format = |message: String| CheckpointError::Format {
            file: file.into(),
            message,
        };
        // The version leads, so an older format is named as such rather
        // than failing somewhere in its fields.
        let (version, _): (u32, usize) =
            bincode::serde::decode_from_slice(bytes, crate::input::bincode_decoding())
                .map_err(|e| format(e.to_string()))?;
        if version != CHECKPOINT_VERSION {
            return Err(format(format!(
                "version {version}, expected {CHECKPOINT_VERSION}"
            )));
        }
        let (cp, used): (Checkpoint, usize) =
            bincode::serde::decode_from_slice(bytes, crate::input::bincode_decoding())
                .map_err(|e| format(e.to_string()))?;
        if used != bytes.len() {
            return Err(format(format!("{} trailing bytes", bytes.len() - used)));
        }
        if cp.version != CHECKPOINT_VERSION {
            return Err(format(format!(
                "version {}, expected {CHECKPOINT_VERSION}",
                cp.version
            )));
        }
        cp.config
            .validate(file)
            .map_err(|e| format(format!("its configuration is invalid: {e}")))?;
        Ok(cp)
    }
}
