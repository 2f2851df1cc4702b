//! `fuzzy-irl-worker`: a worker process of the island model, for hosts
//! where only the worker is installed. The same code as `fuzzy-irl
//! worker` ([`fuzzy_irl::transport::worker_cli`]): it joins the run named
//! by `--run-id`, runs the islands (or drives the rule bases) the
//! coordinator assigns it, and exits when the coordinator says stop or
//! disappears.

use std::process::ExitCode;

use clap::Parser;
use fuzzy_irl::transport::worker_cli::{self, WorkerCli};

/// A worker of a `fuzzy-irl learn|refine --workers N` run, or of a
/// `fuzzy-irl coordinator` (the same as `fuzzy-irl worker`).
#[derive(Debug, Parser)]
#[command(
    name = "fuzzy-irl-worker",
    version,
    about,
    after_help = worker_cli::EXIT_CODES_HELP
)]
struct Args {
    #[command(flatten)]
    worker: WorkerCli,
}

fn main() -> ExitCode {
    ExitCode::from(worker_cli::run(
        Args::parse().worker,
        fuzzy_irl::jobs::SKILLS,
    ))
}
