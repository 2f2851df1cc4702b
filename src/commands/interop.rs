//! `fuzzy-irl export` and `fuzzy-irl eval`: learned rule bases for other
//! tools.

use std::io::{Read, Write};
use std::path::PathBuf;

use fuzzy_irl::export::{Format, Header, export, rows};
use fuzzy_irl::fuzzy::Conjunction;
use fuzzy_irl::output::{RulesFile, write_atomic};

use crate::{Failure, usage};

/// `fuzzy-irl export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The rule base (rules.json from `learn`).
    #[arg(long, value_name = "PATH")]
    rules: PathBuf,
    /// fll (fuzzylite), fcl (IEC 61131-7) or text (readable).
    #[arg(long, value_name = "fll|fcl|text")]
    format: String,
    /// Where to write (default: stdout). Written atomically.
    #[arg(long, value_name = "PATH")]
    output: Option<PathBuf>,
    /// Conjunction written into FLL and FCL (the one `simulate` and `eval` use).
    #[arg(long, value_name = "product|min", default_value = "product")]
    conjunction: String,
}

/// `fuzzy-irl eval`.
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

/// Parses `--conjunction`.
pub fn conjunction(s: &str) -> Result<Conjunction, Failure> {
    match s {
        "product" => Ok(Conjunction::Product),
        "min" => Ok(Conjunction::Min),
        other => Err(usage(anyhow::anyhow!(
            "--conjunction: expected product or min, got `{other}`"
        ))),
    }
}

/// Writes `text` to `output` (atomically) or to stdout.
fn emit(text: &str, output: Option<&PathBuf>) -> Result<(), Failure> {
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
pub fn run_export(args: ExportArgs) -> Result<(), Failure> {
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
    };
    let text = export(&file.rule_base(conjunction), &header, format);
    emit(&text, args.output.as_ref())
}

/// Runs `fuzzy-irl eval`.
pub fn run_eval(args: EvalArgs) -> Result<(), Failure> {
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
