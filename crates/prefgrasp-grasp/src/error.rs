//! The error type of the grasp crate.

/// Everything that can go wrong executing a grasp on the object or
/// measuring its quality.
///
/// Variants name what was wrong and where (the field, the finger), so a
/// caller can fix the call without a debugger.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GraspError {
    /// An error of the geometry crate (the object, the hand's shapes, the
    /// contact and clearance queries).
    #[error(transparent)]
    Geometry(#[from] prefgrasp_geometry::GeometryError),
    /// An error of the kinematics crate (forward kinematics, joint values,
    /// limits).
    #[error(transparent)]
    Kinematics(#[from] prefgrasp_kinematics::Error),
    /// A setting (settling, quality) is invalid.
    #[error("setting `{field}`: {reason}")]
    InvalidSetting {
        /// The field (`settle.tolerance`, `quality.friction`, ...).
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A contact point or normal given by the caller has a NaN or infinite
    /// coordinate.
    #[error("{what} is not finite")]
    NonFinitePoint {
        /// Which point.
        what: &'static str,
    },
    /// The hand has no collision shapes (or shapes of another hand), so it
    /// cannot be settled on the object.
    #[error("hand `{hand}` has no collision shapes to settle")]
    NoShapes {
        /// The hand's name.
        hand: String,
    },
    /// The palm cannot retreat out of the object within the allowed
    /// distance.
    #[error("the palm is still {depth} m inside the object after retreating {retreat} m")]
    PalmCannotClear {
        /// The retreat tried (m).
        retreat: f64,
        /// The penetration left (m).
        depth: f64,
    },
    /// A finger is inside the object when open and at every pose between
    /// open and its plan: it cannot open out of it.
    #[error("finger `{finger}` is {depth} m inside the object when open and cannot open out of it")]
    FingerStartsInside {
        /// The finger's name.
        finger: String,
        /// Its penetration depth when open (m).
        depth: f64,
    },
}

/// The result type of the grasp crate.
pub type Result<T> = std::result::Result<T, GraspError>;
