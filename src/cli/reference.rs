//! `docs/reference/cli.md`, generated from the command line itself: every
//! command's `--help`, in the order `fuzzy-irl --help` lists them. A test
//! fails when the file is stale; `FUZZY_IRL_BLESS=1 cargo test --release
//! --bin fuzzy-irl reference` rewrites it.

use std::fmt::Write;

/// The text of `docs/reference/cli.md`.
pub fn markdown() -> String {
    let mut cmd = super::command();
    cmd.build();
    let mut md = String::from(
        "# Command-line reference\n\n\
         Generated from `fuzzy-irl --help` and every command's `--help` \
         (`src/cli/reference.rs`; a test fails when this file is stale). \
         The standalone `fuzzy-irl-worker` takes the flags of `fuzzy-irl worker`.\n",
    );
    section(&mut md, &mut cmd, "fuzzy-irl");
    md
}

/// Appends `cmd`'s help under a heading `path`, then its subcommands'.
fn section(md: &mut String, cmd: &mut clap::Command, path: &str) {
    let help = cmd.render_long_help().to_string();
    let _ = write!(md, "\n## `{path}`\n\n```text\n{}\n```\n", help.trim_end());
    let names: Vec<String> = cmd
        .get_subcommands()
        .filter(|c| !c.is_hide_set() && c.get_name() != "help")
        .map(|c| c.get_name().to_string())
        .collect();
    for name in names {
        if let Some(sub) = cmd.find_subcommand_mut(&name) {
            section(md, sub, &format!("{path} {name}"));
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    /// `docs/reference/cli.md` is the generated text (rewritten with
    /// `FUZZY_IRL_BLESS=1`).
    #[test]
    fn the_cli_reference_is_the_generated_text() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/reference/cli.md");
        let want = super::markdown();
        if std::env::var_os("FUZZY_IRL_BLESS").is_some() {
            std::fs::write(&path, &want).unwrap();
        }
        let have = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            have == want,
            "docs/reference/cli.md is stale: run `FUZZY_IRL_BLESS=1 cargo test --release --bin fuzzy-irl reference`"
        );
    }

    /// Every flag of every command says what it does, and every command's
    /// help ends with its exit codes.
    #[test]
    fn every_flag_of_every_command_is_documented() {
        fn check(cmd: &clap::Command, path: &str) {
            for arg in cmd.get_arguments() {
                if arg.is_hide_set() {
                    continue;
                }
                let help = arg.get_long_help().or(arg.get_help());
                assert!(
                    help.is_some_and(|h| !h.to_string().trim().is_empty()),
                    "{path} --{}: no help",
                    arg.get_id()
                );
            }
            assert!(
                cmd.get_after_help()
                    .is_some_and(|h| h.to_string().contains("Exit codes")),
                "{path}: no exit codes in its help"
            );
            for sub in cmd.get_subcommands() {
                if sub.get_name() != "help" {
                    check(sub, &format!("{path} {}", sub.get_name()));
                }
            }
        }
        let mut cmd = super::super::command();
        cmd.build();
        check(&cmd, "fuzzy-irl");
    }
}
