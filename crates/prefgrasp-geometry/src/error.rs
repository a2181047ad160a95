//! The error type of the geometry crate.

/// Everything that can go wrong building the object, placing a hand's
/// shapes, querying contacts and clearances, or depth rendering.
///
/// Variants name what was wrong and where (the field, the shape, the
/// finger), so a caller can fix the call without a debugger.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GeometryError {
    /// An error of the kinematics crate (forward kinematics, joint values,
    /// limits).
    #[error(transparent)]
    Kinematics(#[from] prefgrasp_kinematics::Error),
    /// A cup parameter is invalid.
    #[error("cup parameter `{field}`: {reason}")]
    InvalidCup {
        /// The field (`cup.radius`, `cup.wall`, ...).
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A setting (renderer, queries, clearance) is invalid.
    #[error("setting `{field}`: {reason}")]
    InvalidSetting {
        /// The field (`render.width`, `opening.grid`, `settle.tolerance`, ...).
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A pose (link, palm, camera, shape) given by the caller has non-finite
    /// entries or a rotation that is not a unit quaternion.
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
    /// A geometric primitive given by the caller has an invalid size.
    #[error("{what}: {field} is invalid ({value}); sizes must be finite and positive")]
    InvalidShape {
        /// Which shape.
        what: String,
        /// Which field.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A query point given by the caller has a NaN or infinite coordinate.
    #[error("{what} is not finite")]
    NonFinitePoint {
        /// Which point.
        what: &'static str,
    },
    /// The camera is inside (or on the surface of) a solid of the scene.
    #[error("the camera at {position:?} is inside the {object} (signed distance {distance})")]
    CameraInsideObject {
        /// Which solid (`cup`, `hand shape`, `shape`).
        object: String,
        /// The camera position (object frame).
        position: [f64; 3],
        /// The camera's signed distance to that solid's surface.
        distance: f64,
    },
    /// The hand has no collision shapes (or shapes of another hand), so it
    /// cannot be settled on the object.
    #[error("hand `{hand}` has no collision shapes to settle")]
    NoShapes {
        /// The hand's name.
        hand: String,
    },
    /// parry3d does not support a shape-pair query (not expected for the
    /// primitives of this crate).
    #[error("unsupported geometric query: {what}")]
    UnsupportedQuery {
        /// The shapes involved.
        what: String,
    },
    /// A mesh file (OBJ, STL, Collada) could not be parsed.
    #[error("cannot parse {format} mesh: {message}")]
    MeshParse {
        /// The format tried (`OBJ`, `STL`, `Collada`).
        format: &'static str,
        /// What the parser reported, with the line or byte where known.
        message: String,
    },
    /// A mesh file could not be read.
    #[error("cannot read mesh file `{path}`: {message}")]
    MeshRead {
        /// The file.
        path: String,
        /// The system's message.
        message: String,
    },
    /// A mesh file's extension names no format this crate reads.
    #[error(
        "cannot tell the mesh format of `{path}` from its extension `{extension}`: expected .obj or .stl"
    )]
    UnknownMeshFormat {
        /// The file.
        path: String,
        /// Its extension (empty when it has none).
        extension: String,
    },
    /// A mesh holds no triangles.
    #[error("the {what} holds no triangles")]
    EmptyMesh {
        /// What was loaded (`OBJ data`, `STL data`, `triangle list`).
        what: &'static str,
    },
    /// A mesh vertex has a NaN or infinite coordinate (before or after
    /// scaling).
    #[error("mesh vertex {vertex}{} is not finite: {value:?}", line.map(|l| format!(" (line {l})")).unwrap_or_default())]
    NonFiniteVertex {
        /// The vertex's index (0-based, in the order of the file or of the
        /// vertex list).
        vertex: usize,
        /// The line of the file that defines it, where known (1-based).
        line: Option<usize>,
        /// Its coordinates.
        value: [f64; 3],
    },
    /// A triangle refers to a vertex the mesh does not have.
    #[error("mesh triangle {triangle} refers to vertex {index}, the mesh has {vertices} vertices")]
    TriangleIndexOutOfRange {
        /// The triangle's index (0-based).
        triangle: usize,
        /// The index out of range.
        index: u32,
        /// The number of vertices.
        vertices: usize,
    },
    /// Every triangle of a mesh has zero area.
    #[error("all {triangles} triangles of the mesh have zero area")]
    DegenerateMesh {
        /// The number of triangles given.
        triangles: usize,
    },
    /// A query that needs a closed mesh (an inside and an outside) was
    /// asked of an open one.
    #[error(
        "{what} needs a closed mesh (every edge shared by two consistently oriented triangles); this mesh is open"
    )]
    MeshNotClosed {
        /// The query (`signed distance`).
        what: &'static str,
    },
    /// A URDF mesh file that does not exist.
    #[error("mesh file `{}` does not exist", path.display())]
    MeshFileMissing {
        /// The file looked for (resolved from the URDF's name).
        path: std::path::PathBuf,
    },
    /// A `package://` mesh name whose package no search directory holds.
    #[error(
        "mesh `{filename}`: package `{package}` is in none of the package directories [{}] (set PREFGRASP_PACKAGE_PATH or pass the directories)",
        searched.iter().map(|p| format!("`{}`", p.display())).collect::<Vec<_>>().join(", ")
    )]
    UnknownPackage {
        /// The package.
        package: String,
        /// The mesh name as written.
        filename: String,
        /// The directories searched, in order.
        searched: Vec<std::path::PathBuf>,
    },
    /// A URDF mesh name that cannot name a file.
    #[error("mesh name `{filename}`: {reason}")]
    InvalidMeshName {
        /// The name as written.
        filename: String,
        /// Why.
        reason: &'static str,
    },
    /// A collision mesh in a format this crate does not read.
    #[error(
        "mesh file `{}` has the unsupported extension `{extension}`: expected .obj, .stl or .dae",
        path.display()
    )]
    UnsupportedMeshFormat {
        /// The file.
        path: std::path::PathBuf,
        /// Its extension, lower case (empty when it has none).
        extension: String,
    },
    /// A collision mesh whose vertices span no solid.
    #[error("mesh file `{}` is degenerate: {reason}", path.display())]
    DegenerateLinkMesh {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        reason: String,
    },
    /// A collision mesh met without the `mesh-files` feature.
    #[error(
        "link `{link}` has the collision mesh `{filename}`, but this build reads no mesh files (the `mesh-files` feature of prefgrasp-geometry); use MeshMode::Capsule or enable the feature"
    )]
    MeshFilesDisabled {
        /// The link.
        link: String,
        /// The mesh name.
        filename: String,
    },
    /// A set of points has no solid convex hull (too few, or all on a
    /// plane, a line or a point).
    #[error("no solid convex hull: {reason}")]
    DegenerateHull {
        /// Why.
        reason: String,
    },
    /// The convex hull computed for a set of points leaves one of them
    /// outside, by more than [`crate::hull::HULL_TOLERANCE`] of the points'
    /// size, even when built again on the points' principal axes: the
    /// points are too close to a plane, a line or each other to be hulled
    /// reliably. No hull is given rather than a wrong one.
    #[error(
        "no reliable convex hull: point {vertex} {value:?} is {distance:e} m outside the hull computed for the points (tolerance {tolerance:e} m); they are too near a plane, a line or each other"
    )]
    HullMissesVertex {
        /// The point's index in the input (among the hull's vertices when
        /// the hull itself is not convex).
        vertex: usize,
        /// Its coordinates.
        value: [f64; 3],
        /// How far outside the hull it is.
        distance: f64,
        /// The distance allowed.
        tolerance: f64,
    },
    /// A link mesh vertex (after the URDF's scale) beyond
    /// [`crate::urdf_mesh::MAX_MESH_COORDINATE`] metres on an axis: no hand
    /// link is that large; it is a unit or a scale gone wrong, or a
    /// corrupt file.
    #[error(
        "mesh file `{}`: vertex {vertex} at {value:?} m (after scale) is beyond ±{bound:e} m on an axis; check the file's unit and the URDF's scale",
        path.display()
    )]
    MeshVertexOutOfRange {
        /// The file.
        path: std::path::PathBuf,
        /// The vertex's index (0-based, in the order read).
        vertex: usize,
        /// Its coordinates after scale (m).
        value: [f64; 3],
        /// The bound (m).
        bound: f64,
    },
    /// Collada text the link mesh reader refuses before `mesh-loader`
    /// parses it: geometry whose accessors, indices or counts do not fit (an accessor's `count × stride` beyond its
    /// `<float_array>`, an index past its source, a reference to an
    /// element that does not exist, ...); see [`crate::urdf_mesh`].
    #[error("Collada <{element}> (line {line}): {reason}")]
    ColladaInvalid {
        /// The line of the element (1-based).
        line: u32,
        /// The element's tag.
        element: String,
        /// What is wrong.
        reason: String,
    },
    /// parry3d refused to build its triangle mesh (not expected after this
    /// crate's validation).
    #[error("cannot build the triangle mesh: {message}")]
    MeshBuild {
        /// parry3d's message.
        message: String,
    },
}

/// The result type of the geometry crate.
pub type Result<T> = std::result::Result<T, GeometryError>;
