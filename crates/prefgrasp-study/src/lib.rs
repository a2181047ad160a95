#![doc = include_str!("../README.md")]

pub mod error;
pub mod trial;

pub use error::{Result, StudyError};
pub use trial::{Proposal, SourceKind, TRIAL_FORMAT_VERSION, TrialRecord, TrialSet, TrialSource};

/// The most used items of this crate.
pub mod prelude {
    pub use crate::trial::{Proposal, SourceKind, TrialRecord, TrialSet, TrialSource};
}
