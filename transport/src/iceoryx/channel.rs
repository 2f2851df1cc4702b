//! One iceoryx2 pub-sub service with its wake-up event, the three services
//! of a run: created by the coordinator with limits sized for its run,
//! opened as they are by workers and tools.

use std::time::Duration;

use iceoryx2::prelude::*;

use super::Svc;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;

use super::ice;
use super::wakeups::Wakeups;
use crate::remote::{Channel, MAX_WORKERS, RemoteError};

/// Samples a subscriber of a service for `peers` processes can hold
/// before the oldest is overwritten: 8 per process, from 32 to 256. A
/// publisher keeps 8 bytes of bookkeeping per sample it may have out, for
/// each of its 255 possible segments, and a first segment of 4 KB per
/// sample: `peers × buffer` samples. A fixed 256 cost each publisher
/// 3.1 MB of heap and a 6.4 MB segment at 2 workers (most of a worker's own
/// memory); 48 costs 0.6 MB and 1.2 MB. A subscriber is drained at every
/// wake-up, and between two a process receives a few messages per peer
/// (a start, a share of rule bases, a migration per boundary); one that
/// overflows loses the oldest, which the protocol already survives (lost
/// messages are sent again).
fn buffer(peers: usize) -> usize {
    (8 * peers).clamp(32, 256)
}

type Pub = iceoryx2::port::publisher::Publisher<Svc, [u8], ()>;
type Sub = iceoryx2::port::subscriber::Subscriber<Svc, [u8], ()>;
type PubSubFactory = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, [u8], ()>;
type EventFactory = iceoryx2::service::port_factory::event::PortFactory<Svc>;
type Notifier = iceoryx2::port::notifier::Notifier<Svc>;

/// One pub-sub channel with its wake-up event.
#[derive(Debug)]
pub(super) struct PubSub {
    /// The wake-ups of this process's listener, on a thread of its own
    /// (first: dropped, and its thread ended, before the ports).
    wakeups: Option<Wakeups>,
    pub(super) service: PubSubFactory,
    /// Kept so that the event service lives as long as the channel, even
    /// in a process with no port on it (the coordinator on `migrate`).
    _event: EventFactory,
    pub(super) publisher: Option<Pub>,
    pub(super) subscriber: Option<Sub>,
    pub(super) notifier: Option<Notifier>,
}

/// How a process opens a run's services.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Access {
    /// The coordinator: creates the services (or opens and checks them)
    /// with limits sized for its run.
    Create {
        /// Processes per service: the workers, the coordinator and spares.
        peers: usize,
    },
    /// A worker or a tool: opens the services the coordinator created,
    /// whatever their limits; [`Opened::NotYet`] if they do not exist.
    Join,
}

/// What opening a run's service gave.
pub(super) enum Opened<T> {
    /// The service, opened.
    Ready(T),
    /// The service does not exist yet (its coordinator has not created it).
    NotYet,
}

/// A pub-sub open error that only says the service is not there yet.
fn pubsub_not_yet(e: &PublishSubscribeOpenError) -> bool {
    matches!(
        e,
        PublishSubscribeOpenError::DoesNotExist | PublishSubscribeOpenError::HangsInCreation
    )
}

/// An event open error that only says the service is not there yet.
fn event_not_yet(e: &EventOpenError) -> bool {
    matches!(
        e,
        EventOpenError::DoesNotExist | EventOpenError::HangsInCreation
    )
}

impl PubSub {
    pub(super) fn open(
        node: &Node<Svc>,
        name: &str,
        access: Access,
        publish: bool,
        listen: bool,
    ) -> Result<Opened<Self>, RemoteError> {
        let svc_name = ServiceName::new(name).map_err(ice)?;
        let builder = node.service_builder(&svc_name).publish_subscribe::<[u8]>();
        let service = match access {
            Access::Create { peers } => builder
                .max_publishers(peers)
                .max_subscribers(peers)
                .max_nodes(peers)
                .subscriber_max_buffer_size(buffer(peers))
                .history_size(0)
                .open_or_create()
                .map_err(ice)?,
            Access::Join => match builder.open() {
                Ok(s) => s,
                Err(e) if pubsub_not_yet(&e) => return Ok(Opened::NotYet),
                Err(e) => return Err(ice(e)),
            },
        };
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
            let buffer = service.static_config().subscriber_max_buffer_size();
            Some(
                service
                    .subscriber_builder()
                    .buffer_size(buffer)
                    .create()
                    .map_err(ice)?,
            )
        } else {
            None
        };
        let ev_name = ServiceName::new(&format!("{name}-ev")).map_err(ice)?;
        let builder = node.service_builder(&ev_name).event();
        let event = match access {
            // A sender's notifier, and each listener's own (which ends its
            // thread: see `Wakeups`).
            Access::Create { peers } => builder
                .max_notifiers(2 * peers)
                .max_listeners(peers)
                .max_nodes(peers)
                .open_or_create()
                .map_err(ice)?,
            Access::Join => match builder.open() {
                Ok(s) => s,
                Err(e) if event_not_yet(&e) => return Ok(Opened::NotYet),
                Err(e) => return Err(ice(e)),
            },
        };
        let notifier = if publish {
            Some(event.notifier_builder().create().map_err(ice)?)
        } else {
            None
        };
        let wakeups = if listen {
            let listener = event.listener_builder().create().map_err(ice)?;
            let waker = event.notifier_builder().create().map_err(ice)?;
            Some(Wakeups::start(listener, waker)?)
        } else {
            None
        };
        Ok(Opened::Ready(Self {
            service,
            _event: event,
            publisher,
            subscriber,
            notifier,
            wakeups,
        }))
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

    /// Blocks until notified, `timeout` passes or (the coordinator's wait)
    /// a stop is asked for ([`Wakeups::wait`]). A signal that interrupts the listener's wait
    /// (a stopped process woken by SIGCONT) ends it early, like a
    /// notification: the callers poll again.
    pub(super) fn wait(&self, channel: Channel, timeout: Duration) -> Result<(), RemoteError> {
        match &self.wakeups {
            Some(w) => w.wait(channel, timeout),
            None => Ok(()),
        }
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

    /// Opens the run's three services as the coordinator (`coordinator`)
    /// or a worker, with `access`.
    pub(super) fn open(
        node: &Node<Svc>,
        run_id: &str,
        access: Access,
        coordinator: bool,
    ) -> Result<Opened<Self>, RemoteError> {
        let p = prefix(run_id);
        let worker = !coordinator;
        let open = |name: &str, publish, listen| {
            PubSub::open(node, &format!("{p}/{name}"), access, publish, listen)
        };
        let (Opened::Ready(coord), Opened::Ready(migrate), Opened::Ready(result)) = (
            open("coord", coordinator, worker)?,
            open("migrate", worker, worker)?,
            open("result", worker, coordinator)?,
        ) else {
            return Ok(Opened::NotYet);
        };
        Ok(Opened::Ready(Self {
            coord,
            migrate,
            result,
        }))
    }
}

pub(super) fn node(name: &str) -> Result<Node<Svc>, RemoteError> {
    super::quiet_logs();
    let node_name = NodeName::new(name).map_err(ice)?;
    NodeBuilder::new()
        .name(&node_name)
        .create::<Svc>()
        .map_err(ice)
}

/// Processes a service of a run with `workers` workers may have: the
/// workers, the coordinator, and spares for tools and tests. iceoryx2
/// sizes every publisher's sample bookkeeping by this number times the
/// subscriber buffer, for each of its possible segments (about 2 KB per
/// sample), so a run's services are sized for that run, not for the
/// largest one: 33 MB per publisher at 60 workers, 3 MB at 2.
pub(super) fn peers(workers: u32) -> usize {
    workers.min(MAX_WORKERS) as usize + 4
}

/// Publishes `messages` raw byte strings on each of the run's channels, as
/// a misbehaving process would (for isolation tests and diagnostics). The
/// services must exist.
pub fn publish_raw(run_id: &str, messages: &[Vec<u8>]) -> Result<(), RemoteError> {
    let node = node(&format!("fuzzy-irl-intruder-{run_id}"))?;
    let p = prefix(run_id);
    for name in [Channel::Coord, Channel::Migrate, Channel::Result].map(Channel::name) {
        let Opened::Ready(ch) =
            PubSub::open(&node, &format!("{p}/{name}"), Access::Join, true, false)?
        else {
            return Err(RemoteError::Link(format!(
                "run {run_id} has no service {name} (yet)"
            )));
        };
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
