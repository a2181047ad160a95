//! Grasp attributes (paper, appendix; DESIGN.md decision 1).
//!
//! One vector describes a grasp of any hand, human or robot, in one index
//! space, so that the mimic constraint `R_a = H_a` (eq. 10) and the
//! per-attribute KL weights (eq. 12) are meaningful across hands:
//!
//! | index | name | meaning |
//! |---|---|---|
//! | 0-2 | `palm_direction_{x,y,z}` | unit palm normal, object frame |
//! | 3-5 | `palm_centre_{x,y,z}` | palm centre, object frame (m) |
//! | 6 | `closure_thumb` | closure of the thumb role, 0 open .. 1 closed |
//! | 7 | `closure_index` | closure of the index role |
//! | 8 | `closure_middle` | closure of the middle role |

use std::ops::Range;

use parry3d_f64::math::Vector;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Number of grasp attributes.
pub const ATTRIBUTE_COUNT: usize = 9;
/// Indices of the palm direction.
pub const PALM_DIRECTION: Range<usize> = 0..3;
/// Indices of the palm centre.
pub const PALM_CENTRE: Range<usize> = 3..6;
/// Indices of the closures (thumb, index, middle).
pub const CLOSURES: Range<usize> = 6..9;
/// Index of the thumb closure.
pub const CLOSURE_THUMB: usize = 6;
/// Index of the index-finger closure.
pub const CLOSURE_INDEX: usize = 7;
/// Index of the middle-finger closure.
pub const CLOSURE_MIDDLE: usize = 8;
/// The attributes' names, in index order.
pub const ATTRIBUTE_NAMES: [&str; ATTRIBUTE_COUNT] = [
    "palm_direction_x",
    "palm_direction_y",
    "palm_direction_z",
    "palm_centre_x",
    "palm_centre_y",
    "palm_centre_z",
    "closure_thumb",
    "closure_index",
    "closure_middle",
];

/// Tolerance on `|palm direction| = 1` accepted by [`GraspAttributes::new`].
pub const UNIT_TOLERANCE: f64 = 1e-9;

/// The grasp attribute vector of one hand configuration.
///
/// Invariant: every value is finite and the palm direction has unit length
/// (to [`UNIT_TOLERANCE`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "[f64; ATTRIBUTE_COUNT]", into = "[f64; ATTRIBUTE_COUNT]")]
pub struct GraspAttributes {
    values: [f64; ATTRIBUTE_COUNT],
}

impl GraspAttributes {
    /// Builds attributes from their parts.
    ///
    /// # Errors
    /// [`Error::InvalidAttribute`] if a value is not finite or the palm
    /// direction is not of unit length.
    pub fn new(palm_direction: Vector, palm_centre: Vector, closures: [f64; 3]) -> Result<Self> {
        let mut values = [0.0; ATTRIBUTE_COUNT];
        values[PALM_DIRECTION].copy_from_slice(&palm_direction.to_array());
        values[PALM_CENTRE].copy_from_slice(&palm_centre.to_array());
        values[CLOSURES].copy_from_slice(&closures);
        Self::from_array(values)
    }

    /// Builds attributes from the raw vector, which must satisfy the
    /// invariant.
    ///
    /// # Errors
    /// As [`GraspAttributes::new`].
    pub fn from_array(values: [f64; ATTRIBUTE_COUNT]) -> Result<Self> {
        for (i, v) in values.iter().enumerate() {
            if !v.is_finite() {
                return Err(Error::InvalidAttribute {
                    attribute: ATTRIBUTE_NAMES[i],
                    reason: format!("{v} is not finite"),
                });
            }
        }
        let n = Vector::from_slice(&values[PALM_DIRECTION]).length();
        if (n - 1.0).abs() > UNIT_TOLERANCE {
            return Err(Error::InvalidAttribute {
                attribute: "palm_direction",
                reason: format!("length {n} is not 1"),
            });
        }
        Ok(Self { values })
    }

    /// Builds attributes from a raw vector, normalising the palm direction
    /// (for optimisers whose iterates drift off the unit sphere).
    ///
    /// # Errors
    /// [`Error::InvalidAttribute`] if a value is not finite or the palm
    /// direction is (nearly) zero.
    pub fn from_array_normalised(mut values: [f64; ATTRIBUTE_COUNT]) -> Result<Self> {
        let n = Vector::from_slice(&values[PALM_DIRECTION]).length();
        if !(n.is_finite() && n > 1e-12) {
            return Err(Error::InvalidAttribute {
                attribute: "palm_direction",
                reason: format!("length {n} cannot be normalised"),
            });
        }
        for v in &mut values[PALM_DIRECTION] {
            *v /= n;
        }
        Self::from_array(values)
    }

    /// Builds attributes from a slice of [`ATTRIBUTE_COUNT`] values.
    ///
    /// # Errors
    /// [`Error::InvalidAttribute`] for a wrong length, and as
    /// [`GraspAttributes::from_array`].
    pub fn from_slice(values: &[f64]) -> Result<Self> {
        let arr: [f64; ATTRIBUTE_COUNT] =
            values.try_into().map_err(|_| Error::InvalidAttribute {
                attribute: "attributes",
                reason: format!("expected {ATTRIBUTE_COUNT} values, got {}", values.len()),
            })?;
        Self::from_array(arr)
    }

    /// The raw vector.
    pub fn as_array(&self) -> &[f64; ATTRIBUTE_COUNT] {
        &self.values
    }

    /// The raw vector as a slice.
    pub fn as_slice(&self) -> &[f64] {
        &self.values
    }

    /// The unit palm direction (object frame).
    pub fn palm_direction(&self) -> Vector {
        Vector::from_slice(&self.values[PALM_DIRECTION])
    }

    /// The palm centre (object frame, metres).
    pub fn palm_centre(&self) -> Vector {
        Vector::from_slice(&self.values[PALM_CENTRE])
    }

    /// The closures of the thumb, index and middle roles.
    pub fn closures(&self) -> [f64; 3] {
        [
            self.values[CLOSURE_THUMB],
            self.values[CLOSURE_INDEX],
            self.values[CLOSURE_MIDDLE],
        ]
    }

    /// The value of attribute `i`; `None` past [`ATTRIBUTE_COUNT`].
    pub fn get(&self, i: usize) -> Option<f64> {
        self.values.get(i).copied()
    }
}

impl TryFrom<[f64; ATTRIBUTE_COUNT]> for GraspAttributes {
    type Error = Error;
    fn try_from(values: [f64; ATTRIBUTE_COUNT]) -> Result<Self> {
        Self::from_array(values)
    }
}

impl From<GraspAttributes> for [f64; ATTRIBUTE_COUNT] {
    fn from(a: GraspAttributes) -> Self {
        a.values
    }
}

/// An axis-aligned box (object frame, metres) the palm centre must stay in:
/// the reach of the arm carrying the hand.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WorkspaceBox {
    /// Lower corner.
    pub min: [f64; 3],
    /// Upper corner.
    pub max: [f64; 3],
}

impl Default for WorkspaceBox {
    /// A box around a cup standing on a table at the object-frame origin:
    /// 0.25 m to each side, from 2 cm above the table (a palm centre lower
    /// than that would put the hand through the table) to 0.35 m above it.
    fn default() -> Self {
        Self {
            min: [-0.25, -0.25, 0.02],
            max: [0.25, 0.25, 0.35],
        }
    }
}

impl WorkspaceBox {
    /// Checks that the box is finite and not inverted.
    ///
    /// # Errors
    /// [`Error::InvalidBounds`] naming the axis.
    pub fn validate(&self) -> Result<()> {
        for (axis, (lo, hi)) in ["x", "y", "z"].iter().zip(self.min.iter().zip(&self.max)) {
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(Error::InvalidBounds {
                    field: format!("workspace.{axis}"),
                    reason: format!("[{lo}, {hi}] is not finite"),
                });
            }
            if lo > hi {
                return Err(Error::InvalidBounds {
                    field: format!("workspace.{axis}"),
                    reason: format!("lower {lo} is above upper {hi}"),
                });
            }
        }
        Ok(())
    }
}

/// Lower and upper bounds `L_a`, `U_a` on every attribute (eq. 9, 11, 14).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AttributeBounds {
    /// `L_a`.
    pub lower: [f64; ATTRIBUTE_COUNT],
    /// `U_a`.
    pub upper: [f64; ATTRIBUTE_COUNT],
}

impl AttributeBounds {
    /// Whether every attribute lies within the bounds (with slack `tol`).
    pub fn contains(&self, a: &GraspAttributes, tol: f64) -> bool {
        a.as_slice()
            .iter()
            .zip(self.lower.iter().zip(&self.upper))
            .all(|(v, (lo, hi))| *v >= lo - tol && *v <= hi + tol)
    }

    /// The largest amount by which an attribute leaves the bounds (0 inside).
    pub fn violation(&self, values: &[f64]) -> f64 {
        values
            .iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(v, (lo, hi))| (lo - v).max(v - hi).max(0.0))
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_match_index_constants() {
        assert_eq!(ATTRIBUTE_NAMES[CLOSURE_THUMB], "closure_thumb");
        assert_eq!(ATTRIBUTE_NAMES[CLOSURE_INDEX], "closure_index");
        assert_eq!(ATTRIBUTE_NAMES[CLOSURE_MIDDLE], "closure_middle");
        assert_eq!(ATTRIBUTE_NAMES[PALM_CENTRE.start], "palm_centre_x");
    }

    #[test]
    fn non_unit_direction_is_rejected_and_normalised_on_request() {
        let err =
            GraspAttributes::new(Vector::new(0.0, 0.0, 2.0), Vector::ZERO, [0.0; 3]).unwrap_err();
        assert!(err.to_string().contains("palm_direction"), "{err}");
        let a =
            GraspAttributes::from_array_normalised([0.0, 0.0, 2.0, 0.1, 0.2, 0.3, 0.5, 0.5, 0.5])
                .unwrap();
        assert!((a.palm_direction().z - 1.0).abs() < 1e-15);
        assert!(GraspAttributes::from_array_normalised([0.0; 9]).is_err());
    }

    #[test]
    fn nan_is_rejected_naming_the_attribute() {
        let mut v = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.5];
        v[CLOSURE_INDEX] = f64::NAN;
        let err = GraspAttributes::from_array(v).unwrap_err();
        assert!(err.to_string().contains("closure_index"), "{err}");
        assert!(GraspAttributes::from_slice(&[1.0; 4]).is_err());
    }

    #[test]
    fn serde_round_trip_checks_the_invariant() {
        let a = GraspAttributes::new(
            Vector::new(0.0, 1.0, 0.0),
            Vector::new(0.1, 0.0, 0.05),
            [0.2, 0.4, 0.6],
        )
        .unwrap();
        let json = serde_json::to_string(&a).unwrap();
        let b: GraspAttributes = serde_json::from_str(&json).unwrap();
        assert_eq!(a, b);
        assert!(serde_json::from_str::<GraspAttributes>("[0,0,3,0,0,0,0,0,0]").is_err());
    }

    #[test]
    fn workspace_and_bounds() {
        assert!(WorkspaceBox::default().validate().is_ok());
        let bad = WorkspaceBox {
            min: [0.0, 1.0, 0.0],
            max: [1.0, 0.0, 1.0],
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("workspace.y")
        );
        let b = AttributeBounds {
            lower: [0.0; 9],
            upper: [1.0; 9],
        };
        assert_eq!(
            b.violation(&[0.5, -0.25, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
            0.5
        );
    }
}
