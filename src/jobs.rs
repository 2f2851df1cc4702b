//! What a worker process can do: the farmed jobs by kind ([`prepare`])
//! and the learning rounds ([`crate::irl::remote::prepare`]), together
//! [`SKILLS`], which a worker hands the transport, so the transport
//! carries jobs and rounds as bytes and knows none of them. A new kind
//! of job is a type that implements [`crate::farm::Job`] and a line here.

use crate::farm::{Job, PreparedJob, prepare as ready};
use crate::refine::RefineJob;
use crate::study::StudyJob;
use crate::survey::MeasureJob;
use crate::transport::remote::worker::Skills;

/// The prepared job of `kind` from its encoding `spec`: a refinement's
/// rule bases, a study's points or a world table's look-aheads.
pub fn prepare(kind: &str, spec: &[u8]) -> Result<Box<dyn PreparedJob>, String> {
    if kind == RefineJob::KIND {
        ready::<RefineJob>(spec)
    } else if kind == StudyJob::KIND {
        ready::<StudyJob>(spec)
    } else if kind == MeasureJob::KIND {
        ready::<MeasureJob>(spec)
    } else {
        Err(format!(
            "a job of kind {kind:?}, which this build does not know"
        ))
    }
}

/// Everything a worker of this library can do: its jobs and its rounds.
pub const SKILLS: Skills = Skills {
    jobs: prepare,
    learning: crate::irl::remote::prepare,
};
