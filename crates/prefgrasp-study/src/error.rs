//! The error type of the study crate.

/// Everything that can go wrong reading trials or running the study.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A trial file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// A trial (JSON record or CSV line) is invalid.
    #[error("{location}: field `{field}`: {reason}")]
    BadTrial {
        /// Where: `trial 12` (JSON) or `line 37` (CSV, 1-based, header = line 1).
        location: String,
        /// The field.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A JSON trial file does not parse.
    #[error("JSON trial file, line {line}, column {column}: {message}")]
    Json {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// An error of the model crate.
    #[error(transparent)]
    Model(#[from] prefgrasp_model::ModelError),
}

/// The result type of the study crate.
pub type Result<T> = std::result::Result<T, StudyError>;

pub(crate) fn bad(
    location: impl Into<String>,
    field: impl Into<String>,
    reason: impl Into<String>,
) -> StudyError {
    StudyError::BadTrial {
        location: location.into(),
        field: field.into(),
        reason: reason.into(),
    }
}
