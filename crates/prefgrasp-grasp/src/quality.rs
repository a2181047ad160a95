//! Grasp quality: force closure and the Ferrari-Canny ε metric.
//!
//! # The model
//!
//! * **Contacts** are hard point contacts with Coulomb friction `μ`
//!   ([`QualitySettings::friction`], 0.5 by default); no torsional friction
//!   (a soft-finger model is not implemented).
//! * Each **friction cone** is a pyramid of [`QualitySettings::pyramid_sides`]
//!   (8) edges `f_j = n + μ (cos θ_j t1 + sin θ_j t2)`, `θ_j = 2πj / sides`,
//!   with `n` the unit inward normal (the finger pushes into the object) and
//!   `t1, t2` a tangent basis: every edge has a unit normal component, so a
//!   grasp's total normal force is the sum of the weights of its edges
//!   (the **L1** version of the metric).
//! * Each edge gives a **wrench** `w = (f, (p - c) × f / ρ)`: `p` the contact
//!   point, `c` the torque reference point (the object's centre), `ρ` the
//!   characteristic length that makes torques commensurate with forces (the
//!   object's outer radius; for the cup [`cup_grasp_quality`] uses its body
//!   radius and the centre of its body's axis).
//! * **ε** is the radius of the largest ball centred at the origin of wrench
//!   space that lies inside the convex hull of all contact wrenches: the
//!   smallest distance from the origin to a facet of that hull. It is the
//!   smallest wrench (in the units above) that the grasp can fail to resist
//!   with unit total normal force. The nearest facet is found exactly in
//!   6-D (quickhull, this crate's own, refining the facet nearest the
//!   origin first and stopping once it is a facet of the hull, so the rest
//!   of the hull is not built; tested against brute-force facet
//!   enumeration). ε = 0 when the origin is not strictly inside the hull;
//!   the grasp is in **force closure** exactly when ε > 0.

use prefgrasp_kinematics::Vector;
use serde::{Deserialize, Serialize};

use crate::error::{GraspError, Result};
use crate::hull::{D, affine_rank, nearest_facet_offset};
use prefgrasp_geometry::CupGeometry;
use prefgrasp_geometry::ObjectRef;

/// Settings of the grasp quality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QualitySettings {
    /// Coulomb friction coefficient `μ` (finite, `>= 0`).
    pub friction: f64,
    /// Edges of each friction pyramid (3..=64).
    pub pyramid_sides: usize,
}

impl Default for QualitySettings {
    /// `μ = 0.5`, 8-sided pyramids.
    fn default() -> Self {
        Self {
            friction: 0.5,
            pyramid_sides: 8,
        }
    }
}

impl QualitySettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] naming `quality.friction` or
    /// `quality.pyramid_sides`.
    pub fn validate(&self) -> Result<()> {
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(GraspError::InvalidSetting {
                field: "quality.friction",
                reason: format!("{} must be finite and non-negative", self.friction),
            });
        }
        if !(3..=64).contains(&self.pyramid_sides) {
            return Err(GraspError::InvalidSetting {
                field: "quality.pyramid_sides",
                reason: format!("{} must be in 3..=64", self.pyramid_sides),
            });
        }
        Ok(())
    }
}

/// One point contact on the object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactPoint {
    /// The contact point (object frame).
    pub point: Vector,
    /// The object's surface normal there, unit, out of the object (toward
    /// the hand); the contact force pushes along its opposite.
    pub normal: Vector,
    /// The contact patch the point belongs to, if any: the points of one
    /// patch (a pad's line or face contact, [`prefgrasp_geometry::patch`])
    /// share one normal-force budget in the hold test
    /// ([`crate::ResistanceSettings::max_normal_force`]); a point without
    /// one has its own.
    #[serde(default)]
    pub patch: Option<u32>,
    /// The hand link that touches there (an index into
    /// [`prefgrasp_kinematics::HandModel::links`]), if known: the hold
    /// test's joint-load limits ([`crate::hold::joint_levers`]) need it; a
    /// point without one loads no joint.
    #[serde(default)]
    pub link: Option<usize>,
}

/// The quality of a grasp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspQuality {
    /// Whether the contact wrenches positively span wrench space (ε > 0).
    pub force_closure: bool,
    /// The Ferrari-Canny L1 ε (0 without force closure).
    pub epsilon: f64,
    /// The number of contacts used.
    pub contacts: usize,
    /// The dimension of the affine hull of the contact wrenches (6 for a
    /// full-dimensional set; force closure needs 6).
    pub wrench_rank: usize,
}

impl GraspQuality {
    /// The quality of a grasp without contacts.
    pub const NONE: GraspQuality = GraspQuality {
        force_closure: false,
        epsilon: 0.0,
        contacts: 0,
        wrench_rank: 0,
    };
}

/// A unit vector orthogonal to unit `n`.
fn any_orthogonal(n: Vector) -> Vector {
    let a = if n.x.abs() < 0.9 {
        Vector::X
    } else {
        Vector::Y
    };
    n.cross(a).normalize()
}

/// The primitive contact wrenches (friction pyramid edges with unit normal
/// force, torques about `centre` divided by `length`), duplicates removed.
///
/// # Errors
/// As [`grasp_quality`].
pub fn contact_wrenches(
    contacts: &[ContactPoint],
    centre: Vector,
    length: f64,
    settings: &QualitySettings,
) -> Result<Vec<[f64; 6]>> {
    settings.validate()?;
    if !centre.is_finite() {
        return Err(GraspError::NonFinitePoint {
            what: "quality torque centre",
        });
    }
    if !(length.is_finite() && length > 0.0) {
        return Err(GraspError::InvalidSetting {
            field: "quality.length",
            reason: format!("{length} must be finite and positive"),
        });
    }
    let mut out: Vec<[f64; 6]> = Vec::with_capacity(contacts.len() * settings.pyramid_sides);
    for c in contacts {
        if !c.point.is_finite() {
            return Err(GraspError::NonFinitePoint {
                what: "contact point",
            });
        }
        let len = c.normal.length();
        if !(len.is_finite() && (len - 1.0).abs() < 1e-6) {
            return Err(GraspError::NonFinitePoint {
                what: "contact normal (must be finite and unit)",
            });
        }
        let n = -c.normal / len;
        let t1 = any_orthogonal(n);
        let t2 = n.cross(t1);
        let sides = if settings.friction == 0.0 {
            1
        } else {
            settings.pyramid_sides
        };
        let arm = c.point - centre;
        for j in 0..sides {
            let th = std::f64::consts::TAU * j as f64 / sides as f64;
            let f = n + settings.friction * (th.cos() * t1 + th.sin() * t2);
            let t = arm.cross(f) / length;
            let w = [f.x, f.y, f.z, t.x, t.y, t.z];
            if !out
                .iter()
                .any(|o| o.iter().zip(&w).all(|(a, b)| (a - b).abs() < 1e-12))
            {
                out.push(w);
            }
        }
    }
    Ok(out)
}

/// Tolerance within which a wrench counts as on a hull facet, and below
/// which ε counts as zero (wrenches are of order 1).
const HULL_EPS: f64 = 1e-9;

/// Force closure and the Ferrari-Canny L1 ε of point contacts with
/// friction, torques about `centre` divided by `length` (see the module
/// docs for the model).
///
/// # Errors
/// [`GraspError::InvalidSetting`] for invalid settings or a
/// non-positive `length`; [`GraspError::NonFinitePoint`] for a
/// non-finite point or centre, or a normal that is not unit.
pub fn grasp_quality(
    contacts: &[ContactPoint],
    centre: Vector,
    length: f64,
    settings: &QualitySettings,
) -> Result<GraspQuality> {
    let w = contact_wrenches(contacts, centre, length, settings)?;
    let rank = if w.is_empty() {
        0
    } else {
        affine_rank(&w, 1e-10)
    };
    let mut q = GraspQuality {
        force_closure: false,
        epsilon: 0.0,
        contacts: contacts.len(),
        wrench_rank: rank,
    };
    if rank < D {
        return Ok(q);
    }
    let Some(eps) = nearest_facet_offset(&w, HULL_EPS) else {
        return Ok(q);
    };
    if eps > HULL_EPS {
        q.force_closure = true;
        q.epsilon = eps;
    }
    Ok(q)
}

/// [`grasp_quality`] on the cup: torques about the centre of the body's
/// axis (`z = height / 2`), divided by the body's outer radius
/// ([`object_grasp_quality`] of the cup).
///
/// # Errors
/// As [`grasp_quality`].
pub fn cup_grasp_quality(
    cup: &CupGeometry,
    contacts: &[ContactPoint],
    settings: &QualitySettings,
) -> Result<GraspQuality> {
    object_grasp_quality(cup, contacts, settings)
}

/// [`grasp_quality`] on any object, about its torque reference
/// ([`ObjectRef::torque_reference`]): for the cup the body's axis at half
/// height and the body's radius; for a mesh the solid's centroid and the
/// largest distance of a vertex from it.
///
/// # Errors
/// As [`grasp_quality`].
pub fn object_grasp_quality<'a>(
    object: impl Into<ObjectRef<'a>>,
    contacts: &[ContactPoint],
    settings: &QualitySettings,
) -> Result<GraspQuality> {
    let (centre, length) = object.into().torque_reference();
    grasp_quality(contacts, centre, length, settings)
}
