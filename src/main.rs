//! The `fuzzy-irl` command line: parses the arguments and runs the
//! subcommand (each lives in `src/cli/`); errors print as `error: …` and
//! exit with 2 for usage and configuration errors, 1 otherwise, and 130
//! when a stop signal (SIGINT, SIGTERM, SIGHUP) ended a run that hosts
//! workers: that run first stops its workers and removes what it made
//! (`fuzzy_irl::interrupt`); any other run, or a second
//! signal, ends at once with 130 (its files are crash-safe anyway).

mod cli;

use std::process::ExitCode;

/// Exit code after a stop signal (128 + SIGINT, as shells report it).
const INTERRUPTED: u8 = 130;

fn main() -> ExitCode {
    let (cli, hint) = cli::Cli::parse_args();
    // A worker ends on a stop signal as the standalone one does; the
    // coordinator that started it cleans up after it.
    if cli.is_worker() {
        return match cli.run() {
            Ok(()) => ExitCode::SUCCESS,
            Err(f) => ExitCode::from(f.code),
        };
    }
    let on_signal = hint.clone();
    let handler = ctrlc::set_handler(move || {
        if !fuzzy_irl::interrupt::request() {
            // Nothing to clean up: the run's report.html says it stopped.
            cli::report_on_signal();
            fuzzy_irl::say!("{}", on_signal.line());
            std::process::exit(i32::from(INTERRUPTED));
        }
        fuzzy_irl::say!("stopping: the workers are told to stop and this run's files removed");
    });
    if let Err(e) = handler {
        fuzzy_irl::say!(
            "warning: no handler for stop signals ({e}); a stop leaves shared files behind"
        );
    }
    match cli.run() {
        Ok(()) => ExitCode::SUCCESS,
        // The error is the stop itself, said on the way out by every
        // layer: the one line says what a user needs, how to go on.
        Err(_) if fuzzy_irl::interrupt::requested() => {
            fuzzy_irl::say!("{}", hint.line());
            ExitCode::from(INTERRUPTED)
        }
        Err(f) => {
            if !f.said {
                fuzzy_irl::say!("error: {:#}", f.error);
            }
            ExitCode::from(f.code)
        }
    }
}
