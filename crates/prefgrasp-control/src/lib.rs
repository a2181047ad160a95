#![doc = include_str!("../README.md")]

pub mod error;
pub mod gaussian;
pub mod kl;
pub mod task;

pub use error::{ControlError, Result};
