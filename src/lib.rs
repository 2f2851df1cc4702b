//! # fuzzy-irl
//!
//! Learns fuzzy rule bases with the Iterative Rule Learning genetic
//! algorithm of Mucientes, Moreno, Bugarín and Barro ("Design of a fuzzy
//! controller in mobile robotics using genetic algorithms"): both the
//! membership functions and the rules are learned, and δ trades the number
//! of rules for their quality.
//!
//! ## How to use
//! ```no_run
//! use fuzzy_irl::{Config, Evaluator, EvaluatorKind, InProcess, Learner};
//! let config = Config::embedded_default()?;
//! let problem = config.problem();
//! let eval = Evaluator::build(problem.clone(), config.delta, EvaluatorKind::Grid)?;
//! let mut learner = Learner::new(&eval, InProcess::new(&eval, &config));
//! learner.run(|_| Ok(()))?;
//! println!("{} rules", learner.state().rules.len());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Crate layout
//!
//! - [`problem`]: variables, example grids, the [`Problem`] trait, the
//!   wall-following problem with its forward model, and the world table
//!   (a score table measured in maps).
//! - [`fuzzy`]: trapezoidal membership functions and inference.
//! - [`genome`]: the chromosome of eq. (6) and [`ScoredRule`].
//! - [`fitness`]: rule fitness (FF, validity, ASF): the score table and
//!   the `grid` and `scan` evaluators.
//! - [`ga`]: operators, islands, the lockstep island driver and the GA
//!   parameters.
//! - [`irl`]: the coordinator's IRL loop, checkpoints, `learn.json`, and
//!   how it runs a round: the [`Transport`] trait, the in-process
//!   implementation, and the rounds on worker processes (`irl::remote`).
//! - [`farm`]: where a job's tasks run (the [`farm::Job`] trait; one
//!   farm of this process's threads, of workers, and of the threads again
//!   for the tasks left when every worker is gone).
//! - [`jobs`]: what a worker process can do: its jobs by kind, and rounds.
//! - [`transport`]: the workspace crate `fuzzy-irl-transport`, which knows
//!   no stage: links, membership, the messages, the learning rounds'
//!   protocol and the farm's wire side over bytes, local worker
//!   processes, and the iceoryx2 and Zenoh backends (cargo features; the
//!   core does not use them).
//! - [`wire`]: the one encoding of what crosses a process boundary (the
//!   transport crate's).
//! - [`sim`]: a Nomad 200-like robot with a sonar ring in polygon worlds.
//! - [`maps`]: procedural maps, their solvability check, and the fixed
//!   training, validation and evaluation suites.
//! - [`controller`]: the learned fuzzy controller and a proportional baseline.
//! - [`export`]: rule bases as FLL, FCL and readable text.
//! - [`refine`]: the closed-loop rule selection and tuning after IRL.
//! - [`survey`]: a world table built by driving the training maps
//!   (visits and look-aheads), and its cache.
//! - [`study`]: δ studies and `fig3.svg`.
//! - [`rules_file`]: the format of `rules.json`.
//! - [`say`]: stderr lines written whole (processes share a pipe).
//! - [`interrupt`]: stop signals, and the sections that end cleanly on one.
//! - [`fault`]: the named fault points of the end-to-end tests.
//!
//!   (These three and [`wire`] are the transport crate's, re-exported:
//!   every process of a run shares them.)
//! - [`checkpoint_file`]: the one reader and writer of the bincode state
//!   files (the learning and refine checkpoints, the world-table cache).
//! - [`config`], [`coverage`], [`input`], [`files`], [`seed`]:
//!   configuration, the covered mask, bad-input errors, atomic file
//!   writing, derived random streams.
//!
//! `docs/ARCHITECTURE.md` says what each module may import and why.
#![deny(missing_docs, missing_debug_implementations)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod checkpoint_file;
pub mod config;
pub mod controller;
pub mod coverage;
pub mod export;
pub mod farm;
pub mod files;
pub mod fitness;
pub mod fuzzy;
pub mod ga;
pub mod genome;
pub mod input;
pub mod irl;
pub mod jobs;
pub mod maps;
pub mod problem;
pub mod refine;
pub mod rules_file;
pub mod seed;
pub mod sim;
pub mod study;
pub mod survey;
// The stages on workers over the transport's in-memory backend.
#[cfg(test)]
mod tests;

// The transport crate, and the base it shares with every module here:
// the log line, the fault points, the stop signal and the wire encoding.
pub use fuzzy_irl_transport as transport;
pub use fuzzy_irl_transport::{fault, interrupt, say, wire};

pub use config::{Config, ConfigError};
pub use coverage::CoverageMask;
pub use fitness::{Evaluator, EvaluatorKind, Fitness, FitnessError};
pub use genome::{GenomeLayout, ScoredRule};
pub use irl::rounds::{InProcess, Transport, TransportError};
pub use irl::{IrlError, LearnState, Learner, Stop};
pub use problem::wall_following::WallFollowing;
pub use problem::{Problem, Variable};
