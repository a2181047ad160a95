//! The training losses (the paper's squared error, and the Plackett-Luce
//! and pairwise logistic likelihoods of issue 34) with their gradients, on
//! faer matrices; the blocked kernel shares [`pairwise_one`].

use faer::Mat;
use serde::{Deserialize, Serialize};

use crate::fastmath;
use crate::model::Batch;

/// The training loss.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Loss {
    /// The paper's: squared error of each output against the true rank,
    /// `L = 1/n sum_tau 1/2 sum_k (y_k - r_k)^2`.
    #[default]
    SquaredError,
    /// Listwise Plackett-Luce negative log-likelihood of the true order with
    /// scores `s_k = -y_k` (a lower output is more preferred, as with the
    /// squared error): `L = 1/n sum_tau sum_p [log sum_{q >= p} exp(s_{pi_q})
    /// - s_{pi_p}]`, `pi` the true order.
    PlackettLuce,
    /// Pairwise logistic (RankNet / Bradley-Terry) negative log-likelihood
    /// of every pair of the true order with scores `s_k = -y_k`: `L = 1/n
    /// sum_tau sum_{p < q} ln(1 + exp(s_{pi_q} - s_{pi_p}))`, the strategy
    /// at place `p` preferred to the one at place `q > p`.
    Pairwise,
}

impl Loss {
    /// Mean loss over the batch and `dL/dY` into `g` (`n x K`).
    pub(crate) fn value_and_grad(self, y: &Mat<f64>, batch: &Batch, g: &mut Mat<f64>) -> f64 {
        match self {
            Loss::SquaredError => squared_error(y, batch, g),
            Loss::PlackettLuce => plackett_luce(y, batch, g),
            Loss::Pairwise => pairwise(y, batch, g),
        }
    }

    /// A short name for reports: `"SE"`, `"PL"`, `"pairwise"`.
    pub fn name(self) -> &'static str {
        match self {
            Loss::SquaredError => "SE",
            Loss::PlackettLuce => "PL",
            Loss::Pairwise => "pairwise",
        }
    }

    /// Whether the outputs are trained on the rank scale (only the squared
    /// error's are; the likelihoods' outputs are scores of any scale).
    pub fn on_rank_scale(self) -> bool {
        self == Loss::SquaredError
    }
}

/// `ln(1 + e^x)` without overflow.
fn softplus(x: f64) -> f64 {
    x.max(0.0) + fastmath::ln(1.0 + fastmath::exp(-x.abs()))
}

/// The pairwise logistic loss of one example whose scores, in the places of
/// the true order, are `s` (`s[p]` the score of the strategy at place `p`);
/// `dL/ds` into `grad` (same places, unscaled). Shared by the faer and the
/// blocked kernels.
pub(crate) fn pairwise_one(s: &[f64], grad: &mut [f64]) -> f64 {
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut loss = 0.0;
    for p in 0..s.len() {
        for q in p + 1..s.len() {
            let x = s[q] - s[p];
            loss += softplus(x);
            // d softplus(x) / dx = sigmoid(x)
            let sig = fastmath::sigmoid(x);
            grad[q] += sig;
            grad[p] -= sig;
        }
    }
    loss
}

fn pairwise(y: &Mat<f64>, batch: &Batch, g: &mut Mat<f64>) -> f64 {
    let (n, k) = (batch.n, batch.k);
    let inv_n = 1.0 / n as f64;
    let mut s = vec![0.0; k];
    let mut gs = vec![0.0; k];
    let mut loss = 0.0;
    for i in 0..n {
        let order = &batch.order[i * k..(i + 1) * k];
        for (sp, &strategy) in s.iter_mut().zip(order) {
            *sp = -y[(i, strategy)];
        }
        loss += pairwise_one(&s, &mut gs);
        for (gp, &strategy) in gs.iter().zip(order) {
            g[(i, strategy)] = -gp * inv_n;
        }
    }
    loss * inv_n
}

fn squared_error(y: &Mat<f64>, batch: &Batch, g: &mut Mat<f64>) -> f64 {
    let inv_n = 1.0 / batch.n as f64;
    let mut loss = 0.0;
    for j in 0..batch.k {
        let yc = y.col_as_slice(j);
        let tc = batch.targets.col_as_slice(j);
        let gc = g.col_as_slice_mut(j);
        for ((gv, &yv), &tv) in gc.iter_mut().zip(yc).zip(tc) {
            let e = yv - tv;
            loss += 0.5 * e * e;
            *gv = e * inv_n;
        }
    }
    loss * inv_n
}

fn plackett_luce(y: &Mat<f64>, batch: &Batch, g: &mut Mat<f64>) -> f64 {
    let (n, k) = (batch.n, batch.k);
    let inv_n = 1.0 / n as f64;
    let mut s = vec![0.0; k];
    let mut e = vec![0.0; k];
    let mut loss = 0.0;
    for i in 0..n {
        let order = &batch.order[i * k..(i + 1) * k];
        let mut m = f64::NEG_INFINITY;
        for (p, &strategy) in order.iter().enumerate() {
            s[p] = -y[(i, strategy)];
            m = m.max(s[p]);
        }
        // e_p = exp(s_p - m) in (0, 1] (fastmath::exp never underflows to 0)
        for (ep, &sp) in e.iter_mut().zip(&s) {
            *ep = fastmath::exp(sp - m);
        }
        // suffix sums S_p = sum_{q >= p} e_q; lse_p = m + ln S_p
        // dL/ds_q = e_q * sum_{p <= q} 1 / S_p - 1, and dL/dy = -dL/ds
        let mut suffix = 0.0;
        for p in (0..k).rev() {
            suffix += e[p];
            loss += m + fastmath::ln(suffix) - s[p];
            // stash S_p in s[p] (s[p] is no longer needed)
            s[p] = suffix;
        }
        let mut c = 0.0;
        for q in 0..k {
            c += 1.0 / s[q];
            g[(i, order[q])] = -(e[q] * c - 1.0) * inv_n;
        }
    }
    loss * inv_n
}
