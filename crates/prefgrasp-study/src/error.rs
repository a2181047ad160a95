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
    /// A JSON config file does not parse.
    #[error("config file {path}, line {line}, column {column}: {message}")]
    ConfigFile {
        /// The path.
        path: String,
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
    /// An error of the kinematics crate (hand models).
    #[error(transparent)]
    Kinematics(#[from] prefgrasp_kinematics::Error),
    /// An error of the geometry crate (shapes, contacts, rendering).
    #[error(transparent)]
    Geometry(#[from] prefgrasp_geometry::GeometryError),
    /// An error of the grasp crate (settling, quality).
    #[error(transparent)]
    Grasp(#[from] prefgrasp_grasp::GraspError),
    /// An error of the pictures crate (Fig. 7's rendered grasps).
    #[error(transparent)]
    Viz(#[from] prefgrasp_viz::VizError),
    /// An error of the control crate (task models, strategies).
    #[error(transparent)]
    Control(#[from] prefgrasp_control::ControlError),
    /// An error of the features crate (the interpretation layer).
    #[error(transparent)]
    Features(#[from] prefgrasp_features::FeatureError),
    /// An error of the transfer crate.
    #[error(transparent)]
    Transfer(#[from] prefgrasp_transfer::TransferError),
    /// A study or experiment setting is invalid.
    #[error("invalid setting `{field}`: {reason}")]
    InvalidConfig {
        /// The setting (a dotted path into the config).
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The trials do not support an experiment (a missing hand or task,
    /// too few trials).
    #[error("the trials cannot be used: {reason}")]
    Unusable {
        /// Why.
        reason: String,
    },
    /// A plot could not be drawn.
    #[error("plot {name}: {message}")]
    Plot {
        /// The plot's file name.
        name: String,
        /// The drawing backend's message.
        message: String,
    },
}

/// The result type of the study crate.
pub type Result<T> = std::result::Result<T, StudyError>;

pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> StudyError {
    StudyError::InvalidConfig {
        field: field.into(),
        reason: reason.into(),
    }
}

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
