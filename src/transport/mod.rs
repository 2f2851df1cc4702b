//! How the coordinator reaches its islands.
//!
//! A [`Transport`] runs one IRL round on all K islands and returns their
//! results. The coordinator knows nothing else about where islands live:
//! - [`InProcess`] (in [`crate::irl::rounds`], beside the trait and
//!   [`Fallback`]) runs them on the rayon pool of this process;
//! - [`remote`]: the island model across processes for any backend that
//!   carries bytes (the coordinator's [`remote::RemoteTransport`], the
//!   worker loop), and the workers' side of the farm (a job's tasks as
//!   bytes); `iceoryx` (cargo feature `iceoryx2`) is its backend for
//!   worker processes on this host, over shared memory, `zenoh` (feature
//!   `zenoh`) for workers on other hosts.
//!
//! Messages are plain serialisable values ([`messages`]), the same for
//! every backend, so no implementation needs shared memory or a single
//! host; [`supervise`] starts, watches and ends local worker processes for
//! any backend.

#[cfg(feature = "zenoh")]
pub mod auth;
#[cfg(feature = "iceoryx2")]
pub mod iceoryx;
pub mod messages;
pub mod remote;
pub mod supervise;
#[cfg(feature = "iceoryx2")]
pub mod worker_cli;
#[cfg(feature = "zenoh")]
pub mod zenoh;

// The learner's side of a round lives in the core (`crate::irl::rounds`);
// every backend here implements it.
pub use crate::irl::rounds::{Fallback, InProcess, RoundStart, Transport, TransportError};
