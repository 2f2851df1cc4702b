//! The coordinator's end of the iceoryx2 transport: [`IceoryxTransport`]
//! is the generic [`RemoteTransport`] over an [`IceoryxLink`] that sees
//! workers through iceoryx2's node monitoring.

use iceoryx2::prelude::*;

use super::channel::{Access, Opened, Services, node, peers};
use super::cleanup::{Cleanup, alive_node_names, clean_dead_nodes, worker_node_name};
use super::link::IceoryxLink;
use crate::messages::Workload;
use crate::remote::{CoordinatorLink, RemoteError, RemoteTransport, WorkerId};

/// The coordinator's side over iceoryx2.
pub type IceoryxTransport = RemoteTransport<IceoryxLink>;

/// The coordinator's node name of run `run_id`.
pub(super) fn coordinator_node_name(run_id: &str) -> String {
    format!("fuzzy-irl-coordinator-{run_id}")
}

impl RemoteTransport<IceoryxLink> {
    /// Removes dead nodes' resources, then opens the run's services as
    /// coordinator for `workers` workers working on `workload`.
    pub fn open(
        run_id: &str,
        workers: u32,
        workload: Workload,
        secret: u64,
    ) -> Result<Self, RemoteError> {
        let stale = clean_dead_nodes();
        let node = node(&coordinator_node_name(run_id))?;
        let access = Access::Create {
            peers: peers(workers),
        };
        let Opened::Ready(services) = Services::open(&node, run_id, access, true)? else {
            return Err(RemoteError::Setup(format!(
                "run {run_id}: the services could not be created"
            )));
        };
        let link = IceoryxLink::new(node, services, run_id, stale);
        Ok(RemoteTransport::new(link, workers, workload, secret))
    }

    /// What the clean-up of crashed processes' resources did when the
    /// transport was opened.
    pub fn stale_cleanup(&self) -> Cleanup {
        self.link().stale
    }
}

impl CoordinatorLink for IceoryxLink {
    fn connected_workers(&self) -> usize {
        self.services
            .coord
            .service
            .dynamic_config()
            .number_of_subscribers()
    }

    fn workers_alive(&self, workers: &[WorkerId]) -> Vec<bool> {
        // Shared memory is one host's: every worker is here, its pid its own.
        let alive = alive_node_names();
        workers
            .iter()
            .map(|w| alive.contains(&worker_node_name(&self.run_id, w.pid)))
            .collect()
    }

    fn workers_stopped(&self, workers: &[WorkerId]) -> Vec<bool> {
        workers
            .iter()
            .map(|w| crate::supervise::process_stopped(w.pid))
            .collect()
    }

    fn worker_died(&self) {
        // The dead worker's node, ports and shared memory.
        let _ = clean_dead_nodes();
    }
}
