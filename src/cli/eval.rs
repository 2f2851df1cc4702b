//! `fuzzy-irl eval`: run a rule base on input rows (CSV) and write the
//! outputs of eq. (13) as CSV.

use std::io::Read;
use std::path::PathBuf;

use fuzzy_irl::export::rows;
use fuzzy_irl::output::RulesFile;

use super::export::emit;
use super::{Failure, conjunction, usage};

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The rule base (rules.json from `learn`).
    #[arg(long, value_name = "PATH")]
    rules: PathBuf,
    /// CSV of input rows (default: stdin): one column per input, in input
    /// order or named by a header line.
    #[arg(long, value_name = "PATH")]
    input: Option<PathBuf>,
    /// Where to write the outputs CSV (default: stdout). Written atomically.
    #[arg(long, value_name = "PATH")]
    output: Option<PathBuf>,
    /// Conjunction of the inference.
    #[arg(long, value_name = "product|min", default_value = "product")]
    conjunction: String,
}

/// Runs `fuzzy-irl eval`.
pub fn run(args: EvalArgs) -> Result<(), Failure> {
    let conjunction = conjunction(&args.conjunction)?;
    let file = RulesFile::load(&args.rules).map_err(usage)?;
    let rb = file.rule_base(conjunction);
    let (text, source) = match &args.input {
        Some(p) => (
            std::fs::read_to_string(p).map_err(|e| {
                usage(anyhow::anyhow!(
                    "{}: cannot read the file: {e}",
                    p.display()
                ))
            })?,
            p.display().to_string(),
        ),
        None => {
            let mut s = String::new();
            std::io::stdin()
                .read_to_string(&mut s)
                .map_err(|e| usage(anyhow::anyhow!("stdin: cannot read: {e}")))?;
            (s, "stdin".to_string())
        }
    };
    let input_rows = rows::read_rows(&text, &rb.inputs, &source).map_err(usage)?;
    emit(&rows::write_outputs(&rb, &input_rows), args.output.as_ref())
}
