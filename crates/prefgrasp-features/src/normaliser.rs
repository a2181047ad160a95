//! Feature normalisation: features of very different scales (O1 is at most
//! 1, O2 can be hundreds) train well once each is centred and scaled.

use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};
use crate::layer::FeatureMatrix;

/// Per-feature `x' = (x - mean) / scale`, fitted on training matrices and
/// stored with a model (the preference model crate's `Normaliser` takes the
/// same `mean` and `scale`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureNormaliser {
    /// The feature names it was fitted on, in order.
    pub features: Vec<String>,
    /// Per-feature mean.
    pub mean: Vec<f64>,
    /// Per-feature standard deviation (1 where the feature is constant).
    pub scale: Vec<f64>,
}

impl FeatureNormaliser {
    /// Fits the mean and standard deviation of every feature over all rows
    /// of `matrices`.
    ///
    /// # Errors
    /// [`FeatureError::Mismatch`] for no matrices or matrices with different
    /// feature names; [`FeatureError::NonFinite`] for a non-finite value.
    pub fn fit<'a>(matrices: impl IntoIterator<Item = &'a FeatureMatrix>) -> Result<Self> {
        let mut it = matrices.into_iter();
        let first = it.next().ok_or_else(|| FeatureError::Mismatch {
            reason: "no feature matrices to fit a normaliser on".into(),
        })?;
        let m = first.feature_count();
        let (mut n, mut sum, mut sq) = (0.0, vec![0.0; m], vec![0.0; m]);
        for (i, mat) in std::iter::once(first).chain(it).enumerate() {
            if mat.features != first.features {
                return Err(FeatureError::Mismatch {
                    reason: format!(
                        "matrix {i} has features {:?}, the first {:?}",
                        mat.features, first.features
                    ),
                });
            }
            for k in 0..mat.proposals {
                for (j, v) in mat.row(k).unwrap_or(&[]).iter().enumerate() {
                    if !v.is_finite() {
                        return Err(FeatureError::NonFinite {
                            feature: mat.features[j].clone(),
                            proposal: k,
                            value: *v,
                        });
                    }
                    sum[j] += v;
                    sq[j] += v * v;
                }
                n += 1.0;
            }
        }
        let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
        let scale = sq
            .iter()
            .zip(&mean)
            .map(|(s, mu)| {
                let var = (s / n - mu * mu).max(0.0);
                if var.sqrt() > 1e-12 { var.sqrt() } else { 1.0 }
            })
            .collect();
        Ok(Self {
            features: first.features.clone(),
            mean,
            scale,
        })
    }

    /// Normalises a matrix in place.
    ///
    /// # Errors
    /// [`FeatureError::Mismatch`] if its features are not the fitted ones.
    pub fn apply(&self, matrix: &mut FeatureMatrix) -> Result<()> {
        if matrix.features != self.features {
            return Err(FeatureError::Mismatch {
                reason: format!(
                    "the normaliser was fitted on {:?}, the matrix has {:?}",
                    self.features, matrix.features
                ),
            });
        }
        let m = self.features.len();
        for (i, v) in matrix.values.iter_mut().enumerate() {
            *v = (*v - self.mean[i % m]) / self.scale[i % m];
        }
        Ok(())
    }
}
