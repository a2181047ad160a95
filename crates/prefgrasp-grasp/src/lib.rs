#![doc = include_str!("../README.md")]

pub mod error;
pub mod execute;
mod hull;
mod placement;
pub mod quality;
pub mod settle;

pub use error::{GraspError, Result};
pub use execute::{ExecutedGrasp, GraspApproach, GraspExecution, GraspSettings, execute_grasp};

pub use quality::{
    ContactPoint, GraspQuality, QualitySettings, contact_wrenches, cup_grasp_quality,
    grasp_quality, object_grasp_quality,
};
pub use settle::{
    Approach, FingerContact, FingerSettle, SettleMemory, SettleReport, SettleSettings,
    SettledGrasp, settle, settle_remembering, settle_warm,
};

/// The most used items of this crate.
pub mod prelude {
    pub use crate::{
        GraspQuality, QualitySettings, SettleReport, SettleSettings, cup_grasp_quality, settle,
    };
}
