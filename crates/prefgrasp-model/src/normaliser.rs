//! The feature normaliser a model applies to its inputs.

use serde::{Deserialize, Serialize};

use crate::dataset::RankingDataset;
use crate::error::{ModelError, Result};

/// Per-feature affine normalisation `x' = (x - mean) / scale`, stored in the
/// model file and applied by the model to every input.
///
/// The parameters are opaque to this crate (the features crate produces
/// them). Two lengths are accepted by a model with `K` strategies of `M`
/// features: `M` (one pair per feature, shared by all strategies — the
/// features of every strategy are the same quantities) or `K * M` (one per
/// input). Input `i` uses parameter `i % len`, which is right for both
/// because inputs are flattened strategy-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "NormaliserParams", into = "NormaliserParams")]
pub struct Normaliser {
    mean: Vec<f64>,
    scale: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct NormaliserParams {
    mean: Vec<f64>,
    scale: Vec<f64>,
}

impl TryFrom<NormaliserParams> for Normaliser {
    type Error = ModelError;
    fn try_from(p: NormaliserParams) -> Result<Self> {
        Normaliser::new(p.mean, p.scale)
    }
}

impl From<Normaliser> for NormaliserParams {
    fn from(n: Normaliser) -> Self {
        Self {
            mean: n.mean,
            scale: n.scale,
        }
    }
}

impl Normaliser {
    /// Validated parameters: same non-zero length, all finite, scales > 0.
    ///
    /// # Errors
    /// [`ModelError::InvalidNormaliser`].
    pub fn new(mean: Vec<f64>, scale: Vec<f64>) -> Result<Self> {
        let bad = |reason: String| Err(ModelError::InvalidNormaliser { reason });
        if mean.is_empty() || mean.len() != scale.len() {
            return bad(format!(
                "mean ({}) and scale ({}) must have the same non-zero length",
                mean.len(),
                scale.len()
            ));
        }
        if let Some(i) = mean.iter().position(|v| !v.is_finite()) {
            return bad(format!("mean[{i}] = {} is not finite", mean[i]));
        }
        if let Some(i) = scale.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return bad(format!(
                "scale[{i}] = {} is not a positive number",
                scale[i]
            ));
        }
        Ok(Self { mean, scale })
    }

    /// The identity normaliser of `len` parameters.
    ///
    /// # Errors
    /// [`ModelError::InvalidNormaliser`] if `len == 0`.
    pub fn identity(len: usize) -> Result<Self> {
        Self::new(vec![0.0; len], vec![1.0; len])
    }

    /// Per-feature (`M` parameters) mean and standard deviation over all
    /// examples and strategies of `data`; a spread below `1e-12` gets scale 1.
    ///
    /// # Errors
    /// [`ModelError::EmptySet`] for an empty dataset.
    pub fn fit(data: &RankingDataset) -> Result<Self> {
        if data.is_empty() {
            return Err(ModelError::EmptySet {
                part: "normaliser fitting",
            });
        }
        let m = data.features();
        let mut sum = vec![0.0; m];
        let mut sq = vec![0.0; m];
        let rows = data.feature_rows();
        for (i, v) in rows.iter().enumerate() {
            sum[i % m] += v;
        }
        let count = (rows.len() / m) as f64;
        let mean: Vec<f64> = sum.iter().map(|s| s / count).collect();
        for (i, v) in rows.iter().enumerate() {
            sq[i % m] += (v - mean[i % m]).powi(2);
        }
        let scale = sq
            .iter()
            .map(|s| {
                let sd = (s / count).sqrt();
                if sd > 1e-12 { sd } else { 1.0 }
            })
            .collect();
        Self::new(mean, scale)
    }

    /// Number of parameter pairs.
    pub fn len(&self) -> usize {
        self.mean.len()
    }

    /// Always false (a normaliser has at least one parameter pair).
    pub fn is_empty(&self) -> bool {
        self.mean.is_empty()
    }

    /// The means.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// The scales.
    pub fn scale(&self) -> &[f64] {
        &self.scale
    }

    /// Normalises `x` in place (input `i` uses parameter `i % len`).
    pub fn apply(&self, x: &mut [f64]) {
        let n = self.mean.len();
        for (i, v) in x.iter_mut().enumerate() {
            *v = (*v - self.mean[i % n]) / self.scale[i % n];
        }
    }

    /// Whether this normaliser fits a model of `strategies x features` inputs.
    pub fn fits(&self, strategies: usize, features: usize) -> bool {
        self.len() == features || self.len() == strategies * features
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::GroupKey;
    use approx::assert_abs_diff_eq;

    #[test]
    fn fit_and_apply() {
        let mut d = RankingDataset::new(2, 2).unwrap();
        d.push(&[1.0, 10.0, 3.0, 10.0], &[1, 2], GroupKey::default())
            .unwrap();
        d.push(&[1.0, 10.0, 3.0, 10.0], &[2, 1], GroupKey::default())
            .unwrap();
        let n = Normaliser::fit(&d).unwrap();
        assert_abs_diff_eq!(n.mean()[0], 2.0);
        assert_abs_diff_eq!(n.scale()[0], 1.0);
        assert_abs_diff_eq!(n.mean()[1], 10.0);
        assert_abs_diff_eq!(n.scale()[1], 1.0, epsilon = 0.0); // constant -> 1
        let mut x = [1.0, 10.0, 3.0, 12.0];
        n.apply(&mut x);
        assert_eq!(x, [-1.0, 0.0, 1.0, 2.0]);
        assert!(n.fits(2, 2) && n.fits(7, 2) && !n.fits(2, 3));
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        assert!(Normaliser::new(vec![0.0], vec![0.0]).is_err());
        assert!(Normaliser::new(vec![f64::NAN], vec![1.0]).is_err());
        assert!(Normaliser::new(vec![0.0, 1.0], vec![1.0]).is_err());
        assert!(Normaliser::new(vec![], vec![]).is_err());
        let j = r#"{"mean":[0.0],"scale":[-1.0]}"#;
        assert!(serde_json::from_str::<Normaliser>(j).is_err());
    }
}
