//! The worker's end of the iceoryx2 transport: opens the run's services
//! and runs the generic worker loop of [`crate::transport::remote::worker`];
//! the coordinator counts as alive while its iceoryx2 node is.

use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use super::channel::{Services, node, peers};
use super::cleanup::{Cleanup, worker_node_name};
use super::coordinator::coordinator_node_name;
use super::link::IceoryxLink;
use crate::transport::remote::worker::{WorkerExit, join, serve};
use crate::transport::remote::{RemoteError, WorkerLink};

impl WorkerLink for IceoryxLink {
    fn coordinator_alive(&self) -> bool {
        let name = coordinator_node_name(&self.run_id);
        let mut alive = false;
        let _ = Node::<ipc::Service>::list(iceoryx2::config::Config::global_config(), |state| {
            if let NodeState::Alive(view) = &state
                && view
                    .details()
                    .as_ref()
                    .is_some_and(|d| d.name().as_str() == name)
            {
                alive = true;
                return CallbackProgression::Stop;
            }
            CallbackProgression::Continue
        });
        alive
    }
}

/// This process's worker end of run `run_id`.
fn open(run_id: &str) -> Result<IceoryxLink, RemoteError> {
    let node = node(&worker_node_name(run_id, std::process::id()))?;
    let services = Services::open(&node, run_id, peers(), false)?;
    Ok(IceoryxLink::new(node, services, run_id, Cleanup::default()))
}

/// Joins run `run_id` as a worker started by hand (see
/// [`crate::transport::remote::worker::join`]).
pub fn join_and_run_worker(
    run_id: &str,
    join_timeout: Duration,
    orphan_timeout: Duration,
) -> Result<WorkerExit, RemoteError> {
    join(&open(run_id)?, run_id, join_timeout, orphan_timeout)
}

/// Runs worker `index` of run `run_id` (whose starts carry `secret`) until
/// the coordinator stops it or has not been seen for `orphan_timeout`.
pub fn run_worker(
    run_id: &str,
    index: u32,
    secret: u64,
    orphan_timeout: Duration,
) -> Result<WorkerExit, RemoteError> {
    serve(&open(run_id)?, index, secret, orphan_timeout)
}
