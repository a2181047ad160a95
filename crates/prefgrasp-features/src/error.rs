//! The error type of the features crate.

use prefgrasp_control::ControlError;
use prefgrasp_geometry::GeometryError;
use prefgrasp_grasp::GraspError;
use prefgrasp_kinematics::Error as KinematicsError;

/// Everything that can go wrong computing features.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FeatureError {
    /// A kinematics error (configuration, forward kinematics).
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// A geometry error (shapes, contacts, rendering).
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// A grasp execution error (settling, quality).
    #[error(transparent)]
    Grasp(#[from] GraspError),
    /// A control error (task model, intent).
    #[error(transparent)]
    Control(#[from] ControlError),
    /// A feature came out NaN or infinite.
    #[error("feature `{feature}` of proposal {proposal} is not finite ({value})")]
    NonFinite {
        /// The feature.
        feature: String,
        /// The proposal's index.
        proposal: usize,
        /// The value.
        value: f64,
    },
    /// The inputs do not belong together (a configuration of another hand,
    /// an intent over other tasks, ...).
    #[error("mismatched inputs: {reason}")]
    Mismatch {
        /// What does not fit.
        reason: String,
    },
    /// The feature set is empty.
    #[error("the feature set is empty")]
    EmptyFeatureSet,
    /// Two features share a name.
    #[error("feature name `{name}` is used twice")]
    DuplicateFeature {
        /// The name.
        name: String,
    },
    /// The grounded task models cannot be fitted (too few grasps of a
    /// task, invalid settings).
    #[error("grounded task models: {reason}")]
    Grounding {
        /// What is wrong, with the counts.
        reason: String,
    },
    /// A setting is invalid.
    #[error("invalid setting `{field}`: {reason}")]
    InvalidSetting {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
}

/// The result type of the features crate.
pub type Result<T> = std::result::Result<T, FeatureError>;
