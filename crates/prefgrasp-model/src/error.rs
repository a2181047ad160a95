//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in `prefgrasp-model`.
///
/// Each variant names what was wrong and where (which example, which
/// setting, which part of a model file).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A ranking problem needs at least two strategies and one feature.
    #[error(
        "a ranking problem needs >= 2 strategies and >= 1 feature, got {strategies} x {features}"
    )]
    BadShape {
        /// Number of strategies `K` asked for.
        strategies: usize,
        /// Number of features `M` asked for.
        features: usize,
    },
    /// An example's feature vector has the wrong length.
    #[error("example {example}: expected {expected} feature values (K x M), found {found}")]
    FeatureCount {
        /// Index of the example in the dataset (or in the input sequence).
        example: usize,
        /// `K * M`.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// A feature value is NaN or infinite.
    #[error("example {example}: feature value {index} is not finite ({value})")]
    NonFiniteFeature {
        /// Index of the example.
        example: usize,
        /// Index into the flattened `K x M` feature vector.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// An example's rank has the wrong length.
    #[error("example {example}: expected a rank of {expected} strategies, found {found}")]
    RankLength {
        /// Index of the example.
        example: usize,
        /// `K`.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// An example's rank is not a permutation of `1..=K`.
    #[error("example {example}: rank {rank:?} is not a permutation of 1..={strategies}")]
    NotAPermutation {
        /// Index of the example.
        example: usize,
        /// The rank given.
        rank: Vec<u32>,
        /// `K`.
        strategies: usize,
    },
    /// A dataset index is out of range.
    #[error("index {index} is out of range for a dataset of {len} examples")]
    IndexOutOfRange {
        /// The index given.
        index: usize,
        /// Number of examples.
        len: usize,
    },
    /// Two things that must have the same shape do not.
    #[error("{what}: expected {expected}, found {found}")]
    ShapeMismatch {
        /// What was compared.
        what: &'static str,
        /// The size required.
        expected: usize,
        /// The size found.
        found: usize,
    },
    /// A configuration field has an invalid value.
    #[error("invalid setting `{field}`: {reason}")]
    InvalidConfig {
        /// Name of the field.
        field: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// A part of a split that training needs is empty.
    #[error("the {part} set is empty")]
    EmptySet {
        /// `"training"`, `"validation"`, ...
        part: &'static str,
    },
    /// Normaliser parameters are invalid.
    #[error("feature normaliser: {reason}")]
    InvalidNormaliser {
        /// Why.
        reason: String,
    },
    /// The training loss became NaN or infinite.
    #[error("training diverged: the loss became {loss} at iteration {iteration}")]
    Diverged {
        /// Iteration (counted from 1 within the trainer) at which it happened.
        iteration: usize,
        /// The loss value.
        loss: f64,
    },
    /// A model file is structurally wrong (shapes, non-finite numbers,
    /// wrong format tag).
    #[error("corrupt model file: {reason}")]
    CorruptModel {
        /// What is wrong.
        reason: String,
    },
    /// A model file has a format version this build does not read.
    #[error("model file format version {found} is not supported (this build reads {supported})")]
    UnsupportedVersion {
        /// Version in the file.
        found: u64,
        /// Version this build reads and writes.
        supported: u64,
    },
    /// A model file is not valid JSON or does not match the schema.
    #[error("model file is not valid: {source}")]
    Json {
        /// The parser's error.
        #[from]
        source: serde_json::Error,
    },
    /// Reading or writing a file failed.
    #[error("cannot {action} {path}: {source}")]
    Io {
        /// `"read"` or `"write"`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// `Result` with [`ModelError`].
pub type Result<T, E = ModelError> = std::result::Result<T, E>;

pub(crate) fn invalid(field: &'static str, reason: impl Into<String>) -> ModelError {
    ModelError::InvalidConfig {
        field,
        reason: reason.into(),
    }
}
