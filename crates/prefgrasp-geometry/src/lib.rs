#![doc = include_str!("../README.md")]

pub mod clearance;
#[cfg(feature = "mesh-files")]
mod collada_check;
pub mod cup;
mod distance_grid;
pub mod error;
mod gjk;
pub mod hull;
pub mod mesh;
pub mod object;
pub mod patch;
pub mod primitive;
pub mod queries;
pub mod render;
pub mod shapes;
pub mod tessellate;
mod triangle;
pub mod urdf_mesh;

pub use clearance::Clearance;
pub use error::{GeometryError, Result};

pub use cup::{CupGeometry, CupPart, CupSolid, SurfacePoint};
pub use hull::ConvexHull;
pub use mesh::{MeshObject, MeshSettings};
pub use object::{GraspObject, MeshGeometry, ObjectRef};
pub use patch::{PatchPoint, contact_patches};
pub use primitive::Primitive;
pub use queries::{
    ContactReport, FingertipDistance, GraspGeometry, HandCupContact, HandleRelation,
    OpeningCoverage, OpeningSettings, QuerySettings, analyse_grasp, fingertip_distances,
    hand_cup_contacts, handle_relation, opening_coverage,
};
pub use render::{
    Camera, DepthImage, Intrinsics, PixelLabel, RenderSettings, Renderer, Scene, SurfaceHits,
    render_image,
};
pub use shapes::{HandShapes, LinkShape, LoadedMesh, PlacedShape, PosedHand, ShapeSettings};
pub use urdf_mesh::{MeshMode, PackagePath};

use prefgrasp_kinematics::{Pose, Vector};
use serde::{Deserialize, Serialize};

/// The parameters of a cup in its own (object) frame: a cylindrical body
/// standing on the xy plane, open on top, with a handle on its side. See
/// [`cup`] for the exact shape these parameters describe, and
/// [`CupGeometry::new`] to build it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cup {
    /// Outer radius of the body (m).
    pub radius: f64,
    /// Height of the body (m); the opening is at `z = height`.
    pub height: f64,
    /// Wall thickness (m); the inner radius is `radius - wall`.
    pub wall: f64,
    /// Direction of the handle in the xy plane, radians from +x.
    pub handle_azimuth: f64,
    /// Height of the handle's centre above the base (m).
    pub handle_height: f64,
    /// How far the handle sticks out from the body's surface (m).
    pub handle_reach: f64,
    /// Vertical extent of the handle (m).
    pub handle_span: f64,
    /// Radius of the handle's bar (m).
    pub handle_thickness: f64,
}

impl Default for Cup {
    /// A mug: 8 cm wide, 10 cm tall, handle on +x.
    fn default() -> Self {
        Self {
            radius: 0.04,
            height: 0.10,
            wall: 0.004,
            handle_azimuth: 0.0,
            handle_height: 0.055,
            handle_reach: 0.03,
            handle_span: 0.06,
            handle_thickness: 0.006,
        }
    }
}

impl Cup {
    /// Checks that every parameter is finite and the shape is not degenerate.
    ///
    /// # Errors
    /// [`GeometryError::InvalidCup`] naming the parameter: non-positive sizes, a
    /// wall as thick as the radius or the height, a handle outside the
    /// body's height, a handle bar thicker than half the handle's span or
    /// than its reach (the handle's shape would be degenerate).
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: String| GeometryError::InvalidCup {
            field: format!("cup.{field}"),
            reason,
        };
        for (name, v) in [
            ("radius", self.radius),
            ("height", self.height),
            ("wall", self.wall),
            ("handle_reach", self.handle_reach),
            ("handle_span", self.handle_span),
            ("handle_thickness", self.handle_thickness),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(name, format!("{v} must be finite and positive")));
            }
        }
        if !self.handle_azimuth.is_finite() {
            return Err(bad("handle_azimuth", "not finite".into()));
        }
        if self.wall >= self.radius {
            return Err(bad(
                "wall",
                format!("{} must be below the radius {}", self.wall, self.radius),
            ));
        }
        if self.wall >= self.height {
            return Err(bad(
                "wall",
                format!("{} must be below the height {}", self.wall, self.height),
            ));
        }
        if 2.0 * self.handle_thickness >= self.handle_span {
            return Err(bad(
                "handle_thickness",
                format!(
                    "twice {} must be below the handle span {}",
                    self.handle_thickness, self.handle_span
                ),
            ));
        }
        if self.handle_thickness >= self.handle_reach {
            return Err(bad(
                "handle_thickness",
                format!(
                    "{} must be below the handle reach {}",
                    self.handle_thickness, self.handle_reach
                ),
            ));
        }
        let half = 0.5 * self.handle_span;
        if !(self.handle_height - half >= 0.0 && self.handle_height + half <= self.height) {
            return Err(bad(
                "handle_height",
                "the handle must lie within the body's height".into(),
            ));
        }
        Ok(())
    }

    /// The unit direction of the handle in the object frame (horizontal).
    pub fn handle_direction(&self) -> Vector {
        Vector::new(self.handle_azimuth.cos(), self.handle_azimuth.sin(), 0.0)
    }
}

/// Checks that a pose is finite and its rotation a unit quaternion.
///
/// # Errors
/// [`GeometryError::InvalidPose`] naming `what`.
pub fn check_pose(what: &'static str, p: &Pose) -> Result<()> {
    if !p.is_finite() {
        return Err(GeometryError::InvalidPose {
            what,
            reason: "non-finite entries",
        });
    }
    if (p.rotation.length() - 1.0).abs() > 1e-6 {
        return Err(GeometryError::InvalidPose {
            what,
            reason: "rotation is not a unit quaternion",
        });
    }
    Ok(())
}

/// The most used items of this crate.
pub mod prelude {
    pub use crate::{
        Camera, Cup, CupGeometry, GraspObject, HandShapes, PosedHand, QuerySettings,
        RenderSettings, Renderer, Scene, ShapeSettings, analyse_grasp,
    };
}
