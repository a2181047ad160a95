//! Rank metrics: exact-order accuracy (eq. 1), RMS rank error (eq. 2),
//! least-preferred ("flexible") and top-1 accuracy, Kendall's tau.
//!
//! The network outputs one value per strategy, trained towards the true
//! rank, so a *lower* output means *more* preferred. The predicted rank is
//! the argsort of the outputs ("reranking", `s[M(tau)]` in eq. 1); equal
//! outputs are broken by strategy index, so the predicted rank is always a
//! permutation.

use serde::{Deserialize, Serialize};

use crate::dataset::is_permutation;
use crate::error::{ModelError, Result};

/// The reranked prediction `s[M(tau)]` of eq. 1: strategy `k` gets rank
/// `1 + #{j : y_j < y_k, or y_j = y_k and j < k}`.
///
/// Always a permutation of `1..=K` (ties broken by index; NaN sorts last).
pub fn predicted_ranks(outputs: &[f64]) -> Vec<u32> {
    let mut ranks = vec![0; outputs.len()];
    rerank_into(outputs, &mut ranks);
    ranks
}

/// [`predicted_ranks`] into a caller buffer of the same length.
///
/// # Panics
/// If `ranks.len() != outputs.len()`.
pub fn rerank_into(outputs: &[f64], ranks: &mut [u32]) {
    assert_eq!(outputs.len(), ranks.len(), "rerank_into: length mismatch");
    for (k, r) in ranks.iter_mut().enumerate() {
        *r = predicted_rank_of(outputs, k);
    }
}

/// `C` of eq. 1: whether the reranked outputs equal the true rank.
pub fn exact_order_match(outputs: &[f64], rank: &[u32]) -> bool {
    outputs.len() == rank.len() && (0..rank.len()).all(|k| predicted_rank_of(outputs, k) == rank[k])
}

fn predicted_rank_of(outputs: &[f64], k: usize) -> u32 {
    let yk = outputs[k];
    let before = outputs
        .iter()
        .enumerate()
        .filter(|&(j, yj)| match yj.total_cmp(&yk) {
            std::cmp::Ordering::Less => true,
            std::cmp::Ordering::Equal => j < k,
            std::cmp::Ordering::Greater => false,
        })
        .count();
    before as u32 + 1
}

/// The "flexible" criterion (Sec. VI.2): whether the predicted least
/// preferred strategy is the true least preferred one. With three
/// strategies this is the same as getting the preferred pair right.
pub fn least_preferred_match(outputs: &[f64], rank: &[u32]) -> bool {
    let k = rank.len() as u32;
    match rank.iter().position(|&r| r == k) {
        Some(worst) => outputs.len() == rank.len() && predicted_rank_of(outputs, worst) == k,
        None => false,
    }
}

/// Whether the predicted most preferred strategy is the true one.
pub fn top1_match(outputs: &[f64], rank: &[u32]) -> bool {
    match rank.iter().position(|&r| r == 1) {
        Some(best) => outputs.len() == rank.len() && predicted_rank_of(outputs, best) == 1,
        None => false,
    }
}

/// Kendall's tau between two ranks without ties:
/// `(concordant - discordant) / (K (K - 1) / 2)`; 1 = same order, -1 =
/// reversed.
///
/// # Panics
/// If the lengths differ or are below 2.
pub fn kendall_tau(a: &[u32], b: &[u32]) -> f64 {
    assert!(a.len() == b.len() && a.len() >= 2, "kendall_tau: lengths");
    let k = a.len();
    let mut s = 0i64;
    for i in 0..k {
        for j in i + 1..k {
            let da = (a[i] as i64 - a[j] as i64).signum();
            let db = (b[i] as i64 - b[j] as i64).signum();
            s += da * db;
        }
    }
    s as f64 / (k * (k - 1) / 2) as f64
}

/// The error of one example in eq. 2: `sqrt(sum_k (y_k - r_k)^2)` between
/// the raw outputs and the true rank.
pub fn rank_error(outputs: &[f64], rank: &[u32]) -> f64 {
    outputs
        .iter()
        .zip(rank)
        .map(|(y, &r)| (y - r as f64).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// All rank metrics of one model on one set of examples.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Exact-order accuracy `A` (eq. 1).
    pub accuracy: f64,
    /// Share of examples whose least preferred strategy is predicted right.
    pub least_preferred_accuracy: f64,
    /// Share of examples whose most preferred strategy is predicted right.
    pub top1_accuracy: f64,
    /// Mean Kendall's tau between predicted and true rank.
    pub kendall_tau: f64,
    /// `E` of eq. 2: mean over examples of `sqrt(sum (y - r)^2)`.
    pub rms_rank_error: f64,
    /// Number of examples `Gamma`.
    pub examples: usize,
}

impl Metrics {
    /// Metrics of outputs `n x K` (row-major) against ranks `n x K`.
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`] if the lengths are not `n * K` with
    /// the same `n`; [`ModelError::EmptySet`] if `n == 0`;
    /// [`ModelError::NotAPermutation`] for a rank that is not a permutation.
    pub fn from_outputs(outputs: &[f64], ranks: &[u32], strategies: usize) -> Result<Self> {
        if strategies < 2 || !ranks.len().is_multiple_of(strategies) {
            return Err(ModelError::ShapeMismatch {
                what: "rank values (a multiple of K >= 2)",
                expected: strategies.max(2),
                found: ranks.len(),
            });
        }
        if outputs.len() != ranks.len() {
            return Err(ModelError::ShapeMismatch {
                what: "output values (n x K)",
                expected: ranks.len(),
                found: outputs.len(),
            });
        }
        let n = ranks.len() / strategies;
        if n == 0 {
            return Err(ModelError::EmptySet { part: "evaluation" });
        }
        let mut acc = MetricsAccumulator::default();
        let mut pred = vec![0; strategies];
        for (example, (y, r)) in outputs
            .chunks_exact(strategies)
            .zip(ranks.chunks_exact(strategies))
            .enumerate()
        {
            if !is_permutation(r, strategies) {
                return Err(ModelError::NotAPermutation {
                    example,
                    rank: r.to_vec(),
                    strategies,
                });
            }
            acc.add(y, r, &mut pred);
        }
        Ok(acc.finish())
    }
}

/// Running sums for [`Metrics`].
#[derive(Default)]
pub(crate) struct MetricsAccumulator {
    exact: usize,
    least: usize,
    top1: usize,
    tau: f64,
    err: f64,
    n: usize,
}

impl MetricsAccumulator {
    pub(crate) fn add(&mut self, y: &[f64], r: &[u32], pred: &mut [u32]) {
        rerank_into(y, pred);
        let k = r.len() as u32;
        self.exact += usize::from(pred == r);
        let worst = r.iter().position(|&v| v == k);
        let best = r.iter().position(|&v| v == 1);
        self.least += usize::from(worst.is_some_and(|w| pred[w] == k));
        self.top1 += usize::from(best.is_some_and(|b| pred[b] == 1));
        self.tau += kendall_tau(pred, r);
        self.err += rank_error(y, r);
        self.n += 1;
    }

    pub(crate) fn finish(&self) -> Metrics {
        let n = self.n.max(1) as f64;
        Metrics {
            accuracy: self.exact as f64 / n,
            least_preferred_accuracy: self.least as f64 / n,
            top1_accuracy: self.top1 as f64 / n,
            kendall_tau: self.tau / n,
            rms_rank_error: self.err / n,
            examples: self.n,
        }
    }
}

/// The stability figures of Fig. 4 for one accuracy curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stability {
    /// Population variance of the points from the second one on
    /// (`sigma^2` in Fig. 4). 0 for fewer than two such points.
    pub variance: f64,
    /// Cumulative degradation `D`: the sum of the drops between
    /// consecutive points, `sum_i max(0, a_{i-1} - a_i)`.
    pub degradation: f64,
}

impl Stability {
    /// The figures of a series of per-epoch accuracies.
    pub fn of(series: &[f64]) -> Self {
        let tail = series.get(1..).unwrap_or(&[]);
        let variance = if tail.is_empty() {
            0.0
        } else {
            let mean = tail.iter().sum::<f64>() / tail.len() as f64;
            tail.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / tail.len() as f64
        };
        let degradation = series
            .windows(2)
            .map(|w| (w[0] - w[1]).max(0.0))
            .sum::<f64>();
        Self {
            variance,
            degradation,
        }
    }
}

/// How SMU evaluates its candidate pool.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum SmuMetric {
    /// SMUPA: highest validation exact-order accuracy (eq. 1); ties go to
    /// the lower RMS rank error, then to the later snapshot.
    Accuracy,
    /// SMUPE: lowest validation RMS rank error (eq. 2); ties go to the later
    /// snapshot.
    RankError,
    /// SMUWT: weight tendency (eq. 3) with threshold and validation step.
    #[default]
    WeightTendency,
}

impl SmuMetric {
    /// `"SMUPA"`, `"SMUPE"` or `"SMUWT"`.
    pub fn name(self) -> &'static str {
        match self {
            SmuMetric::Accuracy => "SMUPA",
            SmuMetric::RankError => "SMUPE",
            SmuMetric::WeightTendency => "SMUWT",
        }
    }

    /// All three.
    pub const ALL: [SmuMetric; 3] = [
        SmuMetric::Accuracy,
        SmuMetric::RankError,
        SmuMetric::WeightTendency,
    ];
}

/// Plackett-Luce log-likelihood of the true `rank` when the outputs `y`
/// (lower = more preferred) are read as scores `s_k = -beta y_k`:
/// `sum_p [s_{pi_p} - ln sum_{q >= p} exp(s_{pi_q})]`, `pi` the true order;
/// with its first and second derivatives in `beta` (`sum_p` of the mean and
/// minus the variance of `-y` over the strategies still unplaced at `p`,
/// weighted by their PL probabilities). The log-likelihood is concave in
/// `beta`.
fn tempered_pl(y: &[f64], rank: &[u32], beta: f64) -> (f64, f64, f64) {
    let k = y.len();
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by_key(|&j| rank[j]);
    let (mut ll, mut d1, mut d2) = (0.0, 0.0, 0.0);
    for p in 0..k.saturating_sub(1) {
        let rest = &order[p..];
        let m = rest
            .iter()
            .map(|&j| -beta * y[j])
            .fold(f64::NEG_INFINITY, f64::max);
        let (mut z, mut mean, mut second) = (0.0, 0.0, 0.0);
        for &j in rest {
            let s = -y[j];
            let e = (-beta * y[j] - m).exp();
            z += e;
            mean += e * s;
            second += e * s * s;
        }
        mean /= z;
        second /= z;
        ll += -beta * y[order[p]] - (m + z.ln());
        d1 += -y[order[p]] - mean;
        d2 -= (second - mean * mean).max(0.0);
    }
    (ll, d1, d2)
}

/// Largest inverse temperature [`fit_inverse_temperature`] returns (the
/// outputs order the examples perfectly beyond it).
pub const MAX_INVERSE_TEMPERATURE: f64 = 1e3;

/// The inverse temperature `beta >= 0` that makes the outputs `n x K`
/// (row-major, lower = more preferred) the most likely Plackett-Luce model
/// of the ranks `n x K`: the maximiser of the summed
/// [`tempered_log_likelihood`] (concave in `beta`: Newton's method kept
/// inside a shrinking bracket). 0 when the outputs order the examples no
/// better than chance (the derivative at 0 is not positive);
/// [`MAX_INVERSE_TEMPERATURE`] when they order them all perfectly.
///
/// This turns any model's outputs, whatever their scale (the squared
/// error's rank estimates, a likelihood's scores), into a probability of
/// each order at its best scale for the examples given: what
/// [`crate::select()`]'s held-out likelihood criterion scores.
///
/// A non-finite output makes the outputs uninformative: `beta = 0`.
///
/// # Errors
/// As [`Metrics::from_outputs`].
pub fn fit_inverse_temperature(outputs: &[f64], ranks: &[u32], strategies: usize) -> Result<f64> {
    Metrics::from_outputs(outputs, ranks, strategies)?;
    if outputs.iter().any(|v| !v.is_finite()) {
        return Ok(0.0);
    }
    let derivs = |beta: f64| {
        outputs
            .chunks_exact(strategies)
            .zip(ranks.chunks_exact(strategies))
            .fold((0.0, 0.0), |(a, b), (y, r)| {
                let (_, d1, d2) = tempered_pl(y, r, beta);
                (a + d1, b + d2)
            })
    };
    let (g0, _) = derivs(0.0);
    if g0 <= 0.0 {
        return Ok(0.0);
    }
    let (gmax, _) = derivs(MAX_INVERSE_TEMPERATURE);
    if gmax >= 0.0 {
        return Ok(MAX_INVERSE_TEMPERATURE);
    }
    // g(lo) > 0 > g(hi); Newton from the bracket's lower end, bisecting
    // whenever a step leaves it.
    let (mut lo, mut hi) = (0.0f64, MAX_INVERSE_TEMPERATURE);
    let mut beta = 1.0f64.min(0.5 * hi);
    for _ in 0..200 {
        let (g, h) = derivs(beta);
        if g > 0.0 {
            lo = beta;
        } else {
            hi = beta;
        }
        if g.abs() < 1e-10 * outputs.len() as f64 || hi - lo < 1e-12 * hi.max(1.0) {
            break;
        }
        let newton = if h < 0.0 { beta - g / h } else { f64::NAN };
        beta = if newton.is_finite() && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
    }
    Ok(beta)
}

/// The Plackett-Luce log-likelihood (natural log) of each true rank of
/// `ranks` (`n x K`) under the outputs `n x K` read as scores
/// `s_k = -beta y_k` (lower output = more preferred), summed over the
/// examples. `beta = 0` gives `n ln(1 / K!)`, chance; a non-finite
/// output gives a non-finite likelihood.
///
/// # Errors
/// As [`Metrics::from_outputs`].
pub fn tempered_log_likelihood(
    outputs: &[f64],
    ranks: &[u32],
    strategies: usize,
    beta: f64,
) -> Result<f64> {
    Metrics::from_outputs(outputs, ranks, strategies)?;
    Ok(outputs
        .chunks_exact(strategies)
        .zip(ranks.chunks_exact(strategies))
        .map(|(y, r)| tempered_pl(y, r, beta).0)
        .sum())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn reranking_is_the_argsort() {
        assert_eq!(predicted_ranks(&[2.9, 1.2, 2.1]), vec![3, 1, 2]);
        assert_eq!(predicted_ranks(&[-1.0, 5.0, 0.0, 0.5]), vec![1, 4, 2, 3]);
        // ties by index
        assert_eq!(predicted_ranks(&[1.0, 1.0, 0.0]), vec![2, 3, 1]);
        assert_eq!(predicted_ranks(&[f64::NAN, 1.0, 0.0]), vec![3, 2, 1]);
    }

    #[test]
    fn hand_worked_metrics() {
        // Four examples, K = 3; outputs chosen so no two are equal.
        let outputs = [
            1.1, 2.2, 2.9, // -> [1,2,3], true [1,2,3]: exact, least, top1, tau 1
            2.0, 1.0, 3.0, // -> [2,1,3], true [1,2,3]: least only, tau 1/3
            3.0, 2.0, 1.0, // -> [3,2,1], true [1,2,3]: nothing, tau -1
            1.0, 3.0, 2.0, // -> [1,3,2], true [1,2,3]: top1 only, tau 1/3
        ];
        let ranks = [1, 2, 3, 1, 2, 3, 1, 2, 3, 1, 2, 3];
        let m = Metrics::from_outputs(&outputs, &ranks, 3).unwrap();
        assert_abs_diff_eq!(m.accuracy, 0.25, epsilon = 1e-15);
        assert_abs_diff_eq!(m.least_preferred_accuracy, 0.5, epsilon = 1e-15);
        assert_abs_diff_eq!(m.top1_accuracy, 0.5, epsilon = 1e-15);
        assert_abs_diff_eq!(
            m.kendall_tau,
            (1.0 + 1.0 / 3.0 - 1.0 + 1.0 / 3.0) / 4.0,
            epsilon = 1e-15
        );
        // eq. 2 per example: sqrt(.01+.04+.01), sqrt(1+1+0), sqrt(4+0+4), sqrt(0+1+1)
        let e = ((0.06f64).sqrt() + 2f64.sqrt() + 8f64.sqrt() + 2f64.sqrt()) / 4.0;
        assert_abs_diff_eq!(m.rms_rank_error, e, epsilon = 1e-12);
        assert_eq!(m.examples, 4);
        assert!(exact_order_match(&outputs[..3], &ranks[..3]));
        assert!(!exact_order_match(&outputs[3..6], &ranks[3..6]));
        assert!(least_preferred_match(&outputs[3..6], &ranks[3..6]));
        assert!(top1_match(&outputs[9..12], &ranks[9..12]));
        assert!(!top1_match(&outputs[6..9], &ranks[6..9]));
    }

    #[test]
    fn kendall_tau_cases() {
        assert_abs_diff_eq!(kendall_tau(&[1, 2, 3, 4], &[1, 2, 3, 4]), 1.0);
        assert_abs_diff_eq!(kendall_tau(&[1, 2, 3, 4], &[4, 3, 2, 1]), -1.0);
        // one adjacent swap of four: 5 concordant, 1 discordant of 6
        assert_abs_diff_eq!(kendall_tau(&[1, 2, 3, 4], &[2, 1, 3, 4]), 4.0 / 6.0);
    }

    #[test]
    fn metric_inputs_are_checked() {
        assert!(Metrics::from_outputs(&[1.0, 2.0], &[1, 2, 3], 3).is_err());
        assert!(Metrics::from_outputs(&[], &[], 3).is_err());
        assert!(Metrics::from_outputs(&[1.0; 4], &[1, 2, 1, 2], 4).is_err());
    }

    #[test]
    fn stability_figures() {
        let s = Stability::of(&[0.5, 0.6, 0.55, 0.7, 0.65]);
        // tail 0.6, 0.55, 0.7, 0.65: mean 0.625, deviations .025^2*2 + .075^2*2
        assert_abs_diff_eq!(
            s.variance,
            (2.0 * 0.025f64.powi(2) + 2.0 * 0.075f64.powi(2)) / 4.0,
            epsilon = 1e-15
        );
        assert_abs_diff_eq!(s.degradation, 0.05 + 0.05, epsilon = 1e-12);
        let s = Stability::of(&[0.1, 0.2, 0.3]);
        assert_eq!(s.degradation, 0.0);
        assert_eq!(Stability::of(&[0.3]).variance, 0.0);
        assert_eq!(Stability::of(&[]).degradation, 0.0);
    }

    /// Two strategies: the Plackett-Luce model is the logistic one, so 3
    /// examples ordered as the outputs say and 1 reversed make
    /// `sigmoid(beta) = 3/4`, `beta = ln 3`, where the likelihood's slope
    /// is 0 (checked by finite differences); at `beta = 0` the
    /// likelihood is chance, `n ln(1/2)`.
    #[test]
    fn the_inverse_temperature_is_the_hand_worked_maximum() {
        let y = [0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0];
        let r = [1, 2, 1, 2, 1, 2, 2, 1];
        let beta = fit_inverse_temperature(&y, &r, 2).unwrap();
        assert_abs_diff_eq!(beta, 3f64.ln(), epsilon = 1e-9);
        let ll = |b: f64| tempered_log_likelihood(&y, &r, 2, b).unwrap();
        assert_abs_diff_eq!(
            ll(beta),
            3.0 * (0.75f64).ln() + (0.25f64).ln(),
            epsilon = 1e-9
        );
        let h = 1e-5;
        assert_abs_diff_eq!(
            (ll(beta + h) - ll(beta - h)) / (2.0 * h),
            0.0,
            epsilon = 1e-6
        );
        assert!(ll(beta) > ll(beta * 1.2) && ll(beta) > ll(beta * 0.8));
        assert_abs_diff_eq!(ll(0.0), 4.0 * 0.5f64.ln(), epsilon = 1e-12);
    }

    /// Three strategies: the maximum has a zero slope (finite differences
    /// of the likelihood, which is concave there); outputs that order
    /// every example right have no finite maximum (the largest `beta`);
    /// outputs that order them all wrong, or all the same, carry nothing
    /// (`beta = 0`, the likelihood `n ln(1/6)`); bad shapes are errors.
    #[test]
    fn the_inverse_temperature_handles_perfect_reversed_and_bad_outputs() {
        let y = [0.1, 1.3, 2.0, 0.4, 0.2, 2.5, 1.0, 0.0, 0.5, 0.3, 0.9, 0.6];
        let r = [1, 2, 3, 2, 1, 3, 3, 1, 2, 2, 1, 3];
        let beta = fit_inverse_temperature(&y, &r, 3).unwrap();
        assert!(beta > 0.0 && beta < MAX_INVERSE_TEMPERATURE);
        let ll = |b: f64| tempered_log_likelihood(&y, &r, 3, b).unwrap();
        let h = 1e-5;
        assert_abs_diff_eq!(
            (ll(beta + h) - ll(beta - h)) / (2.0 * h),
            0.0,
            epsilon = 1e-6
        );
        assert!(ll(beta + 2.0 * h) + ll(beta - 2.0 * h) < 2.0 * ll(beta));
        let perfect = [1, 2, 3, 2, 1, 3];
        let y2 = [0.0, 1.0, 2.0, 1.0, 0.0, 2.0];
        assert_eq!(
            fit_inverse_temperature(&y2, &perfect, 3).unwrap(),
            MAX_INVERSE_TEMPERATURE
        );
        let reversed = [3, 2, 1, 2, 3, 1];
        assert_eq!(fit_inverse_temperature(&y2, &reversed, 3).unwrap(), 0.0);
        let flat = [0.5; 6];
        assert_eq!(fit_inverse_temperature(&flat, &perfect, 3).unwrap(), 0.0);
        assert_abs_diff_eq!(
            tempered_log_likelihood(&flat, &perfect, 3, 2.0).unwrap(),
            2.0 * (1.0f64 / 6.0).ln(),
            epsilon = 1e-12
        );
        let nan = [f64::NAN, 0.0, 1.0, 0.0, 1.0, 2.0];
        assert_eq!(fit_inverse_temperature(&nan, &perfect, 3).unwrap(), 0.0);
        assert!(fit_inverse_temperature(&y2[..5], &perfect, 3).is_err());
        assert!(fit_inverse_temperature(&y2, &[1, 1, 3, 2, 1, 3], 3).is_err());
    }
}
