//! A learning run that can be resumed ([`CheckpointedRun`]): the IRL loop
//! with its checkpoint written at most once per interval, and always
//! after the last committed rule, also when the run fails or is stopped,
//! so a resume loses at most one interval of rounds and never bytes.

use std::path::Path;
use std::time::{Duration, Instant};

use super::checkpoint::{CHECKPOINT_VERSION, Checkpoint, CheckpointError};
use super::rounds::Transport;
use super::{IrlError, LearnState, Learner, Stop};
use crate::config::Config;

/// Where and how often a run checkpoints.
#[derive(Debug, Clone, Copy)]
pub struct CheckpointedRun<'a> {
    /// The run's configuration (what the checkpoint holds to resume it).
    pub config: &'a Config,
    /// The checkpoint's file.
    pub path: &'a Path,
    /// At most one checkpoint per this interval (zero: after every rule).
    pub interval: Duration,
    /// Learning wall time of the invocations before a resume, s.
    pub prior_wall_s: f64,
}

/// Why a checkpointed run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The learning failed (a checkpoint during the run that could not be
    /// written is an observer's error here).
    #[error(transparent)]
    Learn(#[from] IrlError),
    /// The last checkpoint could not be written.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
}

/// A run that ended.
#[derive(Debug)]
pub struct Learned<T> {
    /// Why it ended, or why it failed (its last committed rule's state
    /// is checkpointed either way).
    pub stop: Result<Stop, RunError>,
    /// The state of its last committed rule.
    pub state: LearnState,
    /// The transport, closed (a failure to close is said as a warning).
    pub transport: T,
    /// Learning wall time, all invocations, s.
    pub wall_s: f64,
}

impl CheckpointedRun<'_> {
    /// Runs `learner` to its end, telling `on_rule` after each committed
    /// rule, checkpointing as this run says; then closes its transport.
    pub fn run<T: Transport>(
        &self,
        mut learner: Learner<'_, T>,
        mut on_rule: impl FnMut(&LearnState),
    ) -> Learned<T> {
        let save = |state: &LearnState, learn_wall_s: f64| {
            Checkpoint {
                version: CHECKPOINT_VERSION,
                config: self.config.clone(),
                state: state.clone(),
                learn_wall_s,
            }
            .save(self.path)
        };
        let mut saved_at = Instant::now();
        let mut unsaved = false;
        let began = Instant::now();
        let stop = learner.run(|s| {
            on_rule(s);
            unsaved = saved_at.elapsed() < self.interval;
            if !unsaved {
                save(s, self.prior_wall_s + began.elapsed().as_secs_f64())
                    .map_err(|e| e.to_string())?;
                saved_at = Instant::now();
            }
            Ok(())
        });
        let wall_s = self.prior_wall_s + began.elapsed().as_secs_f64();
        let (state, mut transport) = learner.into_parts();
        // Also when the run failed: the state of its last committed rule
        // resumes like any other.
        let last = if unsaved {
            save(&state, wall_s)
        } else {
            Ok(())
        };
        if let Err(e) = transport.close() {
            crate::say!("warning: could not tell the workers to stop: {e}");
        }
        let stop = match (stop, last) {
            (Err(e), _) => Err(RunError::Learn(e)),
            (Ok(_), Err(e)) => Err(RunError::Checkpoint(e)),
            (Ok(s), Ok(())) => Ok(s),
        };
        Learned {
            stop,
            state,
            transport,
            wall_s,
        }
    }
}
