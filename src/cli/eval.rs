//! `fuzzy-irl eval`: run a rule base on input rows (CSV) and write the
//! outputs of eq. (13) as CSV.

use std::path::PathBuf;

use fuzzy_irl::export::rows;
use fuzzy_irl::input::{Limit, read_bytes_limited, read_input};
use fuzzy_irl::rules_file::RulesFile;

use super::export::emit;
use super::{Failure, conjunction, usage};

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The rule base (rules.json from `learn`).
    #[arg(long, value_name = "PATH")]
    rules: PathBuf,
    /// CSV of input rows [default: stdin]: one column per input, in input
    /// order or named by a header line.
    #[arg(long, value_name = "PATH")]
    input: Option<PathBuf>,
    /// The outputs CSV to write, atomically [default: stdout]. `--output`
    /// is an older name of this flag.
    #[arg(long = "out", alias = "output", value_name = "PATH")]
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
    let (source, text) = match &args.input {
        Some(p) => read_input(p, Limit::ROWS).map_err(usage)?,
        None => {
            let bytes =
                read_bytes_limited(std::io::stdin(), "stdin", Limit::ROWS).map_err(usage)?;
            let text = String::from_utf8(bytes)
                .map_err(|_| usage(anyhow::anyhow!("stdin: not UTF-8 text")))?;
            ("stdin".to_string(), text)
        }
    };
    let input_rows = rows::read_rows(&text, &rb.inputs, &source).map_err(usage)?;
    emit(&rows::write_outputs(&rb, &input_rows), args.output.as_ref())
}
