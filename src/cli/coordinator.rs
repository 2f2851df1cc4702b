//! `fuzzy-irl coordinator`: a learning run, or with `--study FILE` a δ
//! study, whose workers are started by hand (on this host over iceoryx2,
//! or on others over Zenoh). Its flags are `learn`'s, with `--run-id` and
//! `--workers` required and `--connect-timeout-s` defaulting to 600 s;
//! `--worker-bin` is not one of them, since it starts no worker. With
//! `--study`, the study file says the points (δ values, seeds, runs,
//! environments) and the learning flags that name one run (`--delta`,
//! `--seed`, `--islands`, `--max-rules`, `--resume`) are refused; the
//! study resumes from its `--out` (default `out/study`) as `study` does.

use std::path::PathBuf;

use clap::parser::ValueSource;
use clap::{Arg, ArgMatches, Args, Command, FromArgMatches};

use super::Failure;
use super::learn::LearnArgs;

/// The flags of `coordinator`: `learn`'s ([`LearnArgs`]), tailored, and
/// `--study`.
#[derive(Debug, Clone)]
pub struct CoordinatorArgs {
    /// `learn`'s flags.
    pub learn: LearnArgs,
    /// `--study FILE`: coordinate a δ study instead of one learning run.
    pub study: Option<PathBuf>,
    /// The learning flags given on the command line that `--study` has
    /// no use for.
    learn_only: Vec<&'static str>,
    /// Whether `--out` was given.
    out_given: bool,
}

/// The flags of one learning run, which a study's points set themselves.
const LEARN_ONLY: [(&str, &str); 6] = [
    ("delta", "--delta"),
    ("seed", "--seed"),
    ("islands", "--islands"),
    ("max_rules", "--max-rules"),
    ("resume", "--resume"),
    ("checkpoint_interval_s", "--checkpoint-interval-s"),
];

/// `learn`'s flags as `coordinator` has them.
fn tailor(cmd: Command) -> Command {
    cmd.mut_arg("out", super::resumable_out_in("out/learn"))
        .mut_arg("run_id", |a: Arg| {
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
    .arg(
        Arg::new("study")
            .long("study")
            .value_name("FILE")
            .value_parser(clap::value_parser!(PathBuf))
            .help("Coordinate this δ study (TOML: deltas, seeds, runs_per_env, optional config and envs) instead of one learning run: each worker learns and drives whole points, one at a time; writes study.json, study.csv and fig3.svg into --out [default out: out/study]"),
    )
}

/// Whether flag `id` was given on the command line (not a default).
fn given(m: &ArgMatches, id: &str) -> bool {
    m.value_source(id) == Some(ValueSource::CommandLine)
}

impl FromArgMatches for CoordinatorArgs {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        Ok(Self {
            learn: LearnArgs::from_arg_matches(m)?,
            study: m.get_one::<PathBuf>("study").cloned(),
            learn_only: LEARN_ONLY
                .iter()
                .filter(|(id, _)| given(m, id))
                .map(|(_, flag)| *flag)
                .collect(),
            out_given: given(m, "out"),
        })
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(m)?;
        Ok(())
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
pub fn run(coordinator: CoordinatorArgs) -> Result<(), Failure> {
    let mut args = coordinator.learn;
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
    let Some(study) = coordinator.study else {
        return super::learn::run(args);
    };
    if let Some(flag) = coordinator.learn_only.first() {
        return Err(super::usage_msg(format!(
            "{flag}: not with --study (the study file says each point's δ and seed)"
        )));
    }
    let out = if coordinator.out_given {
        args.run.out.clone()
    } else {
        PathBuf::from("out/study")
    };
    super::study::run(super::study::StudyArgs::coordinated(study, out, args))
}
