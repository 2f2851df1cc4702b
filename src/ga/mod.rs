//! The genetic algorithm of section 3: genome, operators, one island's
//! population, and the lockstep driver for several islands.

pub mod archipelago;
pub mod genome;
pub mod island;
pub mod operators;

pub use archipelago::{IslandResult, RoundSpec, run_islands};
pub use genome::GenomeLayout;
pub use island::{Candidate, Island, island_rng};
