//! Checkpoints: after each committed rule the coordinator's state is
//! written as bincode (temp file, then rename), so `learn --resume DIR`
//! continues exactly where the run stopped.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::checkpoint_file::{self, Kind};
use crate::config::Config;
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

/// Errors reading or writing a checkpoint: the one error of every state
/// file ([`crate::checkpoint_file`]).
pub use crate::checkpoint_file::CheckpointError;

/// The learning checkpoint as [`crate::checkpoint_file`] reads it.
const KIND: Kind<'static, u32> = Kind {
    what: "a fuzzy-irl checkpoint",
    format: CHECKPOINT_VERSION,
    other_format: "",
};

impl Checkpoint {
    /// Writes the checkpoint atomically.
    pub fn save(&self, path: &Path) -> Result<(), CheckpointError> {
        checkpoint_file::write(path, self)
    }

    /// Reads and checks a checkpoint.
    pub fn load(path: &Path) -> Result<Self, CheckpointError> {
        let cp: Self = checkpoint_file::read(path, KIND)?;
        cp.checked(&path.display().to_string())
    }

    /// Decodes and checks the bytes of a checkpoint read from `file`.
    pub fn from_bytes(bytes: &[u8], file: &str) -> Result<Self, CheckpointError> {
        let cp: Self = checkpoint_file::decode(bytes, file, KIND)?;
        cp.checked(file)
    }

    /// The checkpoint, if its configuration is valid.
    fn checked(self, file: &str) -> Result<Self, CheckpointError> {
        self.config
            .validate(file)
            .map_err(|e| CheckpointError::Format {
                file: file.into(),
                message: format!("not a fuzzy-irl checkpoint: its configuration is invalid: {e}"),
            })?;
        Ok(self)
    }
}
