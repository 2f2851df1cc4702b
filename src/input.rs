//! Reading files from outside (configurations, study files, environments,
//! rule bases): the one error type of a bad input file, which names the
//! file, the field and what was expected.

use std::path::Path;

/// An error in an input file: which file, which field, why.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be read.
    #[error("{file}: cannot read the file")]
    Io {
        /// The file.
        file: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not valid for its format (syntax, unknown key, type).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// The parser's message, with line, column and key where it has them.
        message: String,
    },
    /// A value is not acceptable.
    #[error("{file}: field `{field}`: {reason}")]
    Invalid {
        /// The file (or the command-line flag that set the value).
        file: String,
        /// Dotted path of the field, e.g. `ga.population` or `wall[1].points_m[2]`.
        field: String,
        /// What is wrong: what was expected, and what was found.
        reason: String,
    },
}

impl InputError {
    /// An [`InputError::Invalid`] whose reason is "expected `expected`".
    pub fn expected(file: &str, field: &str, expected: impl std::fmt::Display) -> Self {
        Self::Invalid {
            file: file.to_string(),
            field: field.to_string(),
            reason: format!("expected {expected}"),
        }
    }
}

/// Reads an input file: its name for errors and its text.
pub fn read_input(path: &Path) -> Result<(String, String), InputError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| InputError::Io {
        file: file.clone(),
        source,
    })?;
    Ok((file, text))
}
