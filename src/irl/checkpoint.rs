//! Checkpoints: after each committed rule the coordinator's state is
//! written as bincode (temp file, then rename), so `learn --resume DIR`
//! continues exactly where the run stopped.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::checkpoint_file::{self, Kind};
use crate::config::Config;
use crate::genome::GenomeLayout;
use crate::irl::LearnState;

/// Format version of the checkpoint file (3: the forward model's
/// `front_horizon_s`; 2: the configuration's `[examples]`).
pub const CHECKPOINT_VERSION: u32 = 3;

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

    /// The checkpoint, if its configuration is valid and its rules are
    /// rules of that configuration (a state spliced from a run of another
    /// configuration, say four inputs under five, is refused here, naming
    /// the rule; the coverage mask is checked against the problem built,
    /// by [`crate::irl::Learner::resume`]).
    fn checked(self, file: &str) -> Result<Self, CheckpointError> {
        let format = |message: String| CheckpointError::Format {
            file: file.into(),
            message,
        };
        self.config.validate(file).map_err(|e| {
            format(format!(
                "not a fuzzy-irl checkpoint: its configuration is invalid: {e}"
            ))
        })?;
        let layout = GenomeLayout::new(&self.config.inputs(), &self.config.outputs());
        if let Some((i, r)) = self
            .state
            .rules
            .iter()
            .enumerate()
            .find(|(_, r)| !layout.is_valid(&r.genes))
        {
            return Err(format(format!(
                "state.rules[{i}].genes: expected a rule of the checkpoint's configuration ({} inputs, {} genes on its grid), got {} genes {:?}: a checkpoint of another configuration",
                layout.n_inputs(),
                layout.genes(),
                r.genes.len(),
                r.genes
            )));
        }
        Ok(self)
    }
}
