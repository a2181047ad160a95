//! The facade's error type.

/// Everything that can go wrong building or calling an [`Assistant`](super::Assistant).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AssistError {
    /// A kinematics error (the command, the hands).
    #[error(transparent)]
    Kinematics(#[from] crate::kinematics::Error),
    /// A geometry error (shapes, contacts, clearance, rendering).
    #[error(transparent)]
    Geometry(#[from] crate::geometry::GeometryError),
    /// A grasp execution error (settling, quality).
    #[error(transparent)]
    Grasp(#[from] crate::grasp::GraspError),
    /// A control error (intent, strategies).
    #[error(transparent)]
    Control(#[from] crate::control::ControlError),
    /// A feature error.
    #[error(transparent)]
    Features(#[from] crate::features::FeatureError),
    /// A model error.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// The parts do not fit together.
    #[error("assistant set-up: {reason}")]
    Setup {
        /// What does not fit.
        reason: String,
    },
    /// An assistant model file is invalid.
    #[error("assistant model: {reason}")]
    ModelFile {
        /// What is wrong.
        reason: String,
    },
    /// Feedback for a command this assistant did not assist, or no longer
    /// remembers, or was already ranked.
    #[error("no assisted command with id {id} to rank (unknown, forgotten or already ranked)")]
    UnknownCommand {
        /// The id given.
        id: u64,
    },
    /// An operator profile file is malformed, truncated, of another version
    /// or holds a bad ranking.
    #[error("operator profile: {reason}")]
    ProfileFile {
        /// What is wrong.
        reason: String,
    },
    /// An operator profile is for another hand, strategies, features or tasks.
    #[error("operator profile is for {what} {profile}, the assistant has {assistant}")]
    ProfileMismatch {
        /// What differs: `"hand"`, `"strategies"`, `"features"` or `"tasks"`.
        what: &'static str,
        /// The profile's.
        profile: String,
        /// The assistant's.
        assistant: String,
    },
}

/// The result type of the facade.
pub type Result<T> = std::result::Result<T, AssistError>;

impl AssistError {
    /// A strategy stage's error ([`crate::features::CommandStage::run`]) in
    /// the family it comes from: a strategy's or the task model's
    /// [`crate::control::ControlError`] as [`AssistError::Control`] (as
    /// when the assistant called the strategies itself), the rest as
    /// [`AssistError::Features`].
    pub(crate) fn from_stage(e: crate::features::FeatureError) -> Self {
        match e {
            crate::features::FeatureError::Control(c) => Self::Control(c),
            other => Self::Features(other),
        }
    }
}
