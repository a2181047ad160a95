//! The error type of the control crate.

/// Everything that can go wrong when fitting task models or proposing a
/// robot grasp.
///
/// Variants name what was wrong and where (which task, which attribute,
/// which setting).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// An error of the kinematics crate (hand, attributes, bounds).
    #[error(transparent)]
    Kinematics(#[from] prefgrasp_kinematics::Error),
    /// An input number is NaN or infinite.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// Which input (`human attributes`, `intent`, `bounds.lower`, ...).
        what: &'static str,
        /// Index of the value in that input.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// An input vector has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    WrongLength {
        /// Which input.
        what: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A lower bound is above its upper bound.
    #[error("bounds of `{attribute}`: lower {lower} is above upper {upper}")]
    InvertedBounds {
        /// The attribute's name.
        attribute: &'static str,
        /// `L_a`.
        lower: f64,
        /// `U_a`.
        upper: f64,
    },
    /// The bounds admit no point with a unit palm direction.
    #[error("bounds: no unit palm direction lies inside the palm-direction box ({reason})")]
    InfeasibleBounds {
        /// Why.
        reason: String,
    },
    /// A covariance matrix is not symmetric positive definite.
    #[error("task `{task}`: covariance is singular or not positive definite ({reason})")]
    SingularCovariance {
        /// The task.
        task: String,
        /// What the factorisation found.
        reason: String,
    },
    /// A covariance matrix or mean has NaN or infinite entries.
    #[error("task `{task}`: {what} has a non-finite entry at {index} ({value})")]
    NonFiniteParameter {
        /// The task.
        task: String,
        /// `mean` or `covariance`.
        what: &'static str,
        /// Flattened index of the entry.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A task has too few samples to fit its Gaussian.
    #[error("task `{task}`: {count} samples, at least {required} are needed")]
    TooFewSamples {
        /// The task.
        task: String,
        /// Samples given.
        count: usize,
        /// Samples needed.
        required: usize,
    },
    /// A grasp sample file is malformed ([`crate::samples`]).
    #[error("grasp samples, {at}, `{field}`: {reason}")]
    SampleFile {
        /// Where: `line N` of a CSV file, `samples[k]` of a JSON file, or
        /// `file`.
        at: String,
        /// The field (a column, an attribute, `task`, `header`, ...).
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The task list is invalid (empty, empty or repeated names).
    #[error("task list: {reason}")]
    InvalidTasks {
        /// What is wrong.
        reason: String,
    },
    /// A task name or index is unknown.
    #[error("unknown task `{task}`")]
    UnknownTask {
        /// The name (or index) given.
        task: String,
    },
    /// A task distribution is invalid (negative, not summing to one, or
    /// over a different number of tasks than the model).
    #[error("task distribution: {reason}")]
    InvalidDistribution {
        /// What is wrong.
        reason: String,
    },
    /// A setting is out of its range.
    #[error("setting `{field}`: {reason}")]
    InvalidSetting {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The QP solver could not be set up or updated.
    #[error("QP solver: {message}")]
    Solver {
        /// clarabel's message.
        message: String,
    },
}

/// The result type of the control crate.
pub type Result<T> = std::result::Result<T, ControlError>;
