//! The error type of the pictures crate.

/// Everything that can go wrong drawing a picture or writing a scene file.
///
/// Variants name what was wrong and where (the field, the file), so a
/// caller can fix the call without a debugger.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VizError {
    /// An error of the geometry crate (the object, the hand's shapes, the
    /// renderer's camera and rays).
    #[error(transparent)]
    Geometry(#[from] prefgrasp_geometry::GeometryError),
    /// An error of the kinematics crate (forward kinematics, joint values).
    #[error(transparent)]
    Kinematics(#[from] prefgrasp_kinematics::Error),
    /// A setting (picture size, camera preset, export) is invalid.
    #[error("setting `{field}`: {reason}")]
    InvalidSetting {
        /// The field (`shaded.width`, `export.segments`, ...).
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A pose (link, camera) given by the caller has non-finite entries or
    /// a rotation that is not a unit quaternion.
    #[error("{what} pose is invalid: {reason}")]
    InvalidPose {
        /// Which pose.
        what: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
    /// Link poses given by the caller are not one per link of the hand.
    #[error("{got} link poses given, the hand has {expected} links")]
    LinkPoseCount {
        /// The hand's number of links.
        expected: usize,
        /// The number given.
        got: usize,
    },
    /// The hand has no collision shapes (or shapes of another hand) to draw.
    #[error("hand `{hand}` has no collision shapes")]
    NoShapes {
        /// The hand's name.
        hand: String,
    },
    /// A point given by the caller has a NaN or infinite coordinate.
    #[error("{what} is not finite")]
    NonFinitePoint {
        /// Which point.
        what: &'static str,
    },
    /// A PNG could not be encoded.
    #[error("PNG encoding failed: {message}")]
    Png {
        /// The encoder's message.
        message: String,
    },
    /// A file (picture, scene) could not be written.
    #[error("cannot write `{path}`: {message}")]
    Io {
        /// The file.
        path: String,
        /// The system's message.
        message: String,
    },
}

/// The result type of the pictures crate.
pub type Result<T> = std::result::Result<T, VizError>;
