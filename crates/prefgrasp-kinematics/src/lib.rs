#![doc = include_str!("../README.md")]

pub mod error;
pub mod model;

pub use error::{Error, Result};
pub use model::{HandModel, LimitMode};
pub use parry3d_f64;
pub use urdf_rs;

/// The most used items of this crate.
pub mod prelude {
    pub use crate::model::{HandModel, LimitMode};
}
