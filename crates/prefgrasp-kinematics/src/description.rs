//! Hand descriptions: what a URDF does not say about a hand.
//!
//! A URDF gives links and joints; grasping also needs the palm (which link,
//! where its centre is, which way it faces), the fingers (which chain ends
//! in which fingertip, which *role* each finger plays) and how one closure
//! value per finger drives its joints. That lives in a small TOML file
//! beside the URDF, in the spirit of dex-retargeting's per-hand configs:
//!
//! ```toml
//! name = "my gripper"
//!
//! [palm]
//! link = "base_link"
//! centre = [0.0, 0.0, 0.03]   # in the palm link frame, metres
//! normal = [0.0, 0.0, 1.0]    # out of the palm, toward the object
//! forward = [1.0, 0.0, 0.0]   # wrist -> fingertips (thumb -> fingers)
//!
//! [[fingers]]
//! name = "thumb"
//! roles = ["thumb"]
//! tip_link = "thumb_distal"
//! tip_offset = [0.0, 0.0, 0.035]   # fingertip point in the tip link frame
//! joints = [
//!   { joint = "thumb_proximal_joint", open = 0.0, closed = 1.1 },
//!   { joint = "thumb_medial_joint", open = 0.0, closed = 1.2 },
//! ]
//!
//! [rest]          # independent joints no closure drives (optional)
//! finger_1_spread = 0.0
//! ```
//!
//! A closure `c` in `[0, 1]` sets every listed joint to
//! `open + c * (closed - open)`: one value drives a coupled or
//! underactuated finger. Joints that follow others through `<mimic>` are not
//! listed; they follow their leader, unless the description releases them
//! (`[released_mimics]`, the second jaw of a parallel gripper). See `docs/frames.md` for the frame
//! conventions.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The role a finger plays in a grasp.
///
/// The grasp attributes carry one closure per *attribute role* (thumb,
/// index, middle: [`FingerRole::ATTRIBUTE_ROLES`]). Ring and little fingers
/// are modelled but follow the middle finger's closure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FingerRole {
    /// The opposing thumb.
    Thumb,
    /// The index finger.
    Index,
    /// The middle finger.
    Middle,
    /// The ring finger (follows the middle closure).
    Ring,
    /// The little finger (follows the middle closure).
    Little,
}

impl FingerRole {
    /// The roles that have a closure value in the grasp attributes, in
    /// attribute order.
    pub const ATTRIBUTE_ROLES: [FingerRole; 3] =
        [FingerRole::Thumb, FingerRole::Index, FingerRole::Middle];

    /// The role's position among [`FingerRole::ATTRIBUTE_ROLES`], if any.
    pub fn attribute_slot(self) -> Option<usize> {
        match self {
            FingerRole::Thumb => Some(0),
            FingerRole::Index => Some(1),
            FingerRole::Middle => Some(2),
            FingerRole::Ring | FingerRole::Little => None,
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            FingerRole::Thumb => "thumb",
            FingerRole::Index => "index",
            FingerRole::Middle => "middle",
            FingerRole::Ring => "ring",
            FingerRole::Little => "little",
        }
    }
}

/// The palm: its link and its frame in that link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PalmDescription {
    /// The link the palm is attached to.
    pub link: String,
    /// The palm centre in the palm link frame (metres).
    pub centre: [f64; 3],
    /// The palm normal in the palm link frame: out of the palm, toward the
    /// object. Normalised at load. The palm direction attribute is this
    /// vector in the object frame.
    pub normal: [f64; 3],
    /// The forward direction in the palm link frame: from the wrist toward
    /// the fingertips (for a robot hand, from the thumb toward the opposing
    /// fingers). Must not be parallel to `normal`; its part orthogonal to
    /// `normal` is used.
    pub forward: [f64; 3],
}

/// How a closure value drives one joint: `q = open + c * (closed - open)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClosureJoint {
    /// The joint's name (an independent joint of the URDF).
    pub joint: String,
    /// Its value at closure 0 (open hand).
    pub open: f64,
    /// Its value at closure 1 (closed hand).
    pub closed: f64,
}

/// One finger.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerDescription {
    /// The finger's name.
    pub name: String,
    /// The roles the finger serves (a 2-finger gripper's opposing finger
    /// serves index and middle).
    pub roles: Vec<FingerRole>,
    /// The link the fingertip is on.
    pub tip_link: String,
    /// The fingertip point in the tip link frame (metres).
    #[serde(default)]
    pub tip_offset: [f64; 3],
    /// The joints the closure drives, proximal first; they must lie on the
    /// chain from the root to `tip_link`.
    pub joints: Vec<ClosureJoint>,
}

/// The hand description file (TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandDescription {
    /// A human-readable name.
    pub name: String,
    /// The palm.
    pub palm: PalmDescription,
    /// The fingers, in a fixed order.
    pub fingers: Vec<FingerDescription>,
    /// Values of independent joints that no closure drives (others default
    /// to the model's neutral value).
    #[serde(default)]
    pub rest: BTreeMap<String, f64>,
    /// Mimic joints driven on their own, each with the followers that move
    /// with it: the second jaw of a parallel gripper, which follows the
    /// first through a gear or a linkage on the real hardware, listed here
    /// becomes an independent joint so that a finger can close it until it
    /// touches ([`crate::HandModel::with_released_mimic`]). Closing each jaw
    /// to contact is the *centring close* of a gripper on a compliant arm:
    /// for prismatic jaws symmetric about the palm it equals the coupled
    /// gripper at the mean opening with the palm moved along the closing
    /// direction by half the difference ([`crate::Hand::coupled_equivalent`],
    /// docs/frames.md).
    ///
    /// ```toml
    /// [released_mimics]
    /// panda_finger_joint2 = []
    /// right_outer_knuckle_joint = ["right_inner_knuckle_joint", "right_inner_finger_joint"]
    /// ```
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub released_mimics: BTreeMap<String, Vec<String>>,
    /// The largest force one finger presses on the object with (N): a
    /// gripper's rated grip force (the Franka hand's 70 N continuous). The
    /// hold test's force budget per contact and the simulated prismatic
    /// motors' stall force take it for this hand; absent, their defaults
    /// (10 N, a small hand's fingertip).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_force: Option<f64>,
}

impl HandDescription {
    /// Parses a description from TOML text.
    ///
    /// # Errors
    /// [`Error::DescriptionParse`] with the parser's message (line and
    /// column); consistency is checked when the description is combined
    /// with a model ([`crate::Hand::new`]).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| Error::DescriptionParse {
            message: e.to_string(),
        })
    }

    /// Reads a description from a TOML file.
    ///
    /// # Errors
    /// [`Error::Io`] and the errors of [`HandDescription::from_toml_str`].
    pub fn from_toml_file(path: impl AsRef<std::path::Path>) -> Result<Self> {
        Self::from_toml_str(&crate::error::read_text(path.as_ref())?)
    }

    /// The description as TOML text.
    ///
    /// # Errors
    /// [`Error::DescriptionParse`] if serialisation fails (it does not for
    /// finite values).
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string_pretty(self).map_err(|e| Error::DescriptionParse {
            message: e.to_string(),
        })
    }
}
