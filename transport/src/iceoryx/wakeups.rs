//! [`Wakeups`]: an iceoryx2 listener's wake-ups as a crossbeam channel, so
//! that a process's wait on a channel is a `select!` over its messages, the
//! stop signal and a timeout ([`crate::remote::select_arrival`]),
//! as over Zenoh, instead of a wait on the listener that sees neither.
//!
//! The listener blocks on a thread of its own and leaves a token after
//! each wake-up; at most one token waits (the receiver drains the whole
//! subscriber after a wake-up, which holds every message notified before
//! it). The thread ends when the [`Wakeups`] is dropped: it is told to,
//! then woken by a notifier of its own on the same event service.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_channel::{Receiver, TrySendError};
use iceoryx2::port::listener::ListenerWaitError;

use super::{Svc, ice};
use crate::remote::{Channel, RemoteError, select_arrival};

type Listener = iceoryx2::port::listener::Listener<Svc>;
type Notifier = iceoryx2::port::notifier::Notifier<Svc>;

/// A listener's wake-ups (see the module).
#[derive(Debug)]
pub(super) struct Wakeups {
    /// A token per wake-up (at most one waiting), or the listener's error.
    tokens: Receiver<Result<(), String>>,
    /// Set when the thread should end.
    closing: Arc<AtomicBool>,
    /// Wakes the thread when it should end.
    waker: Notifier,
    thread: Option<JoinHandle<()>>,
}

impl Wakeups {
    /// Moves `listener` to a thread of its own; `waker` is a notifier of
    /// the same event service, kept to end that thread.
    pub(super) fn start(listener: Listener, waker: Notifier) -> Result<Self, RemoteError> {
        let (tx, tokens) = crossbeam_channel::bounded(1);
        let closing = Arc::new(AtomicBool::new(false));
        let ending = Arc::clone(&closing);
        let thread = std::thread::Builder::new()
            .name("iceoryx2-wakeups".into())
            .spawn(move || {
                loop {
                    let woke = match listener.blocking_wait(|_| {}) {
                        // A signal cut the wait short: a wake-up like another
                        // (the receiver looks at the stop next).
                        Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
                        Err(e) => Err(format!("iceoryx2 listener: {e:?}")),
                    };
                    if ending.load(Ordering::SeqCst) {
                        return;
                    }
                    let failed = woke.is_err();
                    match tx.try_send(woke) {
                        Ok(()) | Err(TrySendError::Full(_)) => {}
                        Err(TrySendError::Disconnected(_)) => return,
                    }
                    if failed {
                        return;
                    }
                }
            })
            .map_err(|e| RemoteError::Link(format!("iceoryx2: a listener thread: {e}")))?;
        Ok(Self {
            tokens,
            closing,
            waker,
            thread: Some(thread),
        })
    }

    /// Blocks until a wake-up, `timeout` or (on the coordinator's
    /// `channel`) a stop signal (see [`select_arrival`]).
    pub(super) fn wait(&self, channel: Channel, timeout: Duration) -> Result<(), RemoteError> {
        match select_arrival(channel, &self.tokens, timeout) {
            Ok(None | Some(Ok(()))) => Ok(()),
            Ok(Some(Err(e))) => Err(RemoteError::Link(e)),
            Err(_) => Err(RemoteError::Link(
                "iceoryx2: the listener's thread has ended".into(),
            )),
        }
    }
}

impl Drop for Wakeups {
    fn drop(&mut self) {
        self.closing.store(true, Ordering::SeqCst);
        // Woken, the thread sees `closing` and ends. If it cannot be woken
        // it is left blocked (joining would hang); the process's end takes
        // it.
        if let Err(e) = self.waker.notify().map_err(ice) {
            crate::say!("iceoryx2: could not end a listener's thread: {e}");
            return;
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use std::time::Instant;

    use iceoryx2::prelude::*;

    use super::*;

    /// With no notification a wait runs to its timeout; a notification
    /// from another thread ends a wait of a minute at once (the test says
    /// "well under" rather than how fast: a loaded machine); dropping the wake-ups
    /// ends their thread (the test would hang on the join otherwise).
    #[test]
    fn a_notification_ends_a_long_wait_and_a_drop_ends_the_thread() {
        let me = format!("test-wakeups-{}", std::process::id());
        let node = super::super::channel::node(&format!("fuzzy-irl-{me}")).unwrap();
        let name = ServiceName::new(&format!("fuzzy-irl/{me}/ev")).unwrap();
        let event = node
            .service_builder(&name)
            .event()
            .open_or_create()
            .unwrap();
        let listener = event.listener_builder().create().unwrap();
        let waker = event.notifier_builder().create().unwrap();
        let wakeups = Wakeups::start(listener, waker).unwrap();
        let notifier = event.notifier_builder().create().unwrap();

        // No notification, no token: the wait runs to its timeout.
        let began = Instant::now();
        wakeups
            .wait(Channel::Coord, Duration::from_millis(50))
            .unwrap();
        assert!(began.elapsed() >= Duration::from_millis(50));
        let began = Instant::now();
        std::thread::scope(|s| {
            s.spawn(|| notifier.notify().unwrap());
            wakeups
                .wait(Channel::Coord, Duration::from_secs(60))
                .unwrap();
        });
        assert!(
            began.elapsed() < Duration::from_secs(30),
            "a notified wait took {:?}",
            began.elapsed()
        );
        drop(wakeups);
    }
}
