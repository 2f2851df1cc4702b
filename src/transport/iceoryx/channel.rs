//! One iceoryx2 pub-sub service with its wake-up event, the three services
//! of a run, and the fixed limits every process opens them with.

use std::time::Duration;

use iceoryx2::prelude::*;

use super::ice;
use crate::transport::remote::{Channel, MAX_WORKERS, RemoteError};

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
pub(super) struct PubSub {
    pub(super) service: PubSubFactory,
    pub(super) publisher: Option<Pub>,
    pub(super) subscriber: Option<Sub>,
    pub(super) notifier: Option<Notifier>,
    pub(super) listener: Option<Listener>,
}

impl PubSub {
    pub(super) fn open(
        node: &Node<ipc::Service>,
        name: &str,
        peers: usize,
        publish: bool,
        listen: bool,
    ) -> Result<Self, RemoteError> {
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

    /// Sends one message's bytes and notifies the listeners.
    pub(super) fn send_bytes(&self, bytes: &[u8]) -> Result<(), RemoteError> {
        let (Some(publisher), Some(notifier)) = (&self.publisher, &self.notifier) else {
            return Err(RemoteError::Message(
                "this process does not send on this channel".into(),
            ));
        };
        let sample = publisher.loan_slice_uninit(bytes.len()).map_err(ice)?;
        let sample = sample.write_from_slice(bytes);
        sample.send().map_err(ice)?;
        notifier.notify().map_err(ice)?;
        Ok(())
    }

    /// Every waiting message's bytes.
    pub(super) fn receive_bytes(&self) -> Result<Vec<Vec<u8>>, RemoteError> {
        let mut out = Vec::new();
        if let Some(sub) = &self.subscriber {
            while let Some(sample) = sub.receive().map_err(ice)? {
                out.push(sample.payload().to_vec());
            }
        }
        Ok(out)
    }

    /// Blocks until notified or `timeout` passes.
    pub(super) fn wait(&self, timeout: Duration) -> Result<(), RemoteError> {
        if let Some(l) = &self.listener {
            l.timed_wait(|_| {}, timeout).map_err(ice)?;
        }
        Ok(())
    }
}

/// The services of one run.
#[derive(Debug)]
pub(super) struct Services {
    pub(super) coord: PubSub,
    pub(super) migrate: PubSub,
    pub(super) result: PubSub,
}

/// Service-name prefix of a run.
pub fn prefix(run_id: &str) -> String {
    format!("fuzzy-irl/{run_id}")
}

impl Services {
    /// The service of `channel`.
    pub(super) fn get(&self, channel: Channel) -> &PubSub {
        match channel {
            Channel::Coord => &self.coord,
            Channel::Migrate => &self.migrate,
            Channel::Result => &self.result,
        }
    }

    /// `peers` bounds the processes per service (workers + coordinator + spare).
    pub(super) fn open(
        node: &Node<ipc::Service>,
        run_id: &str,
        peers: usize,
        coordinator: bool,
    ) -> Result<Self, RemoteError> {
        let p = prefix(run_id);
        let worker = !coordinator;
        Ok(Self {
            coord: PubSub::open(node, &format!("{p}/coord"), peers, coordinator, worker)?,
            migrate: PubSub::open(node, &format!("{p}/migrate"), peers, worker, worker)?,
            result: PubSub::open(node, &format!("{p}/result"), peers, worker, coordinator)?,
        })
    }
}

pub(super) fn node(name: &str) -> Result<Node<ipc::Service>, RemoteError> {
    // iceoryx2 logs warnings (e.g. "no config file, using defaults") at
    // start; keep errors only unless IOX2_LOG_LEVEL says otherwise.
    set_log_level_from_env_or(LogLevel::Error);
    let node_name = NodeName::new(name).map_err(ice)?;
    NodeBuilder::new()
        .name(&node_name)
        .create::<ipc::Service>()
        .map_err(ice)
}

/// Processes a service may have: workers, the coordinator, and spares for
/// tools and tests. The same for every run, so a worker that joins without
/// knowing N opens the services with the creator's limits.
pub(super) fn peers() -> usize {
    MAX_WORKERS as usize + 4
}

/// Publishes `messages` raw byte strings on each of the run's channels, as
/// a misbehaving process would (for isolation tests and diagnostics). The
/// services must exist.
pub fn publish_raw(run_id: &str, messages: &[Vec<u8>]) -> Result<(), RemoteError> {
    let node = node(&format!("fuzzy-irl-intruder-{run_id}"))?;
    let p = prefix(run_id);
    for name in [Channel::Coord, Channel::Migrate, Channel::Result].map(Channel::name) {
        let ch = PubSub::open(&node, &format!("{p}/{name}"), peers(), true, false)?;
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
