//! Object geometry, hand collision shapes, contact queries and depth
//! rendering (parry3d, f64).
//!
//! The object of the paper's tasks is a cup standing at the origin of the
//! object frame, z up, its handle pointing along `handle_azimuth` (0 = +x).
//!
//! * [`Cup`] holds the parameters, [`CupGeometry`] the validated solid
//!   (exact analytic point and ray queries, see [`cup`]) and its convex
//!   decomposition for parry3d.
//! * [`HandShapes`] are a hand's collision primitives (URDF boxes,
//!   cylinders, capsules, spheres; capsules for mesh-only links, see
//!   [`shapes`]); [`PosedHand`] places them in the object frame.
//! * [`queries`]: fingertip distances, contacts and penetration depth,
//!   whether the hand covers the opening, where the handle points
//!   relative to the hand; [`analyse_grasp`] runs them all.
//! * [`render`]: depth and silhouette images by ray casting (feature O5).
//!
//! ```
//! use prefgrasp_kinematics::builtin;
//! use prefgrasp_kinematics::geometry::*;
//! use prefgrasp_kinematics::{HandConfiguration, LimitMode, Pose, Vector};
//!
//! let cup = CupGeometry::new(&Cup::default())?;
//! let hand = builtin::three_finger()?;
//! let shapes = HandShapes::new(&hand, &ShapeSettings::default())?;
//! // the palm 5 cm above the rim, facing down onto the opening
//! let base = Pose::from_parts(
//!     Vector::new(0.0, 0.0, 0.10 + 0.05 + 0.03),
//!     prefgrasp_kinematics::Rotation::from_rotation_x(std::f64::consts::PI),
//! );
//! let config = HandConfiguration { base, joints: hand.rest_configuration() };
//! let posed = PosedHand::from_configuration(&hand, &shapes, &config, LimitMode::Strict)?;
//! let g = analyse_grasp(&cup, &posed, &QuerySettings::default())?;
//! assert!(g.opening.covered);
//!
//! let mut scene = Scene::new();
//! scene.add_hand(&posed)?.add_cup(&cup);
//! let camera = Camera::look_at(Vector::new(0.4, 0.0, 0.1), Vector::new(0.0, 0.0, 0.08), Vector::Z)?;
//! let image = Renderer::new(RenderSettings::with_fov(32, 32, 0.8)?)?.render(&scene, &camera)?;
//! assert!(image.hit_count() > 0);
//! # Ok::<(), prefgrasp_kinematics::Error>(())
//! ```

pub mod cup;
pub mod primitive;
pub mod queries;
pub mod render;
pub mod shapes;

pub use cup::{CupGeometry, CupPart, CupSolid, SurfacePoint};
pub use primitive::Primitive;
pub use queries::{
    ContactReport, FingertipDistance, GraspGeometry, HandCupContact, HandleRelation,
    OpeningCoverage, OpeningSettings, QuerySettings, analyse_grasp, fingertip_distances,
    hand_cup_contacts, handle_relation, opening_coverage,
};
pub use render::{
    Camera, DepthImage, Intrinsics, PixelLabel, RenderSettings, Renderer, Scene, render_image,
};
pub use shapes::{HandShapes, LinkShape, PlacedShape, PosedHand, ShapeSettings};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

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
    /// [`Error::InvalidBounds`] naming the parameter: non-positive sizes, a
    /// wall as thick as the radius or the height, a handle outside the
    /// body's height, a handle bar thicker than half the handle's span or
    /// than its reach (the handle's shape would be degenerate).
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: String| Error::InvalidBounds {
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
    pub fn handle_direction(&self) -> crate::Vector {
        crate::Vector::new(self.handle_azimuth.cos(), self.handle_azimuth.sin(), 0.0)
    }
}
