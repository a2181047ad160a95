//! # prefgrasp
//!
//! Preference-aware assistance for teleoperated robot hands whose shape is
//! not a human hand's. Several assistance strategies each propose a grasp
//! for the operator's command; a small neural preference model, trained on
//! operators' rankings with stagewise model updating, predicts which
//! proposal the operator would prefer; the knowledge learned on one hand is
//! transferred to another.
//!
//! This facade re-exports the workspace's crates under short names:
//!
//! | module | crate | owns |
//! |---|---|---|
//! | [`kinematics`] | `prefgrasp-kinematics` | URDF hands, forward kinematics, grasp attributes, mappings |
//! | [`control`] | `prefgrasp-control` | task models, KL divergences, strategies, solver |
//! | [`features`] | `prefgrasp-features` | the preference features O1-O5 |
//! | [`model`] | `prefgrasp-model` | preference network, SMU training, metrics |
//! | [`transfer`] | `prefgrasp-transfer` | knowledge transfer between hands |
//! | [`study`] | `prefgrasp-study` | simulated study, experiments, reports |
//!
//! ```
//! use prefgrasp::kinematics::{builtin, GraspAttributes};
//!
//! let hand = builtin::three_finger()?;
//! let q = hand.model.mid_configuration();
//! let attrs = hand.attributes(&q)?;
//! assert!((attrs.palm_direction().length() - 1.0).abs() < 1e-12);
//! # Ok::<(), prefgrasp::kinematics::Error>(())
//! ```

pub use prefgrasp_control as control;
pub use prefgrasp_features as features;
pub use prefgrasp_kinematics as kinematics;
pub use prefgrasp_model as model;
pub use prefgrasp_study as study;
pub use prefgrasp_transfer as transfer;

/// The most used items of every crate, in one import.
pub mod prelude {
    pub use prefgrasp_kinematics::prelude::*;
}
