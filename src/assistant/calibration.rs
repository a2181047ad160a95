//! From a model's score margin to a confidence: [`Calibration`].

use serde::{Deserialize, Serialize};

use super::{AssistError, Result};
use crate::model::PreferenceModel;

/// How a trained preference model's raw score margin becomes a confidence:
/// `confidence = 1 / (1 + exp(-(a * margin + b)))`, the probability that the
/// predicted most preferred strategy is the evaluator's, fitted by logistic
/// regression on validation data ([`Calibration::fit`]).
///
/// The margin is the gap between the best and the second best output (the
/// outputs estimate ranks, lower = preferred). Trained against the ranks of
/// evaluators who disagree, the network puts strategies that split the
/// evaluators close together, so a small margin means "people split here".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Slope on the margin.
    pub a: f64,
    /// Intercept.
    pub b: f64,
}

impl Default for Calibration {
    /// An uncalibrated map: a margin of one rank gives about 0.88.
    fn default() -> Self {
        Self { a: 4.0, b: -2.0 }
    }
}

/// The margin between the best and the second best output (0 for one output).
pub fn score_margin(outputs: &[f64]) -> f64 {
    let mut best = f64::INFINITY;
    let mut second = f64::INFINITY;
    for &o in outputs {
        if o < best {
            second = best;
            best = o;
        } else if o < second {
            second = o;
        }
    }
    if second.is_finite() {
        second - best
    } else {
        0.0
    }
}

impl Calibration {
    /// The confidence of a margin.
    pub fn confidence(&self, margin: f64) -> f64 {
        1.0 / (1.0 + (-(self.a * margin + self.b)).exp())
    }

    /// Fits the map by logistic regression (Newton's method, a small ridge)
    /// of "the predicted most preferred strategy is the evaluator's" on the
    /// score margin, over the examples of `data`.
    ///
    /// # Errors
    /// The model's errors for data of another shape or an empty set.
    pub fn fit(model: &PreferenceModel, data: &crate::model::RankingDataset) -> Result<Self> {
        if data.is_empty() {
            return Err(AssistError::Setup {
                reason: "no examples to calibrate the confidence on".into(),
            });
        }
        let mut xs = Vec::with_capacity(data.len());
        for i in 0..data.len() {
            let (Some(f), Some(r)) = (data.example_features(i), data.rank(i)) else {
                continue;
            };
            let ranking = model.rank(f)?;
            let top = ranking.most_preferred();
            xs.push((
                score_margin(&ranking.outputs),
                f64::from(u8::from(r[top] == 1)),
            ));
        }
        let (mut a, mut b) = (0.0_f64, 0.0_f64);
        let ridge = 1e-3;
        for _ in 0..50 {
            let (mut ga, mut gb, mut haa, mut hab, mut hbb) =
                (ridge * a, ridge * b, ridge, 0.0, ridge);
            for &(x, y) in &xs {
                let p = 1.0 / (1.0 + (-(a * x + b)).exp());
                let w = (p * (1.0 - p)).max(1e-12);
                ga += (p - y) * x;
                gb += p - y;
                haa += w * x * x;
                hab += w * x;
                hbb += w;
            }
            let det = haa * hbb - hab * hab;
            if !(det.is_finite() && det.abs() > 1e-300) {
                break;
            }
            let (da, db) = ((hbb * ga - hab * gb) / det, (haa * gb - hab * ga) / det);
            a -= da;
            b -= db;
            if da.abs() + db.abs() < 1e-12 {
                break;
            }
        }
        if !(a.is_finite() && b.is_finite()) {
            return Err(AssistError::Setup {
                reason: "confidence calibration did not converge".into(),
            });
        }
        Ok(Self { a, b })
    }
}
