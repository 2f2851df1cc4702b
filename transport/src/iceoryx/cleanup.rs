//! Stale iceoryx2 resources: dead nodes are found and their files, ports
//! and shared memory removed; [`leftovers`] lists what a run left behind.

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use super::Svc;

use super::channel::prefix;
use super::ice;
use crate::remote::RemoteError;

/// What a clean-up of dead iceoryx2 nodes did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Cleanup {
    /// Dead nodes whose resources were removed.
    pub removed: u64,
    /// Dead nodes whose resources could not be removed (see
    /// docs/experiments/scaling.md, "Stale resources":
    /// a process killed while it was creating its node can leave such a
    /// node; it never blocks a run with another run id).
    pub failed: u64,
}

/// Removes the resources (node files, ports, shared memory) of every
/// iceoryx2 node whose process has died, whatever its run. Run at the start
/// of every coordinator and whenever a worker is found dead, so crashed
/// runs leave nothing behind for long.
pub fn clean_dead_nodes() -> Cleanup {
    let mut c = Cleanup::default();
    let _ = Node::<Svc>::list(super::config(), |state| {
        if let NodeState::Dead(view) = state {
            match view.try_remove_stale_resources() {
                Ok(()) => c.removed += 1,
                Err(_) => c.failed += 1,
            }
        }
        CallbackProgression::Continue
    });
    c
}

/// The iceoryx2 nodes (alive or dead) and services of run `run_id` that
/// exist now: empty once a run has ended cleanly or its dead processes
/// have been cleaned up. Tests use it to check that nothing is left behind.
pub fn leftovers(run_id: &str) -> Result<Vec<String>, RemoteError> {
    let mut found = Vec::new();
    let config = super::config();
    Node::<Svc>::list(config, |state| {
        let (what, details) = match &state {
            NodeState::Alive(v) => ("alive node", v.details().clone()),
            NodeState::Dead(v) => ("dead node", v.details().clone()),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {
                return CallbackProgression::Continue;
            }
        };
        if let Some(d) = details
            && d.name().as_str().contains(run_id)
        {
            found.push(format!("{what} {}", d.name().as_str()));
        }
        CallbackProgression::Continue
    })
    .map_err(ice)?;
    let services = format!("{}/", prefix(run_id));
    Svc::list(config, |s| {
        let name = s.static_details.name().as_str();
        if name.starts_with(&services) {
            found.push(format!("service {name}"));
        }
        CallbackProgression::Continue
    })
    .map_err(ice)?;
    Ok(found)
}

/// Names of the iceoryx2 nodes whose processes are alive.
pub(super) fn alive_node_names() -> Vec<String> {
    let mut names = Vec::new();
    let _ = Node::<Svc>::list(super::config(), |state| {
        if let NodeState::Alive(view) = &state
            && let Some(d) = view.details().as_ref()
        {
            names.push(d.name().as_str().to_string());
        }
        CallbackProgression::Continue
    });
    names
}

pub(super) fn worker_node_name(run_id: &str, pid: u32) -> String {
    format!("fuzzy-irl-worker-{run_id}-pid{pid}")
}
