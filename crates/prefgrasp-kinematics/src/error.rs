//! The error type of the kinematics crate.

/// Everything that can go wrong when loading a hand or computing with it.
///
/// Variants name the joint, link or field that is wrong and say how, so a
/// user can fix the file or the call without a debugger.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The URDF text could not be parsed by urdf-rs.
    #[error("URDF parse error: {message}")]
    UrdfParse {
        /// What urdf-rs reported.
        message: String,
    },
    /// A file could not be read.
    #[error("cannot read {path}: {message}")]
    Io {
        /// The path that was read.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// The URDF has no link at all.
    #[error("the URDF has no links")]
    NoLinks,
    /// Two links share a name.
    #[error("link name `{link}` is used more than once")]
    DuplicateLink {
        /// The repeated name.
        link: String,
    },
    /// Two joints share a name.
    #[error("joint name `{joint}` is used more than once")]
    DuplicateJoint {
        /// The repeated name.
        joint: String,
    },
    /// A joint names a parent or child link that does not exist.
    #[error("joint `{joint}` names {role} link `{link}`, which does not exist")]
    MissingLink {
        /// The joint.
        joint: String,
        /// `"parent"` or `"child"`.
        role: &'static str,
        /// The missing link's name.
        link: String,
    },
    /// A link is the child of more than one joint: the URDF is not a tree.
    #[error(
        "link `{link}` has two parents (joint `{first_joint}` and joint `{second_joint}`): a URDF must be a tree"
    )]
    LinkWithTwoParents {
        /// The link.
        link: String,
        /// The first joint that names it as child.
        first_joint: String,
        /// The second joint that names it as child.
        second_joint: String,
    },
    /// More than one link has no parent.
    #[error(
        "the URDF has {count} root links (`{first}`, `{second}`, ...); exactly one is required"
    )]
    MultipleRoots {
        /// How many links have no parent.
        count: usize,
        /// One root.
        first: String,
        /// Another root.
        second: String,
    },
    /// Every link has a parent, or some links cannot be reached from the root.
    #[error("the joints form a cycle through link `{link}`")]
    Cycle {
        /// A link on the cycle.
        link: String,
    },
    /// A joint's child is its own parent.
    #[error("joint `{joint}` connects link `{link}` to itself")]
    SelfLoop {
        /// The joint.
        joint: String,
        /// The link.
        link: String,
    },
    /// A number in the file (origin, axis, limit, mimic) is NaN or infinite.
    #[error("joint `{joint}`: {field} is not finite ({value})")]
    NonFiniteJointValue {
        /// The joint.
        joint: String,
        /// Which field (`origin.xyz`, `axis`, `limit.lower`, ...).
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A number of a link's collision geometry is not finite or not positive.
    #[error("link `{link}`: collision geometry {field} is invalid ({value})")]
    InvalidGeometry {
        /// The link.
        link: String,
        /// Which field.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A joint's axis is the zero vector.
    #[error("joint `{joint}` has a zero axis")]
    ZeroAxis {
        /// The joint.
        joint: String,
    },
    /// A joint's lower limit is above its upper limit.
    #[error("joint `{joint}`: lower limit {lower} is above upper limit {upper}")]
    JointLimitInverted {
        /// The joint.
        joint: String,
        /// The lower limit.
        lower: f64,
        /// The upper limit.
        upper: f64,
    },
    /// A joint type this crate does not model (floating, planar, spherical).
    #[error("joint `{joint}` has unsupported type {kind}")]
    UnsupportedJointType {
        /// The joint.
        joint: String,
        /// The URDF type.
        kind: String,
    },
    /// A `<mimic>` tag names a joint that does not exist or cannot lead.
    #[error("joint `{joint}` mimics `{leader}`: {reason}")]
    InvalidMimic {
        /// The mimicking joint.
        joint: String,
        /// The joint it names.
        leader: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// A joint name given by the caller is not a joint of the model.
    #[error("unknown joint `{joint}`")]
    UnknownJoint {
        /// The name given.
        joint: String,
    },
    /// A link name given by the caller is not a link of the model.
    #[error("unknown link `{link}`")]
    UnknownLink {
        /// The name given.
        link: String,
    },
    /// A joint name given by the caller follows another joint (`<mimic>`)
    /// and cannot be set.
    #[error("joint `{joint}` mimics `{leader}` and cannot be set directly")]
    MimicJointSet {
        /// The mimicking joint.
        joint: String,
        /// The joint it follows.
        leader: String,
    },
    /// The same joint was given twice.
    #[error("joint `{joint}` is given more than once")]
    JointGivenTwice {
        /// The joint.
        joint: String,
    },
    /// A configuration vector has the wrong length.
    #[error("configuration has {got} values, the model expects {expected}")]
    ConfigurationLength {
        /// The model's number of values.
        expected: usize,
        /// The number given.
        got: usize,
    },
    /// A joint value is NaN or infinite.
    #[error("joint `{joint}`: value {value} is not finite")]
    NonFiniteJoint {
        /// The joint.
        joint: String,
        /// The value.
        value: f64,
    },
    /// A joint value is outside its limits (strict mode).
    #[error("joint `{joint}`: value {value} is outside its limits [{lower}, {upper}]")]
    OutOfLimits {
        /// The joint.
        joint: String,
        /// The value.
        value: f64,
        /// The lower limit.
        lower: f64,
        /// The upper limit.
        upper: f64,
    },
    /// A pose (base, camera) given by the caller has non-finite entries or a
    /// rotation that is not a unit quaternion.
    #[error("{what} pose is invalid: {reason}")]
    InvalidPose {
        /// Which pose.
        what: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
    /// The hand description does not parse.
    #[error("hand description parse error: {message}")]
    DescriptionParse {
        /// The parser's message.
        message: String,
    },
    /// The hand description is inconsistent with itself or with the URDF.
    #[error("hand description: {field}: {reason}")]
    InvalidDescription {
        /// Which field (`palm.normal`, `fingers[1].tip_link`, ...).
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// Grasp attributes given by the caller are invalid.
    #[error("grasp attribute `{attribute}`: {reason}")]
    InvalidAttribute {
        /// The attribute's name.
        attribute: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A workspace box or another bound is invalid.
    #[error("bounds `{field}`: {reason}")]
    InvalidBounds {
        /// The field.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

/// The result type of the kinematics crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Reads a text file, turning the OS error into [`Error::Io`] with the path.
pub(crate) fn read_text(path: &std::path::Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}
