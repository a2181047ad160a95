//! The transfer methods of Sec. V: direct, TrPW, TrNW, TrEW (eq. 4).

use prefgrasp_model::PreferenceModel;
use serde::{Deserialize, Serialize};

use crate::error::{Result, TransferError};

/// Which weight layers a transfer method transforms (the others are copied).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
#[non_exhaustive]
pub enum LayerSelection {
    /// Every layer, the output layer included (default).
    #[default]
    All,
    /// The hidden layers only (the output layer is copied).
    Hidden,
    /// The listed layers (0 = first hidden layer, last = output layer).
    Only(Vec<usize>),
}

impl LayerSelection {
    /// Whether layer `l` of a network with `layers` weight layers is selected.
    pub fn contains(&self, l: usize, layers: usize) -> bool {
        match self {
            LayerSelection::All => true,
            LayerSelection::Hidden => l + 1 < layers,
            LayerSelection::Only(v) => v.contains(&l),
        }
    }

    fn check(&self, layers: usize) -> Result<()> {
        if let LayerSelection::Only(v) = self
            && let Some(&layer) = v.iter().find(|&&l| l >= layers)
        {
            return Err(TransferError::LayerOutOfRange { layer, layers });
        }
        Ok(())
    }
}

/// What a transfer method applies to.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct TransferSettings {
    /// The layers transformed.
    pub layers: LayerSelection,
    /// Whether biases are transformed too (default false: the paper speaks of
    /// the weights that store the knowledge; biases are copied).
    pub biases: bool,
}

impl TransferSettings {
    /// Sets [`TransferSettings::layers`].
    pub fn layers(mut self, layers: LayerSelection) -> Self {
        self.layers = layers;
        self
    }
    /// Sets [`TransferSettings::biases`].
    pub fn biases(mut self, on: bool) -> Self {
        self.biases = on;
        self
    }
}

/// Maps a model learned on a source hand to the starting model of a target
/// hand. Implement it for your own transfer method.
pub trait Transfer {
    /// A short name for reports (`"TrEW"`).
    fn name(&self) -> String;

    /// The starting model for the target hand.
    ///
    /// # Errors
    /// Implementation-specific; the built-in methods fail only on an invalid
    /// setting or non-finite result.
    fn transfer(&self, source: &PreferenceModel) -> Result<PreferenceModel>;
}

/// Applies `f` to the values of every selected layer of a copy of `source`:
/// the weights of the layer (row-major, `outputs x inputs`) and, if
/// `settings.biases`, separately its biases. The building block of the
/// built-in methods, and of user methods that work layer by layer.
///
/// # Errors
/// [`TransferError::LayerOutOfRange`] for a bad selection,
/// [`TransferError::NonFinite`] if `f` produced NaN or infinity.
pub fn map_layers(
    source: &PreferenceModel,
    settings: &TransferSettings,
    f: impl Fn(&mut [f64]),
) -> Result<PreferenceModel> {
    let mut model = source.clone();
    let layers = model.network().layer_count();
    settings.layers.check(layers)?;
    let mut buf = Vec::new();
    for l in 0..layers {
        if !settings.layers.contains(l, layers) {
            continue;
        }
        let Some(layer) = model.network_mut().layer_mut(l) else {
            return Err(TransferError::LayerOutOfRange { layer: l, layers });
        };
        let mut w = layer.weights;
        let (rows, cols) = (w.nrows(), w.ncols());
        buf.clear();
        for r in 0..rows {
            for c in 0..cols {
                buf.push(w[(r, c)]);
            }
        }
        f(&mut buf);
        if buf.iter().any(|v| !v.is_finite()) {
            return Err(TransferError::NonFinite { layer: l });
        }
        for r in 0..rows {
            for c in 0..cols {
                w[(r, c)] = buf[r * cols + c];
            }
        }
        if settings.biases {
            f(layer.bias);
            if layer.bias.iter().any(|v| !v.is_finite()) {
                return Err(TransferError::NonFinite { layer: l });
            }
        }
    }
    Ok(model)
}

/// Direct transfer: the source model, unchanged (Table II, row 2).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Direct;

impl Transfer for Direct {
    fn name(&self) -> String {
        "Direct".into()
    }
    fn transfer(&self, source: &PreferenceModel) -> Result<PreferenceModel> {
        Ok(source.clone())
    }
}

/// Positive weights transfer (TrPW, Sec. V.1): the positive rectifier
/// `max(theta, 0)` on the weights, so only knowledge that raises a
/// strategy's score is carried over.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PositiveWeights {
    /// What the rectifier applies to.
    pub settings: TransferSettings,
}

impl Transfer for PositiveWeights {
    fn name(&self) -> String {
        "TrPW".into()
    }
    fn transfer(&self, source: &PreferenceModel) -> Result<PreferenceModel> {
        map_layers(source, &self.settings, |v| {
            v.iter_mut().for_each(|x| *x = x.max(0.0))
        })
    }
}

/// Negative weights transfer (TrNW, Sec. V.1): the negative rectifier
/// `min(theta, 0)` on the weights.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NegativeWeights {
    /// What the rectifier applies to.
    pub settings: TransferSettings,
}

impl Transfer for NegativeWeights {
    fn name(&self) -> String {
        "TrNW".into()
    }
    fn transfer(&self, source: &PreferenceModel) -> Result<PreferenceModel> {
        map_layers(source, &self.settings, |v| {
            v.iter_mut().for_each(|x| *x = x.min(0.0))
        })
    }
}

/// Which reading of eq. 4 TrEW uses (DESIGN.md decision 7).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum EnhanceVariant {
    /// Eq. 4 as printed: `theta' = (1 - alpha) theta - alpha mean(theta_layer)`.
    #[default]
    AsPrinted,
    /// The text's description, "proportionally enhanced according to their
    /// distance to the average": `theta' = theta + alpha (theta - mean)`.
    DistanceToMean,
}

/// Enhanced weights transfer (TrEW, Sec. V.2, eq. 4), per layer, with gain
/// `alpha`; the mean is over all weights of the layer (`1/L sum theta_l`).
#[derive(Debug, Clone, PartialEq)]
pub struct EnhancedWeights {
    /// The gain `alpha` (the paper gives no value; default 0.1).
    pub alpha: f64,
    /// The reading of eq. 4.
    pub variant: EnhanceVariant,
    /// What the enhancement applies to.
    pub settings: TransferSettings,
}

impl Default for EnhancedWeights {
    fn default() -> Self {
        Self {
            alpha: 0.1,
            variant: EnhanceVariant::AsPrinted,
            settings: TransferSettings::default(),
        }
    }
}

impl EnhancedWeights {
    /// TrEW with gain `alpha` and the as-printed reading.
    pub fn new(alpha: f64) -> Self {
        Self {
            alpha,
            ..Self::default()
        }
    }
    /// Sets [`EnhancedWeights::variant`].
    pub fn variant(mut self, variant: EnhanceVariant) -> Self {
        self.variant = variant;
        self
    }
    /// Sets [`EnhancedWeights::settings`].
    pub fn settings(mut self, settings: TransferSettings) -> Self {
        self.settings = settings;
        self
    }

    /// Eq. 4 (or its variant) on one layer's values.
    pub fn enhance(&self, values: &mut [f64]) {
        if values.is_empty() {
            return;
        }
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let a = self.alpha;
        for v in values.iter_mut() {
            *v = match self.variant {
                EnhanceVariant::AsPrinted => (1.0 - a) * *v - a * mean,
                EnhanceVariant::DistanceToMean => *v + a * (*v - mean),
            };
        }
    }
}

impl Transfer for EnhancedWeights {
    fn name(&self) -> String {
        match self.variant {
            EnhanceVariant::AsPrinted => "TrEW".into(),
            EnhanceVariant::DistanceToMean => "TrEW-distance".into(),
        }
    }
    fn transfer(&self, source: &PreferenceModel) -> Result<PreferenceModel> {
        if !self.alpha.is_finite() {
            return Err(TransferError::InvalidConfig {
                field: "alpha",
                reason: format!("{} is not finite", self.alpha),
            });
        }
        map_layers(source, &self.settings, |v| self.enhance(v))
    }
}

/// The built-in methods as one serialisable value (for experiment configs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum TransferMethod {
    /// [`Direct`].
    Direct,
    /// [`PositiveWeights`] on every layer's weights.
    PositiveWeights,
    /// [`NegativeWeights`] on every layer's weights.
    NegativeWeights,
    /// [`EnhancedWeights`] with this gain and reading.
    EnhancedWeights {
        /// The gain.
        alpha: f64,
        /// The reading of eq. 4.
        variant: EnhanceVariant,
    },
}

impl TransferMethod {
    /// The paper's four methods (TrEW as printed, alpha 0.1).
    pub fn paper() -> [TransferMethod; 4] {
        [
            TransferMethod::Direct,
            TransferMethod::PositiveWeights,
            TransferMethod::NegativeWeights,
            TransferMethod::EnhancedWeights {
                alpha: 0.1,
                variant: EnhanceVariant::AsPrinted,
            },
        ]
    }

    fn as_transfer(&self) -> Box<dyn Transfer> {
        match self {
            TransferMethod::Direct => Box::new(Direct),
            TransferMethod::PositiveWeights => Box::new(PositiveWeights::default()),
            TransferMethod::NegativeWeights => Box::new(NegativeWeights::default()),
            TransferMethod::EnhancedWeights { alpha, variant } => {
                Box::new(EnhancedWeights::new(*alpha).variant(*variant))
            }
        }
    }
}

impl Transfer for TransferMethod {
    fn name(&self) -> String {
        self.as_transfer().name()
    }
    fn transfer(&self, source: &PreferenceModel) -> Result<PreferenceModel> {
        self.as_transfer().transfer(source)
    }
}

/// Transfers `source` with `method` onto a target model of the same shape:
/// the result has the transferred weights and the *target's* normaliser (the
/// target hand's feature scales). Use it when the target model was built
/// separately (e.g. with a normaliser fitted on the target hand's data).
///
/// # Errors
/// [`TransferError::LayerCountMismatch`], [`TransferError::ShapeMismatch`]
/// naming the first layer whose shape differs, and the method's errors.
pub fn transfer_onto(
    method: &dyn Transfer,
    source: &PreferenceModel,
    target: &PreferenceModel,
) -> Result<PreferenceModel> {
    check_same_shape(source, target)?;
    let moved = method.transfer(source)?;
    check_same_shape(&moved, target)?;
    let normaliser = target.normaliser().cloned();
    Ok(moved.with_normaliser(normaliser)?)
}

/// Checks that two models have the same layer shapes.
///
/// # Errors
/// [`TransferError::LayerCountMismatch`] or [`TransferError::ShapeMismatch`]
/// naming the layer.
pub fn check_same_shape(source: &PreferenceModel, target: &PreferenceModel) -> Result<()> {
    let (a, b) = (
        source.network().architecture(),
        target.network().architecture(),
    );
    if a.layer_count() != b.layer_count() {
        return Err(TransferError::LayerCountMismatch {
            source_layers: a.layer_count(),
            target_layers: b.layer_count(),
        });
    }
    for l in 0..a.layer_count() {
        let (sa, sb) = (a.layer_shape(l), b.layer_shape(l));
        if sa != sb {
            return Err(TransferError::ShapeMismatch {
                layer: l,
                source_shape: sa.unwrap_or((0, 0)),
                target_shape: sb.unwrap_or((0, 0)),
            });
        }
    }
    Ok(())
}
