//! Finger and joint mappings between two hands of different structure
//! (Table I: "joint mapping is needed for discrepant structures", "finger
//! mapping is needed").
//!
//! The mapping goes through the finger *roles* (thumb, index, middle) that
//! both hands' descriptions declare, so it exists for any pair of hands,
//! whatever their finger counts:
//!
//! * **Finger mapping**: for each attribute role, the fingers of each hand
//!   that serve it. A 2-finger gripper's opposing finger serves index and
//!   middle, so it is compared with both human fingers.
//! * **Joint mapping**: for each role, the closure-driven joints of the first
//!   finger serving it in each hand are paired proximal to distal (the k-th
//!   driven joint of one with the k-th of the other), as far as the shorter
//!   finger goes. Joints no closure drives (spread, abduction) are not
//!   paired: they have no counterpart in general.

use serde::{Deserialize, Serialize};

use crate::description::FingerRole;
use crate::error::{Error, Result};
use crate::hand::Hand;

/// The fingers serving one role in each hand.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RoleFingers {
    /// The role.
    pub role: FingerRole,
    /// Finger indices in the source hand.
    pub source: Vec<usize>,
    /// Finger indices in the target hand.
    pub target: Vec<usize>,
}

/// A pair of corresponding joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct JointPair {
    /// The role whose fingers the joints belong to.
    pub role: FingerRole,
    /// Configuration index in the source hand.
    pub source_dof: usize,
    /// Configuration index in the target hand.
    pub target_dof: usize,
}

/// The finger and joint mapping from a source hand (usually the human's) to
/// a target hand.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct HandMapping {
    /// One entry per attribute role, in attribute order.
    pub fingers: Vec<RoleFingers>,
    /// Corresponding joints.
    pub joints: Vec<JointPair>,
}

impl HandMapping {
    /// The mapping between two hands, built from their finger roles.
    ///
    /// Every [`Hand`] serves each attribute role with at least one finger
    /// ([`Hand::new`] checks it), so the mapping always exists.
    pub fn between(source: &Hand, target: &Hand) -> Self {
        let serving = |h: &Hand, role| -> Vec<usize> {
            (0..h.fingers.len())
                .filter(|&i| h.fingers[i].serves(role))
                .collect()
        };
        let mut fingers = Vec::new();
        let mut joints = Vec::new();
        for role in FingerRole::ATTRIBUTE_ROLES {
            let s = serving(source, role);
            let t = serving(target, role);
            if let (Some(&fs), Some(&ft)) = (s.first(), t.first()) {
                for (a, b) in source.fingers[fs]
                    .joints
                    .iter()
                    .zip(&target.fingers[ft].joints)
                {
                    joints.push(JointPair {
                        role,
                        source_dof: a.dof,
                        target_dof: b.dof,
                    });
                }
            }
            fingers.push(RoleFingers {
                role,
                source: s,
                target: t,
            });
        }
        Self { fingers, joints }
    }

    /// The joint pairs' values: `(source value, target value)` for source
    /// configuration `qs` and target configuration `qt`. Values are taken
    /// as *closure-normalised*: each joint's value is mapped to its closure
    /// coordinate `(q - open) / (closed - open)` when `normalised` is true,
    /// so hands with different joint ranges compare on one scale.
    ///
    /// # Errors
    /// [`Error::ConfigurationLength`] if a configuration does not fit its
    /// hand.
    pub fn joint_values(
        &self,
        source: &Hand,
        qs: &[f64],
        target: &Hand,
        qt: &[f64],
        normalised: bool,
    ) -> Result<Vec<(f64, f64)>> {
        for (h, q) in [(source, qs), (target, qt)] {
            if q.len() != h.model.dof() {
                return Err(Error::ConfigurationLength {
                    expected: h.model.dof(),
                    got: q.len(),
                });
            }
        }
        let lookup = |h: &Hand, dof: usize| {
            h.fingers
                .iter()
                .flat_map(|f| f.joints.iter())
                .find(|j| j.dof == dof)
                .copied()
        };
        Ok(self
            .joints
            .iter()
            .map(|p| {
                let (vs, vt) = (qs[p.source_dof], qt[p.target_dof]);
                if !normalised {
                    return (vs, vt);
                }
                let n = |h: &Hand, dof, v: f64| match lookup(h, dof) {
                    Some(j) => (v - j.open) / (j.closed - j.open),
                    None => v,
                };
                (n(source, p.source_dof, vs), n(target, p.target_dof, vt))
            })
            .collect())
    }
}
