//! The `fuzzy-irl` command line: parses the arguments and runs the
//! subcommand (each lives in `src/cli/`); errors print as `error: …` and
//! exit with 2 for usage and configuration errors, 1 otherwise.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    match cli::Cli::parse().run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            fuzzy_irl::say!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}
