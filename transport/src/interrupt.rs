//! A stop asked for from outside (SIGINT, SIGTERM, SIGHUP: the binary
//! installs the handler, see `src/main.rs`) and who will notice it.
//!
//! A process that hosts workers holds resources a sudden death leaves
//! behind until the next run clears them: the score-tables file in
//! `/dev/shm` (52 MB with `grid`), its iceoryx2 node and services, its
//! Zenoh router. While such a process waits or coordinates it holds a
//! [`Graceful`] guard (a
//! [`RemoteTransport`](crate::remote::RemoteTransport) holds one), and its loops look at [`requested`] at every turn,
//! return an error saying [`INTERRUPTED`] and let every guard on the way
//! out clean up. Their waits (over iceoryx2 and Zenoh alike) select on
//! [`stopped`] beside the messages and the timeout, and so end at the
//! signal rather than at their timeout. With no such guard alive
//! (in-process learning, exports, simulation) there is nothing to clean
//! and the handler ends the process at once; a second signal always does.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};

use crossbeam_channel::{Receiver, Sender};

/// What an error says when a stop request ended the work.
pub const INTERRUPTED: &str = "interrupted (a stop signal)";

static REQUESTED: AtomicBool = AtomicBool::new(false);
static GRACEFUL: AtomicUsize = AtomicUsize::new(0);

/// Records a stop request; true if a [`Graceful`] section will notice it
/// and end the process cleanly, false if the caller should end it now
/// (no such section, or the stop was already asked for once).
pub fn request() -> bool {
    let again = REQUESTED.swap(true, Ordering::SeqCst);
    // Looked at before the signal fires: a section woken by it may end
    // (and leave) at once, and must still be the one that ends the
    // process, with its own words, not this handler with none.
    let graceful = GRACEFUL.load(Ordering::SeqCst) > 0;
    stop_signal().fire();
    !again && graceful
}

/// Whether a stop has been asked for.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// A channel whose receivers become ready (disconnected) when it fires,
/// and never before: its one sender lives until then.
#[derive(Debug)]
struct StopSignal {
    sender: Mutex<Option<Sender<()>>>,
    receiver: Receiver<()>,
}

impl StopSignal {
    fn new() -> Self {
        let (tx, rx) = crossbeam_channel::bounded(0);
        Self {
            sender: Mutex::new(Some(tx)),
            receiver: rx,
        }
    }

    /// Drops the sender: every receiver, now and later, is ready.
    fn fire(&self) {
        if let Ok(mut sender) = self.sender.lock() {
            sender.take();
        }
    }

    fn receiver(&self) -> Receiver<()> {
        self.receiver.clone()
    }
}

fn stop_signal() -> &'static StopSignal {
    static STOP: OnceLock<StopSignal> = OnceLock::new();
    STOP.get_or_init(StopSignal::new)
}

/// A receiver that is ready (disconnected) once a stop has been asked
/// for, and never before: for `crossbeam_channel::select!` beside what a
/// wait waits for.
pub fn stopped() -> Receiver<()> {
    stop_signal().receiver()
}

/// While alive, a stop request is left to the loops that look at
/// [`requested`] instead of ending the process at once.
#[derive(Debug)]
pub struct Graceful(());

impl Graceful {
    /// Enters a section that notices stop requests.
    pub fn enter() -> Self {
        GRACEFUL.fetch_add(1, Ordering::SeqCst);
        Self(())
    }
}

impl Drop for Graceful {
    fn drop(&mut self) {
        GRACEFUL.fetch_sub(1, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (On its own instance: the process's is global, and firing it would
    /// stop every other test's coordinator.)
    #[test]
    fn a_stop_signal_is_ready_only_once_fired_for_every_receiver() {
        use crossbeam_channel::{TryRecvError, select};
        use std::time::Duration;
        let signal = StopSignal::new();
        let early = signal.receiver();
        assert!(matches!(early.try_recv(), Err(TryRecvError::Empty)));
        let waited = select! {
            recv(early) -> _ => false,
            default(Duration::from_millis(20)) => true,
        };
        assert!(waited, "not ready before it fires");
        signal.fire();
        assert!(matches!(early.try_recv(), Err(TryRecvError::Disconnected)));
        assert!(
            signal.receiver().recv().is_err(),
            "a receiver taken later is ready too"
        );
    }

    #[test]
    fn a_guard_counts_while_alive() {
        let before = GRACEFUL.load(Ordering::SeqCst);
        let g = Graceful::enter();
        assert_eq!(GRACEFUL.load(Ordering::SeqCst), before + 1);
        drop(g);
        assert_eq!(GRACEFUL.load(Ordering::SeqCst), before);
    }
}
