//! The genetic algorithm of section 3: operators, one island's
//! population, and the lockstep driver for several islands.

pub mod archipelago;
pub mod island;
pub mod operators;
pub mod params;

pub use archipelago::{IslandResult, RoundSpec, run_islands};
pub use island::{Island, island_rng};
pub use params::{GaConfig, IslandConfig, Topology};
