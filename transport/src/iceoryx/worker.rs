//! The worker's end of the iceoryx2 transport: opens the run's services
//! and runs the generic worker loop of [`crate::remote::worker`];
//! the coordinator counts as alive while its iceoryx2 node is.

use std::time::{Duration, Instant};

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use super::Svc;

use super::channel::{Access, Opened, Services, node};
use super::cleanup::{Cleanup, worker_node_name};
use super::coordinator::coordinator_node_name;
use super::link::IceoryxLink;
use crate::remote::worker::Skills;
use crate::remote::worker::{WorkerExit, open_and_join, serve};
use crate::remote::{RemoteError, WorkerLink};

impl WorkerLink for IceoryxLink {
    fn coordinator_alive(&self) -> bool {
        let name = coordinator_node_name(&self.run_id);
        let mut alive = false;
        let _ = Node::<Svc>::list(super::config(), |state| {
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

/// How often a worker looks again for services its coordinator has not
/// created yet (there is no iceoryx2 event for a service coming to be).
const SERVICES_POLL: Duration = Duration::from_millis(50);

/// This process's worker end of run `run_id`. The coordinator creates the
/// services, sized for its run; a worker only opens them, waiting up to
/// `timeout` for them to exist (a worker started by hand may come first);
/// `None` if they did not appear.
fn open(run_id: &str, timeout: Duration) -> Result<Option<IceoryxLink>, RemoteError> {
    let node = node(&worker_node_name(run_id, std::process::id()))?;
    let began = Instant::now();
    loop {
        if let Opened::Ready(services) = Services::open(&node, run_id, Access::Join, false)? {
            let link = IceoryxLink::new(node, services, run_id, Cleanup::default());
            return Ok(Some(link));
        }
        if began.elapsed() > timeout {
            return Ok(None);
        }
        std::thread::sleep(SERVICES_POLL);
    }
}

/// Joins run `run_id` as a worker started by hand (see
/// [`crate::remote::worker::join`]); waits up to `join_timeout`
/// in all for its coordinator.
pub fn join_and_run_worker(
    run_id: &str,
    join_timeout: Duration,
    orphan_timeout: Duration,
    skills: Skills,
) -> Result<WorkerExit, RemoteError> {
    open_and_join(
        |timeout| open(run_id, timeout),
        run_id,
        &format!("the services of run {run_id} (is its coordinator running?)"),
        join_timeout,
        orphan_timeout,
        skills,
    )
}

/// Runs worker `index` of run `run_id` (whose starts carry `secret`) until
/// the coordinator stops it or has not been seen for `orphan_timeout`
/// (also when its services never appear: the coordinator that started it
/// is gone).
pub fn run_worker(
    run_id: &str,
    index: u32,
    secret: u64,
    orphan_timeout: Duration,
    skills: Skills,
) -> Result<WorkerExit, RemoteError> {
    crate::fault::stall_if_named("worker-start", Some(index));
    match open(run_id, orphan_timeout)? {
        Some(link) => serve(&link, index, secret, orphan_timeout, skills),
        None => Ok(WorkerExit::CoordinatorGone),
    }
}
