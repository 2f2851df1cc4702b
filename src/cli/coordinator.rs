//! `fuzzy-irl coordinator`: a learning run whose workers are started by
//! hand (on this host over iceoryx2, or on others over Zenoh). Its flags
//! are `learn`'s, with `--run-id` and `--workers` required and
//! `--connect-timeout-s` defaulting to 600 s; `--worker-bin` is not one of
//! them, since it starts no worker.

use clap::{Arg, ArgMatches, Args, Command, FromArgMatches};

use super::Failure;
use super::learn::LearnArgs;

/// The flags of `coordinator`: `learn`'s ([`LearnArgs`]), tailored.
#[derive(Debug, Clone)]
pub struct CoordinatorArgs(pub LearnArgs);

/// `learn`'s flags as `coordinator` has them.
fn tailor(cmd: Command) -> Command {
    cmd.mut_arg("run_id", |a: Arg| {
        a.required(true).help(
            "Run id naming the run's iceoryx2 services or Zenoh keys; each worker joins with `fuzzy-irl worker --run-id ID`",
        )
    })
    .mut_arg("workers", |a: Arg| {
        a.required(true)
            .default_value(None::<&str>)
            .help("Workers to wait for (N >= 1), started by hand with `fuzzy-irl worker --run-id ID`; island k runs on worker k mod N")
    })
    .mut_arg("connect_timeout_s", |a: Arg| {
        a.help("How long to wait for the workers to join, s [default: 600]")
    })
    .mut_arg("worker_bin", |a: Arg| a.hide(true))
}

impl FromArgMatches for CoordinatorArgs {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        LearnArgs::from_arg_matches(m).map(Self)
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        self.0.update_from_arg_matches(m)
    }
}

impl Args for CoordinatorArgs {
    fn augment_args(cmd: Command) -> Command {
        tailor(LearnArgs::augment_args(cmd))
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        tailor(LearnArgs::augment_args_for_update(cmd))
    }
}

/// Runs `fuzzy-irl coordinator`.
pub fn run(CoordinatorArgs(mut args): CoordinatorArgs) -> Result<(), Failure> {
    let w = &mut args.procs;
    w.manual = true;
    if w.run_id.is_none() || w.workers == 0 {
        return Err(super::usage_msg(
            "--workers: expected at least 1 worker with --run-id ID, got 0".into(),
        ));
    }
    if w.worker_bin.is_some() {
        return Err(super::usage_msg(
            "--worker-bin: coordinator starts no worker (start each with `fuzzy-irl worker --run-id ID`)".into(),
        ));
    }
    super::learn::run(args)
}
