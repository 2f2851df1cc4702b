//! What a stop by signal says: one line, `interrupted; resume with:
//! fuzzy-irl <command> --resume DIR …` for a run that can be resumed, or
//! why nothing can be. It is made from the command line before the run
//! starts (so the signal handler, which may end the process at once,
//! has it ready), and looks only at the time of the stop whether the
//! run's checkpoint is there yet.
//!
//! - `learn`, `refine` and `coordinator` (a learning run) resume with
//!   `--resume DIR` (DIR the run's `--out`, or its own `--resume`) and the
//!   flags given that say how the run is carried out (`--workers`,
//!   `--threads`, `--transport`, …); the flags that `--resume` refuses,
//!   because the checkpoint holds them, are left out.
//! - `study` and `coordinator --study` resume by the same command again:
//!   the points already in `study.json` are skipped.
//! - Every other command keeps nothing to resume from.

use std::ffi::OsString;
use std::path::PathBuf;

use clap::ArgMatches;
use clap::parser::ValueSource;

/// How the command under way goes on after a stop.
#[derive(Debug, Clone)]
pub enum ResumeHint {
    /// By this command line, once `marker` exists (before it does, the
    /// run has nothing to resume from yet).
    With {
        /// The command line, each word shell-quoted.
        line: String,
        /// The file a resume reads (a checkpoint, `study.json`).
        marker: PathBuf,
    },
    /// Nothing to resume from: the command starts over.
    Nothing {
        /// The subcommand's name.
        command: String,
    },
}

impl ResumeHint {
    /// The hint of the command line `argv` parsed into `matches` by `cmd`.
    pub fn of(cmd: &clap::Command, matches: &ArgMatches, argv: &[OsString]) -> Self {
        let Some((name, sub)) = matches.subcommand() else {
            return Self::Nothing {
                command: String::new(),
            };
        };
        let Some(sub_cmd) = cmd.find_subcommand(name) else {
            return Self::Nothing {
                command: name.into(),
            };
        };
        let study = name == "study" || (name == "coordinator" && given(sub, "study"));
        let dir = |id: &str| sub.get_one::<PathBuf>(id).cloned();
        match name {
            _ if study => match dir("out") {
                Some(out) => Self::With {
                    line: std::iter::once("fuzzy-irl".to_string())
                        .chain(argv.iter().skip(1).map(|a| quote(&a.to_string_lossy())))
                        .collect::<Vec<_>>()
                        .join(" "),
                    marker: out.join("study.json"),
                },
                None => Self::Nothing {
                    command: name.into(),
                },
            },
            "learn" | "refine" | "coordinator" => {
                let Some(run_dir) = dir("resume").or_else(|| dir("out")) else {
                    return Self::Nothing {
                        command: name.into(),
                    };
                };
                let mut words = vec![
                    "fuzzy-irl".to_string(),
                    name.to_string(),
                    "--resume".into(),
                    quote(&run_dir.display().to_string()),
                ];
                words.extend(kept_flags(sub_cmd, sub));
                Self::With {
                    line: words.join(" "),
                    marker: run_dir.join(CHECKPOINT_FILE),
                }
            }
            _ => Self::Nothing {
                command: name.into(),
            },
        }
    }

    /// The line to say now that a stop signal ended the run.
    pub fn line(&self) -> String {
        match self {
            Self::With { line, marker } if marker.is_file() => {
                format!("interrupted; resume with: {line}")
            }
            Self::With { marker, .. } => format!(
                "interrupted before its first checkpoint ({} was not written yet): nothing to resume; run the same command again",
                marker.display()
            ),
            Self::Nothing { command } if command.is_empty() => "interrupted".into(),
            Self::Nothing { command } => format!(
                "interrupted; nothing to resume: `fuzzy-irl {command}` keeps no checkpoint, run it again"
            ),
        }
    }
}

/// The checkpoint of `learn`, `refine` and `coordinator` runs (the same
/// name for both stages: `fuzzy_irl::irl::checkpoint::CHECKPOINT_FILE`).
const CHECKPOINT_FILE: &str = fuzzy_irl::irl::checkpoint::CHECKPOINT_FILE;

/// Whether flag `id` was given on the command line.
fn given(m: &ArgMatches, id: &str) -> bool {
    m.try_contains_id(id).unwrap_or(false) && m.value_source(id) == Some(ValueSource::CommandLine)
}

/// The flags given on the command line that a resume keeps: every one
/// but `--resume` and `--out`, those `--resume` refuses (the checkpoint
/// holds them) and hidden ones (for tests), in the command's order.
fn kept_flags(cmd: &clap::Command, m: &ArgMatches) -> Vec<String> {
    let resume = cmd.get_arguments().find(|a| a.get_id() == "resume");
    let refused = |a: &clap::Arg| {
        let id = a.get_id();
        id == "resume"
            || id == "out"
            || resume.is_some_and(|r| {
                cmd.get_arg_conflicts_with(a)
                    .iter()
                    .any(|c| c.get_id() == r.get_id())
                    || cmd
                        .get_arg_conflicts_with(r)
                        .iter()
                        .any(|c| c.get_id() == id)
            })
    };
    let mut words = Vec::new();
    for a in cmd.get_arguments() {
        let id = a.get_id().as_str();
        let Some(long) = a.get_long() else { continue };
        if a.is_hide_set() || refused(a) || !given(m, id) {
            continue;
        }
        if !a.get_action().takes_values() {
            words.push(format!("--{long}"));
            continue;
        }
        let Ok(Some(occurrences)) = m.try_get_raw_occurrences(id) else {
            continue;
        };
        let delimiter = a.get_value_delimiter();
        for values in occurrences {
            words.push(format!("--{long}"));
            let values: Vec<String> = values.map(|v| v.to_string_lossy().into_owned()).collect();
            match delimiter {
                Some(d) => words.push(quote(&values.join(&d.to_string()))),
                None => words.extend(values.iter().map(|v| quote(v))),
            }
        }
    }
    words
}

/// `word` as a POSIX shell reads it back: unchanged when it holds only
/// safe characters, else in single quotes.
fn quote(word: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "_./:,=@+-%".contains(c);
    if !word.is_empty() && word.chars().all(safe) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hint(args: &[&str]) -> ResumeHint {
        let argv: Vec<OsString> = std::iter::once("fuzzy-irl")
            .chain(args.iter().copied())
            .map(OsString::from)
            .collect();
        let cmd = crate::cli::command();
        let m = cmd.clone().try_get_matches_from(&argv).unwrap();
        ResumeHint::of(&cmd, &m, &argv)
    }

    fn line(h: &ResumeHint) -> &str {
        match h {
            ResumeHint::With { line, .. } => line,
            ResumeHint::Nothing { .. } => panic!("no resume: {h:?}"),
        }
    }

    #[test]
    fn learn_resumes_from_its_out_with_the_flags_of_how_it_runs_only() {
        let h = hint(&[
            "learn",
            "--delta",
            "0.3",
            "--seed",
            "4",
            "--out",
            "o/my run",
            "--threads",
            "2",
            "--quiet",
        ]);
        assert_eq!(
            line(&h),
            "fuzzy-irl learn --resume 'o/my run' --threads 2 --quiet"
        );
        let ResumeHint::With { marker, .. } = &h else {
            unreachable!()
        };
        assert_eq!(marker, &PathBuf::from("o/my run/checkpoint.bin"));
    }

    #[test]
    fn every_resume_line_parses_back_as_a_resume() {
        for args in [
            &["learn", "--workers", "2", "--islands", "2", "--out", "x"][..],
            &[
                "refine",
                "--rules",
                "r.json",
                "--suite",
                "training:3",
                "--passes",
                "1",
                "--threads",
                "1",
                "--out",
                "y",
            ],
            &[
                "coordinator",
                "--run-id",
                "demo",
                "--workers",
                "2",
                "--transport",
                "zenoh",
                "--key-file",
                "k",
                "--out",
                "z",
            ],
            &["learn", "--resume", "w", "--max-rules", "3"],
        ] {
            let h = hint(args);
            let words: Vec<&str> = line(&h).split(' ').skip(1).collect();
            let parsed = crate::cli::command()
                .try_get_matches_from(std::iter::once("fuzzy-irl").chain(words.iter().copied()));
            assert!(
                parsed.is_ok(),
                "{args:?}: {} does not parse: {parsed:?}",
                line(&h)
            );
            assert!(words.contains(&"--resume"), "{}", line(&h));
        }
        let h = hint(&[
            "coordinator",
            "--run-id",
            "demo",
            "--workers",
            "2",
            "--out",
            "z",
        ]);
        assert_eq!(
            line(&h),
            "fuzzy-irl coordinator --resume z --run-id demo --workers 2"
        );
    }

    #[test]
    fn a_study_resumes_by_the_same_command_and_others_have_nothing() {
        let h = hint(&["study", "--deltas", "0.1,0.2", "--out", "s t"]);
        assert_eq!(line(&h), "fuzzy-irl study --deltas 0.1,0.2 --out 's t'");
        let ResumeHint::With { marker, .. } = &h else {
            unreachable!()
        };
        assert_eq!(marker, &PathBuf::from("s t/study.json"));
        for args in [&["reproduce"][..], &["simulate", "--baseline"]] {
            assert!(matches!(hint(args), ResumeHint::Nothing { .. }), "{args:?}");
            assert!(hint(args).line().contains("nothing to resume"));
        }
    }

    #[test]
    fn the_line_waits_for_the_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let h = hint(&["learn", "--out", out.to_str().unwrap()]);
        assert!(h.line().contains("nothing to resume"), "{}", h.line());
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("checkpoint.bin"), b"x").unwrap();
        assert!(
            h.line()
                .starts_with("interrupted; resume with: fuzzy-irl learn --resume "),
            "{}",
            h.line()
        );
    }
}
