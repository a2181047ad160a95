#![doc = include_str!("../README.md")]

pub mod attributes;
pub mod builtin;
pub mod description;
pub mod error;
pub mod hand;
pub mod mapping;
pub mod model;

pub use attributes::{
    ATTRIBUTE_COUNT, ATTRIBUTE_NAMES, AttributeBounds, GraspAttributes, WorkspaceBox,
};
pub use description::{FingerRole, HandDescription};
pub use error::{Error, Result};
pub use hand::{Finger, Hand, HandConfiguration};
pub use mapping::HandMapping;
pub use model::{HandModel, LimitMode, LinkPoses};
pub use parry3d_f64;
pub use parry3d_f64::math::{Pose, Rotation, Vector};
pub use urdf_rs;

/// The most used items of this crate.
pub mod prelude {
    pub use crate::attributes::{AttributeBounds, GraspAttributes, WorkspaceBox};
    pub use crate::builtin::BuiltinHand;
    pub use crate::description::{FingerRole, HandDescription};
    pub use crate::hand::{Hand, HandConfiguration};
    pub use crate::mapping::HandMapping;
    pub use crate::model::{HandModel, LimitMode};
}
