//! The error type of the transfer crate.

use prefgrasp_model::ModelError;

/// Everything that can go wrong when transferring or refining a model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TransferError {
    /// An error of the model crate (training, evaluation, shapes).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Source and target networks have different numbers of layers.
    #[error("the source network has {source_layers} weight layers, the target {target_layers}")]
    LayerCountMismatch {
        /// Layers of the source.
        source_layers: usize,
        /// Layers of the target.
        target_layers: usize,
    },
    /// One layer's shape differs between source and target.
    #[error(
        "layer {layer}: the source is {}x{}, the target {}x{} (outputs x inputs)",
        source_shape.0, source_shape.1, target_shape.0, target_shape.1
    )]
    ShapeMismatch {
        /// The layer (0 = first hidden layer).
        layer: usize,
        /// Source `(outputs, inputs)`.
        source_shape: (usize, usize),
        /// Target `(outputs, inputs)`.
        target_shape: (usize, usize),
    },
    /// A layer selection names a layer the network does not have.
    #[error("layer {layer} is selected but the network has {layers} weight layers")]
    LayerOutOfRange {
        /// The selected layer.
        layer: usize,
        /// The network's layer count.
        layers: usize,
    },
    /// A setting is invalid.
    #[error("invalid setting `{field}`: {reason}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A transfer produced non-finite weights.
    #[error("the transferred weights of layer {layer} are not finite")]
    NonFinite {
        /// The layer.
        layer: usize,
    },
}

/// The result type of the transfer crate.
pub type Result<T> = std::result::Result<T, TransferError>;
