//! [`IceoryxLink`]: one process's end of a run's three iceoryx2 services,
//! the [`Link`] the generic protocol in [`crate::remote`] talks
//! through.

use std::time::Duration;

use iceoryx2::prelude::*;

use super::Svc;

use super::channel::Services;
use super::cleanup::Cleanup;
use crate::remote::{Channel, Link, RemoteError};

/// One process's node and its ends of the run's services.
#[derive(Debug)]
pub struct IceoryxLink {
    _node: Node<Svc>,
    pub(super) services: Services,
    pub(super) run_id: String,
    pub(super) stale: Cleanup,
}

impl IceoryxLink {
    pub(super) fn new(node: Node<Svc>, services: Services, run_id: &str, stale: Cleanup) -> Self {
        Self {
            _node: node,
            services,
            run_id: run_id.to_string(),
            stale,
        }
    }
}

impl Link for IceoryxLink {
    fn send_bytes(&self, channel: Channel, bytes: &[u8]) -> Result<(), RemoteError> {
        self.services.get(channel).send_bytes(bytes)
    }

    fn receive_bytes(&self, channel: Channel) -> Result<Vec<Vec<u8>>, RemoteError> {
        self.services.get(channel).receive_bytes()
    }

    fn wait(&self, channel: Channel, timeout: Duration) -> Result<(), RemoteError> {
        self.services.get(channel).wait(channel, timeout)
    }
}
