//! Subcommands of the `fuzzy-irl` binary that live outside `main.rs`.

pub mod interop;
pub mod study;
