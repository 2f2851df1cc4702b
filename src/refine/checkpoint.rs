//! The refine stage's checkpoint (`RefineCheckpoint`, rewritten
//! atomically after every generation) and what it says of the passes
//! (`PassProgress`, `PassSummary`).

use super::*;

/// Format tag of a refine checkpoint. Version 7: the input's
/// configuration says the forward model's `front_horizon_s`. Version 6: the settings say the
/// racing and the restarts, the state and the passes the runs driven. Version 5: the settings say the
/// selection and the state the floor of completed runs. Version 4: the
/// learner's config holds `[examples]`. Version 3: it says which pass of how
/// many it is ([`PassProgress`]). Version 2: runs complete by going round
/// their route (`sim::route`); a version-1 checkpoint holds objectives
/// counted the old way. Older ones are refused rather than resumed.
pub const REFINE_CHECKPOINT_FORMAT: &str = "fuzzy-irl/refine-checkpoint/7";

/// What one pass of a refinement came to (pass `k + 1` refines pass `k`'s
/// rule base with the same settings and seed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PassSummary {
    /// The pass's input rule base on the suite.
    pub input: Objectives,
    /// The rule base it wrote, on the suite.
    pub chosen: Objectives,
    /// True when it wrote its input unchanged.
    pub kept_input: bool,
    /// Indices (into the pass's input) of the rules it kept.
    pub kept: Vec<usize>,
    /// Rule bases it drove (fully or, stopped by racing, in part).
    pub evaluations: u64,
    /// Runs it drove (what the budget counts).
    pub runs_driven: u64,
    /// Each restart's best on the suite at the pass's end, restart 0 first.
    pub restarts: Vec<Objectives>,
    /// Its wall time, s.
    pub wall_s: f64,
}

/// Where a refinement of several passes stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PassProgress {
    /// This pass, from 1.
    pub pass: u32,
    /// Passes in all.
    pub passes: u32,
    /// Per rule of this pass's input: its index in the first pass's input.
    pub lineage: Vec<usize>,
    /// The passes done, first to last.
    pub done: Vec<PassSummary>,
    /// Wall time when this pass began (all passes before it), s.
    pub began_wall_s: f64,
}

impl PassProgress {
    /// The first of `passes` passes over an input of `rules` rules.
    pub fn first(passes: u32, rules: usize) -> Self {
        Self {
            pass: 1,
            passes,
            lineage: (0..rules).collect(),
            done: Vec::new(),
            began_wall_s: 0.0,
        }
    }
}

/// Everything a resume needs: the input, the settings, the state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefineCheckpoint {
    /// [`REFINE_CHECKPOINT_FORMAT`].
    pub format: String,
    /// The rules refined, whole.
    pub input: RulesFile,
    /// Which suite (a name or a folder) it is refined on.
    pub suite: String,
    /// The names of the suite's maps, to check a resume sees the same ones.
    pub maps: Vec<String>,
    /// The settings.
    pub settings: RefineSettings,
    /// The seed.
    pub seed: u64,
    /// The state after the last generation done.
    pub state: RefineState,
    /// Wall time spent before this checkpoint, s (all passes).
    pub wall_s: f64,
    /// Which pass this is.
    pub passes: PassProgress,
}

/// The refine checkpoint as [`crate::checkpoint_file`] reads it.
fn kind() -> crate::checkpoint_file::Kind<'static, String> {
    crate::checkpoint_file::Kind {
        what: "a refine checkpoint",
        format: REFINE_CHECKPOINT_FORMAT.into(),
        other_format: " (written by another build: refine again without --resume)",
    }
}

impl RefineCheckpoint {
    /// Writes it atomically.
    pub fn save(&self, path: &Path) -> Result<(), RefineError> {
        Ok(crate::checkpoint_file::write(path, self)?)
    }

    /// Reads one.
    pub fn load(path: &Path) -> Result<Self, RefineError> {
        let c: Self = crate::checkpoint_file::read(path, kind())?;
        c.checked(&path.display().to_string())
    }

    /// Decodes and checks the bytes of a checkpoint read from `file`.
    pub fn from_bytes(bytes: &[u8], file: &str) -> Result<Self, RefineError> {
        let c: Self = crate::checkpoint_file::decode(bytes, file, kind())?;
        c.checked(file)
    }

    /// The checkpoint, if its passes are a place a refinement can be.
    fn checked(self, file: &str) -> Result<Self, RefineError> {
        let err = |message: String| {
            RefineError::Checkpoint(crate::checkpoint_file::CheckpointError::Format {
                file: file.into(),
                message,
            })
        };
        let c = self;
        let p = &c.passes;
        let n = c.input.rules.len();
        if p.pass == 0 || p.pass > p.passes || p.done.len() + 1 != p.pass as usize {
            return Err(err(format!(
                "passes: pass {} of {} with {} done is not a place a refinement can be",
                p.pass,
                p.passes,
                p.done.len()
            )));
        }
        if p.lineage.len() != n {
            return Err(err(format!(
                "passes.lineage: expected one index per input rule ({n}), got {}",
                p.lineage.len()
            )));
        }
        Ok(c)
    }
}
