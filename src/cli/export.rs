//! `fuzzy-irl export`: a learned rule base as fuzzylite FLL, IEC 61131-7
//! FCL or readable text, for other tools.

use std::io::Write;
use std::path::PathBuf;

use fuzzy_irl::export::{Format, Header, export};
use fuzzy_irl::files::write_atomic;
use fuzzy_irl::rules_file::RulesFile;

use super::{Failure, conjunction, usage};

/// `fuzzy-irl export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The rule base (rules.json from `learn`).
    #[arg(long, value_name = "PATH")]
    rules: PathBuf,
    /// fll (fuzzylite), fcl (IEC 61131-7) or text (readable).
    #[arg(long, value_name = "fll|fcl|text")]
    format: String,
    /// The file to write, atomically [default: stdout]. `--output` is an
    /// older name of this flag.
    #[arg(long = "out", alias = "output", value_name = "PATH")]
    output: Option<PathBuf>,
    /// Conjunction written into FLL and FCL (the one `simulate` and `eval` use).
    #[arg(long, value_name = "product|min", default_value = "product")]
    conjunction: String,
}

/// `fuzzy-irl eval`.
/// Writes `text` to `output` (atomically) or to stdout.
pub(super) fn emit(text: &str, output: Option<&PathBuf>) -> Result<(), Failure> {
    match output {
        Some(p) => write_atomic(p, text.as_bytes())
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", p.display()))?,
        None => {
            let mut out = std::io::stdout().lock();
            // A closed pipe (`| head`) is not an error worth reporting.
            let _ = out.write_all(text.as_bytes()).and_then(|()| out.flush());
        }
    }
    Ok(())
}

/// Runs `fuzzy-irl export`.
pub fn run(args: ExportArgs) -> Result<(), Failure> {
    let format: Format = args
        .format
        .parse()
        .map_err(|e: String| usage(anyhow::anyhow!("--format: {e}")))?;
    let conjunction = conjunction(&args.conjunction)?;
    let file = RulesFile::load(&args.rules).map_err(usage)?;
    let header = Header {
        name: file.problem.clone(),
        description: format!(
            "fuzzy-irl rule base for {}: {} rules, delta {}, seed {}, K = {} island(s), {} of {} examples covered",
            file.problem,
            file.rules.len(),
            file.delta,
            file.seed,
            file.islands,
            file.examples_covered,
            file.examples_total
        ),
        perception: fuzzy_irl::sim::perception::summary(
            &file.config.simulator,
            file.config.forward_model.control_period_s,
            file.config.wall_following.max_velocity_m_s,
        ),
    };
    let text = export(&file.rule_base(conjunction), &header, format);
    emit(&text, args.output.as_ref())
}
