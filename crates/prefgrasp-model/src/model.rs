//! The preference model (Sec. III, IV) and its versioned model file.

use std::path::Path;

use faer::Mat;
use serde::{Deserialize, Serialize};

use crate::dataset::RankingDataset;
use crate::error::{ModelError, Result};
use crate::metrics::{Metrics, MetricsAccumulator, predicted_ranks};
use crate::network::{Architecture, Network, Workspace};
use crate::normaliser::Normaliser;

/// Hidden layer widths used when none are given: one layer of 10 sigmoid
/// neurons (the paper does not give its size; 10 is the usual default of a
/// small feed-forward net and learns the 3 x 5 problem well).
pub const DEFAULT_HIDDEN: &[usize] = &[10];

/// A preference model for `K` strategies of `M` features: a [`Network`] with
/// `K * M` inputs and `K` outputs, and optionally the [`Normaliser`] it
/// applies to its inputs.
///
/// The output for strategy `k` estimates its rank (lower = more preferred);
/// the predicted rank is the argsort of the outputs (eq. 1).
#[derive(Clone, Debug, PartialEq)]
pub struct PreferenceModel {
    strategies: usize,
    features: usize,
    network: Network,
    normaliser: Option<Normaliser>,
}

/// The prediction of a model for one command.
#[derive(Clone, Debug, PartialEq)]
pub struct Ranking {
    /// Raw outputs, one per strategy (estimates of the rank).
    pub outputs: Vec<f64>,
    /// Predicted rank of each strategy (1 = most preferred), a permutation.
    pub ranks: Vec<u32>,
}

impl Ranking {
    /// Strategy indices from most to least preferred (`ranks` is a
    /// permutation when it comes from the model; entries out of `1..=K` are
    /// ignored).
    pub fn order(&self) -> Vec<usize> {
        let mut order = vec![0; self.ranks.len()];
        for (k, &r) in self.ranks.iter().enumerate() {
            if let Some(slot) = (r as usize).checked_sub(1).and_then(|i| order.get_mut(i)) {
                *slot = k;
            }
        }
        order
    }

    /// Index of the most preferred strategy.
    pub fn most_preferred(&self) -> usize {
        self.ranks.iter().position(|&r| r == 1).unwrap_or(0)
    }

    /// Index of the least preferred strategy.
    pub fn least_preferred(&self) -> usize {
        let k = self.ranks.len() as u32;
        self.ranks.iter().position(|&r| r == k).unwrap_or(0)
    }
}

impl PreferenceModel {
    /// A freshly initialised model (seeded) with the given hidden widths.
    ///
    /// # Errors
    /// [`ModelError::BadShape`] if `K < 2` or `M < 1`,
    /// [`ModelError::InvalidConfig`] for a zero hidden width.
    pub fn new(strategies: usize, features: usize, hidden: &[usize], seed: u64) -> Result<Self> {
        check_shape(strategies, features)?;
        let arch = Architecture::new(strategies * features, hidden.to_vec(), strategies)?;
        Ok(Self {
            strategies,
            features,
            network: Network::new(arch, seed)?,
            normaliser: None,
        })
    }

    /// A model from an existing network (e.g. a transferred one).
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`] if the network does not have `K * M`
    /// inputs and `K` outputs or the normaliser does not fit.
    pub fn from_network(
        strategies: usize,
        features: usize,
        network: Network,
        normaliser: Option<Normaliser>,
    ) -> Result<Self> {
        check_shape(strategies, features)?;
        let a = network.architecture();
        if a.inputs != strategies * features {
            return Err(ModelError::ShapeMismatch {
                what: "network inputs (K x M)",
                expected: strategies * features,
                found: a.inputs,
            });
        }
        if a.outputs != strategies {
            return Err(ModelError::ShapeMismatch {
                what: "network outputs (K)",
                expected: strategies,
                found: a.outputs,
            });
        }
        Self {
            strategies,
            features,
            network,
            normaliser: None,
        }
        .with_normaliser(normaliser)
    }

    /// Sets (or clears) the input normaliser.
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`] if it has neither `M` nor `K * M`
    /// parameters.
    pub fn with_normaliser(mut self, normaliser: Option<Normaliser>) -> Result<Self> {
        if let Some(n) = &normaliser
            && !n.fits(self.strategies, self.features)
        {
            return Err(ModelError::ShapeMismatch {
                what: "normaliser parameters (M or K x M)",
                expected: self.features,
                found: n.len(),
            });
        }
        self.normaliser = normaliser;
        Ok(self)
    }

    /// `K`.
    pub fn strategies(&self) -> usize {
        self.strategies
    }

    /// `M`.
    pub fn features(&self) -> usize {
        self.features
    }

    /// The network.
    pub fn network(&self) -> &Network {
        &self.network
    }

    /// The network, mutable (its shape cannot change through this).
    pub fn network_mut(&mut self) -> &mut Network {
        &mut self.network
    }

    /// The input normaliser, if any.
    pub fn normaliser(&self) -> Option<&Normaliser> {
        self.normaliser.as_ref()
    }

    /// The raw outputs for one command's flattened `K x M` features.
    ///
    /// # Errors
    /// [`ModelError::FeatureCount`] / [`ModelError::NonFiniteFeature`]
    /// (reported as example 0).
    pub fn outputs(&self, features: &[f64]) -> Result<Vec<f64>> {
        let d = self.strategies * self.features;
        if features.len() != d {
            return Err(ModelError::FeatureCount {
                example: 0,
                expected: d,
                found: features.len(),
            });
        }
        if let Some(index) = features.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::NonFiniteFeature {
                example: 0,
                index,
                value: features[index],
            });
        }
        let mut out = vec![0.0; self.strategies];
        match &self.normaliser {
            Some(n) => {
                let mut x = features.to_vec();
                n.apply(&mut x);
                self.network.forward_one(&x, &mut out)?;
            }
            None => self.network.forward_one(features, &mut out)?,
        }
        Ok(out)
    }

    /// Outputs and predicted rank for one command (reranking, eq. 1).
    ///
    /// # Errors
    /// As [`PreferenceModel::outputs`].
    pub fn rank(&self, features: &[f64]) -> Result<Ranking> {
        let outputs = self.outputs(features)?;
        let ranks = predicted_ranks(&outputs);
        Ok(Ranking { outputs, ranks })
    }

    /// Raw outputs for every example of `data`, `n x K` (batched forward pass).
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`] if `data` has another `K` or `M`.
    pub fn outputs_batch(&self, data: &RankingDataset) -> Result<Mat<f64>> {
        self.check_data(data)?;
        let x = input_matrix(data, None, self.normaliser.as_ref());
        self.network.forward_batch(x.as_ref())
    }

    /// All rank metrics of this model on `data`.
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`], or [`ModelError::EmptySet`] if `data`
    /// is empty.
    pub fn evaluate(&self, data: &RankingDataset) -> Result<Metrics> {
        self.check_data(data)?;
        if data.is_empty() {
            return Err(ModelError::EmptySet { part: "evaluation" });
        }
        let batch = Batch::new(data, None, self.normaliser.as_ref());
        let mut ws = Workspace::new(self.network.architecture(), batch.n);
        Ok(batch.evaluate(&self.network, &mut ws))
    }

    /// The same model with its outputs mapped onto the rank scale: `a y +
    /// c` with `a > 0` and `c` the least-squares fit of the true ranks of
    /// the examples `indices` of `data` on the outputs (folded into the
    /// output layer). The predicted orders do not change; the outputs of a
    /// model trained by a likelihood (scores of any scale) then estimate
    /// ranks, as the squared error's do.
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`], [`ModelError::EmptySet`] for no
    /// examples, [`ModelError::IndexOutOfRange`].
    pub fn rescaled_to_ranks(&self, data: &RankingDataset, indices: &[usize]) -> Result<Self> {
        self.check_data(data)?;
        if indices.is_empty() {
            return Err(ModelError::EmptySet {
                part: "rank-scale fitting",
            });
        }
        let y = self.outputs_batch(&data.subset(indices)?)?;
        let mut ys = Vec::with_capacity(y.nrows() * self.strategies);
        let mut rs = Vec::with_capacity(ys.capacity());
        for (row, &i) in indices.iter().enumerate() {
            let rank = data.rank(i).ok_or(ModelError::IndexOutOfRange {
                index: i,
                len: data.len(),
            })?;
            for (j, &r) in rank.iter().enumerate() {
                ys.push(y[(row, j)]);
                rs.push(r as f64);
            }
        }
        let (a, c) = rank_scale(&ys, &rs, 1.0);
        let mut out = self.clone();
        let last = out.network.layer_count() - 1;
        if let Some(layer) = out.network.layer_mut(last) {
            let mut w = layer.weights;
            for o in 0..w.nrows() {
                for i in 0..w.ncols() {
                    w[(o, i)] *= a;
                }
            }
            for b in layer.bias.iter_mut() {
                *b = a * *b + c;
            }
        }
        Ok(out)
    }

    pub(crate) fn check_data(&self, data: &RankingDataset) -> Result<()> {
        if data.strategies() != self.strategies {
            return Err(ModelError::ShapeMismatch {
                what: "strategies per example (K)",
                expected: self.strategies,
                found: data.strategies(),
            });
        }
        if data.features() != self.features {
            return Err(ModelError::ShapeMismatch {
                what: "features per strategy (M)",
                expected: self.features,
                found: data.features(),
            });
        }
        Ok(())
    }

    /// The model file (JSON) as a string.
    ///
    /// # Errors
    /// [`ModelError::CorruptModel`] if a parameter is not finite (JSON has
    /// no NaN).
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string_pretty(&self.to_file()?)?)
    }

    /// Reads a model file from a string.
    ///
    /// # Errors
    /// [`ModelError::Json`] for invalid JSON or a wrong schema,
    /// [`ModelError::UnsupportedVersion`] for another format version,
    /// [`ModelError::CorruptModel`] for wrong shapes or values.
    pub fn from_json(text: &str) -> Result<Self> {
        let value: serde_json::Value = serde_json::from_str(text)?;
        let format = value.get("format").and_then(|f| f.as_str());
        if format != Some(FORMAT) {
            return Err(ModelError::CorruptModel {
                reason: format!("the `format` field is {format:?}, not {FORMAT:?}"),
            });
        }
        match value.get("version").and_then(|v| v.as_u64()) {
            Some(FORMAT_VERSION) => {}
            Some(found) => {
                return Err(ModelError::UnsupportedVersion {
                    found,
                    supported: FORMAT_VERSION,
                });
            }
            None => {
                return Err(ModelError::CorruptModel {
                    reason: "the `version` field is missing or not an integer".into(),
                });
            }
        }
        let file: ModelFile = serde_json::from_value(value)?;
        Self::from_file(file)
    }

    /// Writes the model file.
    ///
    /// # Errors
    /// [`ModelError::Io`], or as [`PreferenceModel::to_json`].
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let text = self.to_json()?;
        std::fs::write(path, text).map_err(|source| ModelError::Io {
            action: "write",
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads a model file.
    ///
    /// # Errors
    /// [`ModelError::Io`], or as [`PreferenceModel::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            action: "read",
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json(&text)
    }

    fn to_file(&self) -> Result<ModelFile> {
        if let Some(i) = self
            .network
            .parameters()
            .iter()
            .position(|p| !p.is_finite())
        {
            return Err(ModelError::CorruptModel {
                reason: format!("parameter {i} is not finite; a diverged model cannot be saved"),
            });
        }
        let layers = (0..self.network.layer_count())
            .filter_map(|l| self.network.layer(l))
            .map(|layer| LayerFile {
                weights: (0..layer.weights.nrows())
                    .map(|o| {
                        (0..layer.weights.ncols())
                            .map(|i| layer.weights[(o, i)])
                            .collect()
                    })
                    .collect(),
                bias: layer.bias.to_vec(),
            })
            .collect();
        Ok(ModelFile {
            format: FORMAT.to_string(),
            version: FORMAT_VERSION,
            strategies: self.strategies,
            features: self.features,
            architecture: self.network.architecture().clone(),
            layers,
            normaliser: self.normaliser.clone(),
        })
    }

    fn from_file(file: ModelFile) -> Result<Self> {
        let corrupt = |reason: String| ModelError::CorruptModel { reason };
        let arch = file.architecture;
        arch.validate().map_err(|e| corrupt(e.to_string()))?;
        if file.layers.len() != arch.layer_count() {
            return Err(corrupt(format!(
                "{} layers listed, the architecture has {}",
                file.layers.len(),
                arch.layer_count()
            )));
        }
        // Grown as the layers check out: the declared sizes may be huge.
        let mut params = Vec::new();
        for (l, layer) in file.layers.iter().enumerate() {
            let (out, inp) = arch
                .layer_shape(l)
                .ok_or_else(|| corrupt(format!("layer {l} is not in the architecture")))?;
            if layer.weights.len() != out || layer.weights.iter().any(|r| r.len() != inp) {
                return Err(corrupt(format!("layer {l}: weights are not {out} x {inp}")));
            }
            if layer.bias.len() != out {
                return Err(corrupt(format!(
                    "layer {l}: {} biases, expected {out}",
                    layer.bias.len()
                )));
            }
            for i in 0..inp {
                params.extend(layer.weights.iter().map(|row| row[i]));
            }
            params.extend_from_slice(&layer.bias);
        }
        let network = Network::from_parameters(arch, params).map_err(|e| corrupt(e.to_string()))?;
        Self::from_network(file.strategies, file.features, network, file.normaliser)
            .map_err(|e| corrupt(e.to_string()))
    }
}

fn check_shape(strategies: usize, features: usize) -> Result<()> {
    if strategies < 2 || features < 1 {
        return Err(ModelError::BadShape {
            strategies,
            features,
        });
    }
    if strategies.checked_mul(features).is_none() {
        return Err(ModelError::InvalidConfig {
            field: "strategies x features",
            reason: format!("{strategies} x {features} overflows"),
        });
    }
    Ok(())
}

/// The `format` tag of a model file.
pub const FORMAT: &str = "prefgrasp-model";
/// The model file format version this build reads and writes.
pub const FORMAT_VERSION: u64 = 1;

/// The model file, version 1 (see `docs/` for the field list).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    version: u64,
    strategies: usize,
    features: usize,
    architecture: Architecture,
    /// One entry per weight layer; `weights[o][i]` is the weight from input
    /// `i` to neuron `o`.
    layers: Vec<LayerFile>,
    normaliser: Option<Normaliser>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct LayerFile {
    weights: Vec<Vec<f64>>,
    bias: Vec<f64>,
}

/// `n x (K * M)` input matrix of (a subset of) a dataset, normalised.
pub(crate) fn input_matrix(
    data: &RankingDataset,
    indices: Option<&[usize]>,
    normaliser: Option<&Normaliser>,
) -> Mat<f64> {
    let d = data.input_len();
    let rows = data.feature_rows();
    let n = indices.map_or(data.len(), |i| i.len());
    let src = |r: usize| indices.map_or(r, |i| i[r]);
    let mut x = Mat::<f64>::from_fn(n, d, |r, j| rows[src(r) * d + j]);
    if let Some(norm) = normaliser {
        let (mean, scale, len) = (norm.mean(), norm.scale(), norm.len());
        for j in 0..d {
            let (m, s) = (mean[j % len], scale[j % len]);
            for v in x.col_as_slice_mut(j) {
                *v = (*v - m) / s;
            }
        }
    }
    x
}

/// A prepared set of examples: inputs, ranks as targets and as orders.
#[derive(Clone, Debug)]
pub(crate) struct Batch {
    pub(crate) n: usize,
    pub(crate) k: usize,
    pub(crate) x: Mat<f64>,
    /// `n x K` ranks as `f64` (the squared-error targets).
    pub(crate) targets: Mat<f64>,
    /// `n x K` ranks, row-major.
    pub(crate) ranks: Vec<u32>,
    /// `n x K`: `order[i * K + p]` is the strategy at place `p` of example `i`.
    pub(crate) order: Vec<usize>,
}

impl Batch {
    pub(crate) fn new(
        data: &RankingDataset,
        indices: Option<&[usize]>,
        normaliser: Option<&Normaliser>,
    ) -> Self {
        let k = data.strategies();
        let n = indices.map_or(data.len(), |i| i.len());
        let src = |r: usize| indices.map_or(r, |i| i[r]);
        let all = data.rank_rows();
        let mut ranks = Vec::with_capacity(n * k);
        let mut order = vec![0; n * k];
        for r in 0..n {
            let rank = &all[src(r) * k..(src(r) + 1) * k];
            ranks.extend_from_slice(rank);
            for (s, &p) in rank.iter().enumerate() {
                order[r * k + p as usize - 1] = s;
            }
        }
        let targets = Mat::<f64>::from_fn(n, k, |r, j| ranks[r * k + j] as f64);
        Self {
            n,
            k,
            x: input_matrix(data, indices, normaliser),
            targets,
            ranks,
            order,
        }
    }

    /// Metrics of `net` on this batch (forward pass into `ws`).
    pub(crate) fn evaluate(&self, net: &Network, ws: &mut Workspace) -> Metrics {
        net.forward(self.x.as_ref(), ws);
        self.metrics_of(ws.output())
    }

    pub(crate) fn metrics_of(&self, y: &Mat<f64>) -> Metrics {
        let mut acc = MetricsAccumulator::default();
        let mut row = vec![0.0; self.k];
        let mut pred = vec![0; self.k];
        for i in 0..self.n {
            for (j, v) in row.iter_mut().enumerate() {
                *v = y[(i, j)];
            }
            acc.add(&row, &self.ranks[i * self.k..(i + 1) * self.k], &mut pred);
        }
        acc.finish()
    }
}

/// The least-squares `(a, c)` of `r ~ c - a u` when `sign = -1` (the utility
/// is higher for a better, lower rank) or `r ~ c + a y` when `sign = +1` (a
/// network output); `a` is floored at a tiny positive value so that the map
/// never reverses the order.
pub(crate) fn rank_scale(u: &[f64], r: &[f64], sign: f64) -> (f64, f64) {
    let n = u.len().max(1) as f64;
    let mu = u.iter().sum::<f64>() / n;
    let mr = r.iter().sum::<f64>() / n;
    let (mut suu, mut sur) = (0.0, 0.0);
    for (a, b) in u.iter().zip(r) {
        suu += (a - mu) * (a - mu);
        sur += (a - mu) * (b - mr);
    }
    let beta = if suu > 1e-300 { sur / suu } else { 0.0 };
    let a = (sign * beta).max(1e-6);
    // r ~ c + sign a u  =>  c = mr - sign a mu
    (a, mr - sign * a * mu)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::GroupKey;

    fn model() -> PreferenceModel {
        PreferenceModel::new(3, 2, &[4, 3], 5)
            .unwrap()
            .with_normaliser(Some(
                Normaliser::new(vec![0.5, -1.0], vec![2.0, 0.25]).unwrap(),
            ))
            .unwrap()
    }

    #[test]
    fn model_file_round_trip_is_exact() {
        let mut m = model();
        // awkward values: tiny, huge, negative zero, many digits
        m.network_mut().parameters_mut()[0] = 1e-300;
        m.network_mut().parameters_mut()[1] = -0.0;
        m.network_mut().parameters_mut()[2] = 0.1 + 0.2;
        m.network_mut().parameters_mut()[3] = 1.234_567_890_123_456_7e17;
        let text = m.to_json().unwrap();
        let back = PreferenceModel::from_json(&text).unwrap();
        assert_eq!(back, m);
        let bits = |m: &PreferenceModel| {
            m.network()
                .parameters()
                .iter()
                .map(|p| p.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&back), bits(&m));
        let dir = std::env::temp_dir().join(format!("prefgrasp-model-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.json");
        m.save(&path).unwrap();
        assert_eq!(PreferenceModel::load(&path).unwrap(), m);
        std::fs::remove_dir_all(&dir).unwrap();
        let plain = PreferenceModel::new(2, 1, &[], 1).unwrap();
        assert_eq!(
            PreferenceModel::from_json(&plain.to_json().unwrap()).unwrap(),
            plain
        );
    }

    #[test]
    fn corrupt_files_fail_cleanly() {
        let text = model().to_json().unwrap();
        // every truncation is an error, never a panic
        for cut in (0..text.len()).step_by(7) {
            assert!(
                PreferenceModel::from_json(&text[..cut]).is_err(),
                "cut at {cut}"
            );
        }
        let other = text.replace("\"version\": 1", "\"version\": 2");
        assert!(matches!(
            PreferenceModel::from_json(&other),
            Err(ModelError::UnsupportedVersion {
                found: 2,
                supported: 1
            })
        ));
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let edit = |f: &dyn Fn(&mut serde_json::Value)| {
            let mut v = v.clone();
            f(&mut v);
            PreferenceModel::from_json(&v.to_string())
        };
        assert!(matches!(
            edit(&|v| v["format"] = "other".into()),
            Err(ModelError::CorruptModel { .. })
        ));
        assert!(matches!(
            edit(&|v| v["strategies"] = 4.into()),
            Err(ModelError::CorruptModel { .. })
        ));
        assert!(matches!(
            edit(&|v| v["layers"][0]["bias"] = serde_json::json!([1.0])),
            Err(ModelError::CorruptModel { .. })
        ));
        assert!(matches!(
            edit(&|v| v["layers"][1]["weights"][0] = serde_json::json!([1.0])),
            Err(ModelError::CorruptModel { .. })
        ));
        assert!(edit(&|v| v["layers"][0]["weights"][0][0] = serde_json::Value::Null).is_err());
        assert!(edit(&|v| v["normaliser"]["scale"] = serde_json::json!([0.0, 1.0])).is_err());
        assert!(edit(&|v| v["normaliser"]["mean"] = serde_json::json!([0.0, 1.0, 2.0])).is_err());
        assert!(edit(&|v| v["layers"] = serde_json::json!([])).is_err());
        assert!(edit(&|v| v["extra"] = 1.into()).is_err());
        assert!(edit(&|v| v["architecture"]["hidden"] = serde_json::json!([4, 0])).is_err());
        assert!(PreferenceModel::from_json("[]").is_err());
        assert!(PreferenceModel::from_json("").is_err());
        assert!(matches!(
            PreferenceModel::load("/nonexistent/dir/m.json"),
            Err(ModelError::Io { .. })
        ));
        let mut bad = model();
        bad.network_mut().parameters_mut()[0] = f64::NAN;
        assert!(bad.to_json().is_err());
    }

    #[test]
    fn single_and_batched_predictions_agree_and_apply_the_normaliser() {
        let m = model();
        let mut d = RankingDataset::new(3, 2).unwrap();
        let f = [0.3, 1.0, -2.0, 0.5, 4.0, -1.0];
        d.push(&f, &[2, 1, 3], GroupKey::default()).unwrap();
        let y = m.outputs_batch(&d).unwrap();
        let one = m.outputs(&f).unwrap();
        for k in 0..3 {
            approx::assert_abs_diff_eq!(y[(0, k)], one[k], epsilon = 1e-12);
        }
        let raw = m.clone().with_normaliser(None).unwrap();
        let mut fx = f;
        m.normaliser().unwrap().apply(&mut fx);
        assert_eq!(raw.outputs(&fx).unwrap(), one);
        let r = m.rank(&f).unwrap();
        assert_eq!(r.order()[0], r.most_preferred());
        assert_eq!(r.order()[2], r.least_preferred());
        assert!(m.outputs(&f[..5]).is_err());
        assert!(m.outputs(&[f64::NAN; 6]).is_err());
        assert!(m.evaluate(&RankingDataset::new(3, 2).unwrap()).is_err());
        assert!(m.evaluate(&RankingDataset::new(3, 3).unwrap()).is_err());
        assert!(
            PreferenceModel::new(3, 2, &[4], 0)
                .unwrap()
                .with_normaliser(Some(Normaliser::identity(4).unwrap()))
                .is_err()
        );
    }
}
