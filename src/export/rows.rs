//! Input rows in, outputs out: the CSV of `fuzzy-irl eval`, so any tool
//! can compare its own inference with this crate's.
//!
//! Input: one row per line, one column per input variable, separated by
//! commas. The first line may be a header naming every input (in any
//! order); without one, the columns are in input order. Blank lines and
//! lines starting with `#` are skipped. Output: a header with the output
//! names and `fired`, then per row the outputs of eq. (13) (shortest text
//! that reads back to the same `f64`) and `1`; where no rule fires, `0.0`
//! for every output (the command the simulator's controller sends there,
//! and the `default` of the FLL and FCL exports) and `0`.

use std::fmt::Write;

use crate::fuzzy::RuleBase;
use crate::problem::Variable;

/// A bad input row.
#[derive(Debug, thiserror::Error)]
pub enum RowsError {
    /// A field is not a number.
    #[error(
        "{source_name}: line {line}, column {column} (`{variable}`): expected a number, got {got:?}"
    )]
    NotANumber {
        /// File name or `stdin`.
        source_name: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The input of that column.
        variable: String,
        /// The text found.
        got: String,
    },
    /// A row has the wrong number of fields.
    #[error(
        "{source_name}: line {line}: expected {expected} comma-separated values ({names}), got {got}"
    )]
    Width {
        /// File name or `stdin`.
        source_name: String,
        /// 1-based line.
        line: usize,
        /// Number of inputs.
        expected: usize,
        /// The inputs' names.
        names: String,
        /// Fields found.
        got: usize,
    },
    /// The header does not name the inputs.
    #[error("{source_name}: line {line}: header: {reason}")]
    Header {
        /// File name or `stdin`.
        source_name: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

/// Reads the rows of `text` (from `source_name`) for `inputs`; each row
/// comes back in input order.
pub fn read_rows(
    text: &str,
    inputs: &[Variable],
    source_name: &str,
) -> Result<Vec<Vec<f64>>, RowsError> {
    let names = inputs
        .iter()
        .map(|v| v.name.as_str())
        .collect::<Vec<_>>()
        .join(",");
    let mut order: Option<Vec<usize>> = None;
    let mut rows = Vec::new();
    let mut first = true;
    for (n, raw) in text.lines().enumerate() {
        let line = n + 1;
        let trimmed = raw.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
        if fields.len() != inputs.len() {
            return Err(RowsError::Width {
                source_name: source_name.into(),
                line,
                expected: inputs.len(),
                names,
                got: fields.len(),
            });
        }
        if first {
            first = false;
            // A header names every column; a first line with numbers in
            // it is a row (and a field that is not one, a typo in it).
            if fields.iter().all(|f| f.parse::<f64>().is_err()) {
                order =
                    Some(
                        header_order(&fields, inputs).map_err(|reason| RowsError::Header {
                            source_name: source_name.into(),
                            line,
                            reason,
                        })?,
                    );
                continue;
            }
        }
        let mut row = vec![0.0; inputs.len()];
        for (c, f) in fields.iter().enumerate() {
            let j = order.as_ref().map_or(c, |o| o[c]);
            row[j] = f.parse::<f64>().map_err(|_| RowsError::NotANumber {
                source_name: source_name.into(),
                line,
                column: c + 1,
                variable: inputs[j].name.clone(),
                got: (*f).to_string(),
            })?;
        }
        rows.push(row);
    }
    Ok(rows)
}

/// For each header column, the index of the input it names.
fn header_order(fields: &[&str], inputs: &[Variable]) -> Result<Vec<usize>, String> {
    let mut order = Vec::with_capacity(fields.len());
    for f in fields {
        let Some(j) = inputs.iter().position(|v| v.name == *f) else {
            return Err(format!(
                "`{f}` is not an input; expected the names {}",
                inputs
                    .iter()
                    .map(|v| v.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        };
        if order.contains(&j) {
            return Err(format!("`{f}` appears twice"));
        }
        order.push(j);
    }
    Ok(order)
}

/// The outputs of `rb` on every row, as CSV with a header.
pub fn write_outputs(rb: &RuleBase, rows: &[Vec<f64>]) -> String {
    let mut s = String::new();
    for v in &rb.outputs {
        let _ = write!(s, "{},", v.name);
    }
    s.push_str("fired\n");
    let mut out = vec![0.0; rb.outputs.len()];
    for x in rows {
        let fired = rb.infer(x, &mut out);
        for y in &out {
            let y = if fired { *y } else { 0.0 };
            let _ = write!(s, "{y:?},");
        }
        s.push_str(if fired { "1\n" } else { "0\n" });
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::sample;

    #[test]
    fn rows_by_position_or_by_header_give_the_same_outputs() {
        let rb = sample();
        let plain = read_rows("0.1,0.4\n\n# note\n2.9,0.0\n", &rb.inputs, "x").unwrap();
        let named = read_rows("LV,RD\n0.4,0.1\n0.0,2.9\n", &rb.inputs, "x").unwrap();
        assert_eq!(plain, named);
        let out = write_outputs(&rb, &plain);
        let mut lines = out.lines();
        assert_eq!(
            lines.next(),
            Some("linear_acceleration,angular_velocity,fired")
        );
        let mut y = vec![0.0; 2];
        assert!(rb.infer(&plain[0], &mut y));
        assert_eq!(
            lines.next(),
            Some(format!("{:?},{:?},1", y[0], y[1]).as_str())
        );
        // RD 2.9 is far from every RD term: no rule fires, and the
        // outputs are the simulator's zero command.
        assert_eq!(lines.next(), Some("0.0,0.0,0"));
    }

    #[test]
    fn bad_rows_say_where_and_what() {
        let rb = sample();
        let e = read_rows("0.1,0.4\n0.2,abc\n", &rb.inputs, "in.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("in.csv: line 2, column 2 (`LV`)") && e.contains("\"abc\""),
            "{e}"
        );
        let e = read_rows("0.1\n", &rb.inputs, "in.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("expected 2 comma-separated values (RD,LV), got 1"),
            "{e}"
        );
        let e = read_rows("RD,speed\n", &rb.inputs, "in.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`speed` is not an input"), "{e}");
        let e = read_rows("RD,RD\n", &rb.inputs, "in.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("appears twice"), "{e}");
        // A typo in the first data row is a bad number, not a header.
        let e = read_rows("0.5,abc\n", &rb.inputs, "in.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("in.csv: line 1, column 2 (`LV`)") && e.contains("\"abc\""),
            "{e}"
        );
    }
}
