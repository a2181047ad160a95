#![doc = include_str!("../README.md")]

pub mod error;
pub mod linear;
pub mod methods;
pub mod refine;

pub use error::{Result, TransferError};
pub use linear::transfer_linear;
pub use methods::{
    Direct, EnhanceVariant, EnhancedWeights, LayerSelection, NegativeWeights, PositiveWeights,
    Transfer, TransferMethod, TransferSettings, check_same_shape, map_layers, transfer_onto,
};
pub use refine::{RefineConfig, RefineReport, TargetSplit, refine, refine_on, transfer_and_refine};

/// The most used items of this crate.
pub mod prelude {
    pub use crate::methods::{
        Direct, EnhanceVariant, EnhancedWeights, NegativeWeights, PositiveWeights, Transfer,
        TransferMethod,
    };
    pub use crate::refine::{RefineConfig, RefineReport, transfer_and_refine};
}
