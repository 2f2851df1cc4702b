//! One iceoryx2 pub-sub channel with its wake-up event, the three services
//! of a run, and the fixed limits every process opens them with.

use std::time::Duration;

use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

use super::{IpcError, ice};
use crate::transport::messages::{decode, encode};

/// Largest message a worker or the coordinator sends, bytes.
const MAX_MESSAGE_BYTES: usize = 1 << 20;
/// Samples a subscriber can hold before the oldest is overwritten.
const BUFFER: usize = 256;

type Pub = iceoryx2::port::publisher::Publisher<ipc::Service, [u8], ()>;
type Sub = iceoryx2::port::subscriber::Subscriber<ipc::Service, [u8], ()>;
type PubSubFactory =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], ()>;
type Notifier = iceoryx2::port::notifier::Notifier<ipc::Service>;
type Listener = iceoryx2::port::listener::Listener<ipc::Service>;

/// One pub-sub channel with its wake-up event.
#[derive(Debug)]
pub(super) struct Channel {
    pub(super) service: PubSubFactory,
    pub(super) publisher: Option<Pub>,
    pub(super) subscriber: Option<Sub>,
    pub(super) notifier: Option<Notifier>,
    pub(super) listener: Option<Listener>,
}

impl Channel {
    pub(super) fn open(
        node: &Node<ipc::Service>,
        name: &str,
        peers: usize,
        publish: bool,
        listen: bool,
    ) -> Result<Self, IpcError> {
        let svc_name = ServiceName::new(name).map_err(ice)?;
        let service = node
            .service_builder(&svc_name)
            .publish_subscribe::<[u8]>()
            .max_publishers(peers)
            .max_subscribers(peers)
            .max_nodes(peers)
            .subscriber_max_buffer_size(BUFFER)
            .history_size(0)
            .open_or_create()
            .map_err(ice)?;
        let publisher = if publish {
            Some(
                service
                    .publisher_builder()
                    .initial_max_slice_len(4096)
                    .allocation_strategy(AllocationStrategy::PowerOfTwo)
                    .create()
                    .map_err(ice)?,
            )
        } else {
            None
        };
        let subscriber = if listen {
            Some(
                service
                    .subscriber_builder()
                    .buffer_size(BUFFER)
                    .create()
                    .map_err(ice)?,
            )
        } else {
            None
        };
        let ev_name = ServiceName::new(&format!("{name}-ev")).map_err(ice)?;
        let event = node
            .service_builder(&ev_name)
            .event()
            .max_notifiers(peers)
            .max_listeners(peers)
            .max_nodes(peers)
            .open_or_create()
            .map_err(ice)?;
        let notifier = if publish {
            Some(event.notifier_builder().create().map_err(ice)?)
        } else {
            None
        };
        let listener = if listen {
            Some(event.listener_builder().create().map_err(ice)?)
        } else {
            None
        };
        Ok(Self {
            service,
            publisher,
            subscriber,
            notifier,
            listener,
        })
    }

    pub(super) fn send<T: Serialize>(&self, msg: &T) -> Result<(), IpcError> {
        let bytes = encode(msg).map_err(|e| IpcError::Message(e.to_string()))?;
        if bytes.len() > MAX_MESSAGE_BYTES {
            return Err(IpcError::Message(format!(
                "message of {} bytes exceeds {MAX_MESSAGE_BYTES}",
                bytes.len()
            )));
        }
        let (Some(publisher), Some(notifier)) = (&self.publisher, &self.notifier) else {
            return Err(IpcError::Message(
                "this process does not send on this channel".into(),
            ));
        };
        let sample = publisher.loan_slice_uninit(bytes.len()).map_err(ice)?;
        let sample = sample.write_from_slice(&bytes);
        sample.send().map_err(ice)?;
        notifier.notify().map_err(ice)?;
        Ok(())
    }

    /// Decodes every waiting message; undecodable ones are logged and dropped.
    pub(super) fn drain<T: for<'de> Deserialize<'de>>(
        &self,
        who: &str,
    ) -> Result<Vec<T>, IpcError> {
        let mut out = Vec::new();
        if let Some(sub) = &self.subscriber {
            while let Some(sample) = sub.receive().map_err(ice)? {
                match decode::<T>(sample.payload()) {
                    Ok(m) => out.push(m),
                    Err(e) => eprintln!(
                        "{who}: dropped a bad message ({} bytes): {e}",
                        sample.payload().len()
                    ),
                }
            }
        }
        Ok(out)
    }

    /// Blocks until notified or `timeout` passes.
    pub(super) fn wait(&self, timeout: Duration) -> Result<(), IpcError> {
        if let Some(l) = &self.listener {
            l.timed_wait(|_| {}, timeout).map_err(ice)?;
        }
        Ok(())
    }
}

/// The services of one run.
#[derive(Debug)]
pub(super) struct Services {
    pub(super) coord: Channel,
    pub(super) migrate: Channel,
    pub(super) result: Channel,
}

/// Service-name prefix of a run.
pub fn prefix(run_id: &str) -> String {
    format!("fuzzy-irl/{run_id}")
}

impl Services {
    /// `peers` bounds the processes per service (workers + coordinator + spare).
    pub(super) fn open(
        node: &Node<ipc::Service>,
        run_id: &str,
        peers: usize,
        coordinator: bool,
    ) -> Result<Self, IpcError> {
        let p = prefix(run_id);
        let worker = !coordinator;
        Ok(Self {
            coord: Channel::open(node, &format!("{p}/coord"), peers, coordinator, worker)?,
            migrate: Channel::open(node, &format!("{p}/migrate"), peers, worker, worker)?,
            result: Channel::open(node, &format!("{p}/result"), peers, worker, coordinator)?,
        })
    }
}

pub(super) fn node(name: &str) -> Result<Node<ipc::Service>, IpcError> {
    // iceoryx2 logs warnings (e.g. "no config file, using defaults") at
    // start; keep errors only unless IOX2_LOG_LEVEL says otherwise.
    set_log_level_from_env_or(LogLevel::Error);
    let node_name = NodeName::new(name).map_err(ice)?;
    NodeBuilder::new()
        .name(&node_name)
        .create::<ipc::Service>()
        .map_err(ice)
}

/// Most workers a run may have.
pub const MAX_WORKERS: u32 = 60;

/// Processes a service may have: workers, the coordinator, and spares for
/// tools and tests. The same for every run, so a worker that joins without
/// knowing N opens the services with the creator's limits.
pub(super) fn peers() -> usize {
    MAX_WORKERS as usize + 4
}

/// Publishes `messages` raw byte strings on each of the run's channels, as
/// a misbehaving process would (for isolation tests and diagnostics). The
/// services must exist.
pub fn publish_raw(run_id: &str, messages: &[Vec<u8>]) -> Result<(), IpcError> {
    let node = node(&format!("fuzzy-irl-intruder-{run_id}"))?;
    let p = prefix(run_id);
    for name in ["coord", "migrate", "result"] {
        let ch = Channel::open(&node, &format!("{p}/{name}"), peers(), true, false)?;
        let (Some(publisher), Some(notifier)) = (&ch.publisher, &ch.notifier) else {
            continue;
        };
        for m in messages {
            let sample = publisher.loan_slice_uninit(m.len()).map_err(ice)?;
            sample.write_from_slice(m).send().map_err(ice)?;
            notifier.notify().map_err(ice)?;
        }
    }
    Ok(())
}
