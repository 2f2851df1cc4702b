//! How fuzzy-irl's coordinator reaches its worker processes, knowing no
//! stage of the work: the links, the membership (admission, liveness,
//! dismissal), the framing and authentication of messages, the learning
//! rounds' protocol and the farm's wire format, all over bytes.
//!
//! - [`remote`]: the island model across processes for any backend that
//!   carries bytes: the coordinator's [`remote::RemoteTransport`] (a
//!   learning round's start out and its islands' results back, a farmed
//!   job's tasks out and their answers back) and the worker loop, which
//!   hands a learning workload to its [`remote::rounds::PreparedRounds`]
//!   and a job to its [`farm::PreparedJob`]: what a round or a task is,
//!   the caller says ([`remote::worker::Skills`]);
//! - `iceoryx` (cargo feature `iceoryx2`): the backend for worker
//!   processes on this host, over shared memory; `zenoh` (feature
//!   `zenoh`) for workers on other hosts, over TCP, with [`auth`]'s
//!   per-run key;
//! - [`messages`]: the protocol's messages, the same for every backend;
//!   [`wire`]: their one encoding;
//! - [`supervise`]: starts, watches and ends local worker processes;
//!   `worker_cli`: the worker's command line, for the binaries that run one;
//! - [`say`], [`fault`], [`interrupt`]: the log line, the fault points of
//!   the end-to-end tests and the stop signal, which every process of a
//!   run shares with this crate.
//!
//! The compiler keeps the boundary: this crate depends on none of the
//! library's modules. The library implements its learning-round
//! `Transport` for [`remote::RemoteTransport`] and its farm's workers
//! over [`farm::Workers`].

#[cfg(feature = "zenoh")]
pub mod auth;
pub mod farm;
pub mod fault;
#[cfg(feature = "iceoryx2")]
pub mod iceoryx;
pub mod interrupt;
#[cfg(any(test, feature = "memory"))]
pub mod memory;
pub mod messages;
pub mod remote;
pub mod say;
pub mod supervise;
pub mod wire;
#[cfg(feature = "iceoryx2")]
pub mod worker_cli;
#[cfg(feature = "zenoh")]
pub mod zenoh;
