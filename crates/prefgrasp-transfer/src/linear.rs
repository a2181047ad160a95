//! The transfer methods on a linear utility `u_k = w · z_k + b_k`
//! ([`prefgrasp_model::LinearUtility`], issue 34).
//!
//! On the network the methods act on weights that are not the evaluators'
//! preference weights (a hidden layer's sign carries no meaning of its
//! own). On the linear utility they have the reading the paper gives
//! them, on the shared feature weights `w` (a higher utility is more
//! preferred): TrPW keeps the features that raise a proposal's utility
//! (`max(w, 0)`), TrNW those that lower it (`min(w, 0)`), TrEW enhances the
//! weights' spread around their mean (eq. 4, either reading,
//! [`EnhancedWeights::enhance`]). The strategy biases are copied, as the
//! network methods copy biases by default; the normaliser is the source's.
//! Refining on the target hand is [`prefgrasp_model::LinearUtility::refit`]
//! from the transferred utility, its L2 pulling toward it.

use prefgrasp_model::LinearUtility;

use crate::error::{Result, TransferError};
use crate::methods::{EnhancedWeights, TransferMethod};

/// `method` applied to the shared weights of `source` (module docs).
///
/// # Errors
/// [`TransferError::InvalidConfig`] for a non-finite TrEW gain,
/// [`TransferError::NonFinite`] (layer 0) if the result is not finite.
pub fn transfer_linear(method: &TransferMethod, source: &LinearUtility) -> Result<LinearUtility> {
    let mut out = source.clone();
    let w = &mut out.weights;
    match method {
        TransferMethod::Direct => {}
        TransferMethod::PositiveWeights => w.iter_mut().for_each(|x| *x = x.max(0.0)),
        TransferMethod::NegativeWeights => w.iter_mut().for_each(|x| *x = x.min(0.0)),
        TransferMethod::EnhancedWeights { alpha, variant } => {
            if !alpha.is_finite() {
                return Err(TransferError::InvalidConfig {
                    field: "alpha",
                    reason: format!("{alpha} is not finite"),
                });
            }
            EnhancedWeights::new(*alpha).variant(*variant).enhance(w);
        }
    }
    if out.weights.iter().any(|v| !v.is_finite()) {
        return Err(TransferError::NonFinite { layer: 0 });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::EnhanceVariant;
    use prefgrasp_model::Normaliser;

    fn utility() -> LinearUtility {
        LinearUtility {
            weights: vec![1.0, -2.0, 0.5, 0.0, -0.5],
            biases: vec![0.3, -0.1, 0.2],
            normaliser: Normaliser::identity(5).expect("identity"),
        }
    }

    #[test]
    fn the_methods_act_on_the_shared_weights() {
        let u = utility();
        let pw = transfer_linear(&TransferMethod::PositiveWeights, &u).expect("pw");
        assert_eq!(pw.weights, vec![1.0, 0.0, 0.5, 0.0, 0.0]);
        let nw = transfer_linear(&TransferMethod::NegativeWeights, &u).expect("nw");
        assert_eq!(nw.weights, vec![0.0, -2.0, 0.0, 0.0, -0.5]);
        assert_eq!(pw.biases, u.biases);
        assert_eq!(
            transfer_linear(&TransferMethod::Direct, &u).expect("direct"),
            u
        );
        // distance to the mean (-0.2): the spread grows by 1 + alpha, the mean stays
        let ew = transfer_linear(
            &TransferMethod::EnhancedWeights {
                alpha: 0.5,
                variant: EnhanceVariant::DistanceToMean,
            },
            &u,
        )
        .expect("ew");
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        assert!((mean(&ew.weights) - mean(&u.weights)).abs() < 1e-12);
        for (a, b) in ew.weights.iter().zip(&u.weights) {
            assert!((a - (b + 0.5 * (b - (-0.2)))).abs() < 1e-12);
        }
        let bad = TransferMethod::EnhancedWeights {
            alpha: f64::NAN,
            variant: EnhanceVariant::AsPrinted,
        };
        assert!(transfer_linear(&bad, &u).is_err());
    }
}
