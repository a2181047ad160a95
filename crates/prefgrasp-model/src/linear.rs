//! A linear utility model fitted by the Plackett-Luce likelihood:
//! [`LinearUtility`] (issue 34).
//!
//! ```text
//! u_k = w · z_k + b_k        z_k: strategy k's M features, normalised
//! P(order pi) = prod_p exp(u_{pi_p}) / sum_{q >= p} exp(u_{pi_q})
//! L(w, b) = 1/n sum_tau -ln P(pi_tau) + lambda/2 |w - w0|^2 + lambda_b/2 |b - b0|^2
//! ```
//!
//! One weight vector `w` shared by every strategy (a feature means the same
//! whichever strategy proposed the grasp) and one bias `b_k` per strategy
//! (an attitude to the strategy beyond its features): `M + K` parameters,
//! the form of APReL's linear reward and of the simulated evaluators'
//! utility. The L2 penalty pulls toward a centre `(w0, b0)`, zero by default
//! and the transferred model when refining on another hand
//! ([`LinearUtility::refit`]). The biases have a penalty of their own,
//! `lambda_b`, small by default: they are intercepts (a population's
//! attitude to a strategy, which decides between proposals of equal
//! features), and shrinking them with the weights makes a strongly
//! regularised model forget which strategy its evaluators prefer; a small
//! `lambda_b` only keeps them finite when the training orders are
//! separable (one strategy always first). The objective is strictly convex
//! for `lambda, lambda_b > 0`, so the fit is Newton's method with a backtracking line
//! search from the centre: deterministic, no seed, a few tens of
//! iterations of an `(M + K)`-square system; stagewise updating has nothing
//! to choose between here (every snapshot would lie on the path to the
//! one optimum), so the regulariser is `lambda` alone.
//!
//! [`LinearUtility::to_model`] writes the utility as a [`PreferenceModel`]
//! with no hidden layer (`K * M` inputs, `K` outputs, the weights `-a w` on
//! each strategy's own block and 0 elsewhere, biases `c - a b_k`), its
//! outputs mapped onto the rank scale by the least-squares `a > 0`, `c`:
//! the model file, the assistant, the calibration and
//! [`crate::OperatorAdapter`] work on it unchanged, and one prediction is a
//! `K x KM` product, cheaper than the network's.

use serde::{Deserialize, Serialize};

use crate::dataset::RankingDataset;
use crate::error::{ModelError, Result, invalid};
use crate::model::{PreferenceModel, rank_scale};
use crate::network::{Architecture, Network};
use crate::normaliser::Normaliser;

/// Settings of a [`LinearUtility`] fit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearConfig {
    /// L2 strength `lambda` (per example: the likelihood is a mean).
    /// Default 0.01.
    pub l2: f64,
    /// L2 strength `lambda_b` of the strategy biases (per example; default
    /// `1e-4`, module docs). Absent in files written before it: that
    /// default.
    #[serde(default = "default_bias_l2")]
    pub bias_l2: f64,
    /// Newton iterations at most (default 100).
    pub max_iterations: usize,
    /// Stop when the gradient's largest component is below this (default
    /// `1e-10`).
    pub tolerance: f64,
}

fn default_bias_l2() -> f64 {
    1e-4
}

impl Default for LinearConfig {
    fn default() -> Self {
        Self {
            l2: 0.01,
            bias_l2: default_bias_l2(),
            max_iterations: 100,
            tolerance: 1e-10,
        }
    }
}

impl LinearConfig {
    /// Sets [`LinearConfig::l2`].
    pub fn l2(mut self, l2: f64) -> Self {
        self.l2 = l2;
        self
    }

    /// Sets [`LinearConfig::bias_l2`].
    pub fn bias_l2(mut self, bias_l2: f64) -> Self {
        self.bias_l2 = bias_l2;
        self
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if !(self.l2.is_finite() && self.l2 > 0.0) {
            return Err(invalid(
                "l2",
                format!("{} is not positive (the fit needs lambda > 0)", self.l2),
            ));
        }
        if !(self.bias_l2.is_finite() && self.bias_l2 > 0.0) {
            return Err(invalid(
                "bias_l2",
                format!(
                    "{} is not positive (the fit needs lambda_b > 0)",
                    self.bias_l2
                ),
            ));
        }
        if self.max_iterations == 0 {
            return Err(invalid("max_iterations", "must be at least 1"));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(invalid(
                "tolerance",
                format!("{} is not positive", self.tolerance),
            ));
        }
        Ok(())
    }
}

/// A fitted linear utility `u_k = w · z_k + b_k` (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearUtility {
    /// The shared feature weights `w`, one per feature (on normalised
    /// features; a higher utility is more preferred).
    pub weights: Vec<f64>,
    /// The strategy biases `b_k`.
    pub biases: Vec<f64>,
    /// The normaliser applied to the features before `w`.
    pub normaliser: Normaliser,
}

/// The examples of a fit in the form the objective needs.
struct Prepared {
    k: usize,
    m: usize,
    /// `n x K x M` normalised features.
    z: Vec<f64>,
    /// `n x K`: the strategy at each place of the true order.
    order: Vec<usize>,
    n: usize,
}

impl Prepared {
    fn new(data: &RankingDataset, indices: &[usize], normaliser: &Normaliser) -> Result<Self> {
        let (k, m) = (data.strategies(), data.features());
        if indices.is_empty() {
            return Err(ModelError::EmptySet { part: "linear fit" });
        }
        if !normaliser.fits(k, m) {
            return Err(ModelError::ShapeMismatch {
                what: "normaliser parameters (M or K x M)",
                expected: m,
                found: normaliser.len(),
            });
        }
        let mut z = Vec::with_capacity(indices.len() * k * m);
        let mut order = vec![0; indices.len() * k];
        for (r, &i) in indices.iter().enumerate() {
            let (Some(f), Some(rank)) = (data.example_features(i), data.rank(i)) else {
                return Err(ModelError::IndexOutOfRange {
                    index: i,
                    len: data.len(),
                });
            };
            let mut x = f.to_vec();
            normaliser.apply(&mut x);
            z.extend_from_slice(&x);
            for (s, &p) in rank.iter().enumerate() {
                order[r * k + p as usize - 1] = s;
            }
        }
        Ok(Self {
            k,
            m,
            z,
            order,
            n: indices.len(),
        })
    }

    fn dim(&self) -> usize {
        self.m + self.k
    }
}

/// Mean negative log-likelihood plus the penalty at `theta = (w, b)`, and
/// optionally its gradient and Hessian (row-major `P x P`, `P = M + K`).
fn objective(
    p: &Prepared,
    theta: &[f64],
    centre: &[f64],
    (l2, bias_l2): (f64, f64),
    mut grad: Option<&mut [f64]>,
    mut hess: Option<&mut [f64]>,
) -> f64 {
    let (k, m, dim) = (p.k, p.m, p.dim());
    let (w, b) = theta.split_at(m);
    let inv_n = 1.0 / p.n as f64;
    if let Some(g) = grad.as_deref_mut() {
        g.fill(0.0);
    }
    if let Some(h) = hess.as_deref_mut() {
        h.fill(0.0);
    }
    let mut u = vec![0.0; k];
    let mut e = vec![0.0; k];
    // phi of strategy s: [z_s, e_s]; mean phi of the suffix set
    let mut mean_phi = vec![0.0; dim];
    let mut loss = 0.0;
    for i in 0..p.n {
        let zi = &p.z[i * k * m..(i + 1) * k * m];
        for (s, us) in u.iter_mut().enumerate() {
            let zs = &zi[s * m..(s + 1) * m];
            *us = zs.iter().zip(w).map(|(a, c)| a * c).sum::<f64>() + b[s];
        }
        let order = &p.order[i * k..(i + 1) * k];
        let top = u.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        for (es, us) in e.iter_mut().zip(&u) {
            *es = (us - top).exp();
        }
        for place in 0..k {
            let suffix = &order[place..];
            let total: f64 = suffix.iter().map(|&s| e[s]).sum();
            let chosen = order[place];
            loss += top + total.ln() - u[chosen];
            if grad.is_none() && hess.is_none() {
                continue;
            }
            // mean phi under the softmax of the suffix set
            mean_phi.fill(0.0);
            for &s in suffix {
                let pr = e[s] / total;
                let zs = &zi[s * m..(s + 1) * m];
                for (mp, v) in mean_phi[..m].iter_mut().zip(zs) {
                    *mp += pr * v;
                }
                mean_phi[m + s] += pr;
            }
            if let Some(g) = grad.as_deref_mut() {
                for (gj, mp) in g.iter_mut().zip(&mean_phi) {
                    *gj += mp * inv_n;
                }
                let zc = &zi[chosen * m..(chosen + 1) * m];
                for (gj, v) in g[..m].iter_mut().zip(zc) {
                    *gj -= v * inv_n;
                }
                g[m + chosen] -= inv_n;
            }
            if let Some(h) = hess.as_deref_mut() {
                // sum_s pr_s phi_s phi_s^T - mean mean^T
                for &s in suffix {
                    let pr = e[s] / total * inv_n;
                    let zs = &zi[s * m..(s + 1) * m];
                    let phi = |j: usize| {
                        if j < m {
                            zs[j]
                        } else if j - m == s {
                            1.0
                        } else {
                            0.0
                        }
                    };
                    for a in 0..dim {
                        let pa = phi(a);
                        if pa == 0.0 {
                            continue;
                        }
                        for c in 0..dim {
                            h[a * dim + c] += pr * pa * phi(c);
                        }
                    }
                }
                for a in 0..dim {
                    for c in 0..dim {
                        h[a * dim + c] -= mean_phi[a] * mean_phi[c] * inv_n;
                    }
                }
            }
        }
    }
    let mut penalty = 0.0;
    for (j, (t, c)) in theta.iter().zip(centre).enumerate() {
        let l = if j < m { l2 } else { bias_l2 };
        penalty += 0.5 * l * (t - c) * (t - c);
        if let Some(g) = grad.as_deref_mut() {
            g[j] += l * (t - c);
        }
        if let Some(h) = hess.as_deref_mut() {
            h[j * dim + j] += l;
        }
    }
    loss * inv_n + penalty
}

/// Solves `a x = g` for a symmetric positive definite `a` (row-major
/// `n x n`) by Cholesky; `None` if `a` is not positive definite.
fn cholesky_solve(a: &[f64], g: &[f64]) -> Option<Vec<f64>> {
    let n = g.len();
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for c in 0..j {
                s -= l[i * n + c] * l[j * n + c];
            }
            if i == j {
                if !(s > 0.0 && s.is_finite()) {
                    return None;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        let s: f64 = (0..i).map(|c| l[i * n + c] * y[c]).sum();
        y[i] = (g[i] - s) / l[i * n + i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|c| l[c * n + i] * x[c]).sum();
        x[i] = (y[i] - s) / l[i * n + i];
    }
    Some(x)
}

impl LinearUtility {
    /// Fits the utility to the examples `indices` of `data` with a
    /// normaliser fitted on those examples, penalised toward zero.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`], [`ModelError::EmptySet`],
    /// [`ModelError::IndexOutOfRange`], [`ModelError::Diverged`] if the
    /// objective stops being finite.
    pub fn fit(data: &RankingDataset, indices: &[usize], config: &LinearConfig) -> Result<Self> {
        config.validate()?;
        let normaliser = Normaliser::fit(&data.subset(indices)?)?;
        let centre = Self {
            weights: vec![0.0; data.features()],
            biases: vec![0.0; data.strategies()],
            normaliser,
        };
        centre.refit(data, indices, config)
    }

    /// Fits the utility to the examples `indices` of `data`, penalised
    /// toward `self` and starting there, with `self`'s normaliser (the
    /// refining of a transferred model on the target hand: the source
    /// hand's knowledge is the prior).
    ///
    /// # Errors
    /// As [`LinearUtility::fit`], and [`ModelError::ShapeMismatch`] if
    /// `self` does not fit `data`'s `K` and `M`.
    pub fn refit(
        &self,
        data: &RankingDataset,
        indices: &[usize],
        config: &LinearConfig,
    ) -> Result<Self> {
        config.validate()?;
        self.check(data.strategies(), data.features())?;
        let p = Prepared::new(data, indices, &self.normaliser)?;
        let centre = self.parameters();
        let dim = p.dim();
        let mut theta = centre.clone();
        let mut g = vec![0.0; dim];
        let mut h = vec![0.0; dim * dim];
        let penalty = (config.l2, config.bias_l2);
        let with_derivatives = |theta: &[f64], g: &mut [f64], h: &mut [f64]| {
            objective(&p, theta, &centre, penalty, Some(g), Some(h))
        };
        let mut f = with_derivatives(&theta, &mut g, &mut h);
        for iteration in 1..=config.max_iterations {
            if !f.is_finite() {
                return Err(ModelError::Diverged { iteration, loss: f });
            }
            if g.iter().fold(0.0f64, |a, v| a.max(v.abs())) < config.tolerance {
                break;
            }
            // The Hessian is positive definite (lambda > 0); fall back to
            // the gradient if rounding says otherwise.
            let step = cholesky_solve(&h, &g).unwrap_or_else(|| g.clone());
            let slope: f64 = step.iter().zip(&g).map(|(s, v)| s * v).sum();
            let mut t = 1.0;
            let mut accepted = false;
            let mut trial = theta.clone();
            for _ in 0..40 {
                for ((x, th), s) in trial.iter_mut().zip(&theta).zip(&step) {
                    *x = th - t * s;
                }
                let ft = objective(&p, &trial, &centre, penalty, None, None);
                if ft.is_finite() && ft <= f - 1e-4 * t * slope {
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            if !accepted {
                // no decrease left at rounding level: the optimum
                break;
            }
            theta.clone_from(&trial);
            f = with_derivatives(&theta, &mut g, &mut h);
        }
        let (w, b) = theta.split_at(p.m);
        Ok(Self {
            weights: w.to_vec(),
            biases: b.to_vec(),
            normaliser: self.normaliser.clone(),
        })
    }

    fn check(&self, strategies: usize, features: usize) -> Result<()> {
        if self.biases.len() != strategies {
            return Err(ModelError::ShapeMismatch {
                what: "strategy biases (K)",
                expected: strategies,
                found: self.biases.len(),
            });
        }
        if self.weights.len() != features {
            return Err(ModelError::ShapeMismatch {
                what: "feature weights (M)",
                expected: features,
                found: self.weights.len(),
            });
        }
        if !self.normaliser.fits(strategies, features) {
            return Err(ModelError::ShapeMismatch {
                what: "normaliser parameters (M or K x M)",
                expected: features,
                found: self.normaliser.len(),
            });
        }
        Ok(())
    }

    /// `(w, b)` flat: the `M` weights then the `K` biases.
    pub fn parameters(&self) -> Vec<f64> {
        self.weights.iter().chain(&self.biases).copied().collect()
    }

    /// `K`.
    pub fn strategies(&self) -> usize {
        self.biases.len()
    }

    /// `M`.
    pub fn features(&self) -> usize {
        self.weights.len()
    }

    /// The utilities of one command's flattened `K x M` raw features.
    ///
    /// # Errors
    /// [`ModelError::FeatureCount`], [`ModelError::NonFiniteFeature`].
    pub fn utilities(&self, features: &[f64]) -> Result<Vec<f64>> {
        let (k, m) = (self.strategies(), self.features());
        if features.len() != k * m {
            return Err(ModelError::FeatureCount {
                example: 0,
                expected: k * m,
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
        let mut z = features.to_vec();
        self.normaliser.apply(&mut z);
        Ok((0..k)
            .map(|s| {
                z[s * m..(s + 1) * m]
                    .iter()
                    .zip(&self.weights)
                    .map(|(a, c)| a * c)
                    .sum::<f64>()
                    + self.biases[s]
            })
            .collect())
    }

    /// The penalised objective of the examples `indices` (the mean negative
    /// log-likelihood plus `config`'s penalties toward `centre`), its
    /// gradient and its Hessian (row-major) in [`LinearUtility::parameters`]'
    /// layout (for checks against finite differences).
    ///
    /// # Errors
    /// As [`LinearUtility::refit`].
    pub fn likelihood_and_gradient(
        &self,
        data: &RankingDataset,
        indices: &[usize],
        config: &LinearConfig,
        centre: &[f64],
    ) -> Result<(f64, Vec<f64>, Vec<f64>)> {
        self.check(data.strategies(), data.features())?;
        let p = Prepared::new(data, indices, &self.normaliser)?;
        let dim = p.dim();
        if centre.len() != dim {
            return Err(ModelError::ShapeMismatch {
                what: "penalty centre (M + K)",
                expected: dim,
                found: centre.len(),
            });
        }
        let mut g = vec![0.0; dim];
        let mut h = vec![0.0; dim * dim];
        let f = objective(
            &p,
            &self.parameters(),
            centre,
            (config.l2, config.bias_l2),
            Some(&mut g),
            Some(&mut h),
        );
        Ok((f, g, h))
    }

    /// The utility as a [`PreferenceModel`] with no hidden layer whose
    /// outputs are `c - a u_k`, with `a > 0` and `c` the least-squares map of
    /// the utilities of the examples `indices` onto their ranks (module
    /// docs); the order it predicts is the utility's, highest first.
    ///
    /// # Errors
    /// As [`LinearUtility::refit`].
    pub fn to_model(&self, data: &RankingDataset, indices: &[usize]) -> Result<PreferenceModel> {
        self.check(data.strategies(), data.features())?;
        let mut us = Vec::with_capacity(indices.len() * self.strategies());
        let mut rs = Vec::with_capacity(us.capacity());
        for &i in indices {
            let (Some(f), Some(r)) = (data.example_features(i), data.rank(i)) else {
                return Err(ModelError::IndexOutOfRange {
                    index: i,
                    len: data.len(),
                });
            };
            us.extend(self.utilities(f)?);
            rs.extend(r.iter().map(|&v| v as f64));
        }
        // ranks ~ c + beta u; a = -beta
        let (a, c) = rank_scale(&us, &rs, -1.0);
        self.to_model_scaled(a, c)
    }

    /// The utility as a [`PreferenceModel`] with outputs `c - a u_k`.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] (`scale`) unless `a` is positive and
    /// both are finite.
    pub fn to_model_scaled(&self, a: f64, c: f64) -> Result<PreferenceModel> {
        if !(a.is_finite() && a > 0.0 && c.is_finite()) {
            return Err(invalid(
                "scale",
                format!("a = {a}, c = {c}: a must be positive and both finite"),
            ));
        }
        let (k, m) = (self.strategies(), self.features());
        let arch = Architecture::new(k * m, Vec::new(), k)?;
        // column-major K x KM weights, then the K biases
        let mut params = vec![0.0; k * m * k + k];
        for s in 0..k {
            for (j, w) in self.weights.iter().enumerate() {
                let input = s * m + j;
                params[input * k + s] = -a * w;
            }
            params[k * m * k + s] = c - a * self.biases[s];
        }
        let network = Network::from_parameters(arch, params)?;
        PreferenceModel::from_network(k, m, network, Some(self.normaliser.clone()))
    }

    /// Reads the utility back from a model made by
    /// [`LinearUtility::to_model`]: no hidden layer, each strategy's output
    /// depending on its own features only, through one weight vector
    /// shared by every strategy (to `1e-9` relative). The utility comes
    /// back up to the positive factor `a` and the additive constant `c` of
    /// the rank scale (`a w`, `a b - c`), which predict the same orders;
    /// `None` for any other model.
    pub fn from_model(model: &PreferenceModel) -> Option<Self> {
        let (k, m) = (model.strategies(), model.features());
        let net = model.network();
        if !net.architecture().hidden.is_empty() {
            return None;
        }
        let layer = net.layer(0)?;
        let w0: Vec<f64> = (0..m).map(|j| layer.weights[(0, j)]).collect();
        let size = w0.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let tol = 1e-9 * size.max(1e-300);
        for s in 0..k {
            for input in 0..k * m {
                let v = layer.weights[(s, input)];
                let want = if input / m == s { w0[input % m] } else { 0.0 };
                if (v - want).abs() > tol {
                    return None;
                }
            }
        }
        let normaliser = model
            .normaliser()
            .cloned()
            .or_else(|| Normaliser::identity(m).ok())?;
        Some(Self {
            weights: w0.iter().map(|v| -v).collect(),
            biases: layer.bias.iter().map(|v| -v).collect(),
            normaliser,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::LinearUtilityProblem;

    fn data(n: usize, seed: u64) -> RankingDataset {
        LinearUtilityProblem::default()
            .examples(n)
            .noise(0.5)
            .generate(seed)
            .unwrap()
    }

    /// Central finite differences of the objective (likelihood + penalty
    /// toward a non-zero centre) against the analytic gradient, and of the
    /// gradient against the analytic Hessian, at random parameters.
    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        use rand::{RngExt, SeedableRng};
        for seed in 0..4 {
            let d = data(60, seed);
            let idx: Vec<usize> = (0..d.len()).collect();
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
            let mut u = LinearUtility::fit(&d, &idx, &LinearConfig::default()).unwrap();
            for v in u.weights.iter_mut().chain(u.biases.iter_mut()) {
                *v += rng.random_range(-1.0..1.0);
            }
            let centre: Vec<f64> = (0..8).map(|_| rng.random_range(-0.5..0.5)).collect();
            let l2 = LinearConfig::default().l2(0.3).bias_l2(0.07);
            let (_, g, h) = u.likelihood_and_gradient(&d, &idx, &l2, &centre).unwrap();
            let theta = u.parameters();
            let at = |t: &[f64]| {
                let mut v = u.clone();
                v.weights.copy_from_slice(&t[..5]);
                v.biases.copy_from_slice(&t[5..]);
                v.likelihood_and_gradient(&d, &idx, &l2, &centre).unwrap()
            };
            let eps = 1e-5;
            for j in 0..theta.len() {
                let mut tp = theta.clone();
                let mut tm = theta.clone();
                tp[j] += eps;
                tm[j] -= eps;
                let (fp, gp, _) = at(&tp);
                let (fm, gm, _) = at(&tm);
                let fd = (fp - fm) / (2.0 * eps);
                assert!(
                    (fd - g[j]).abs() < 1e-7 * (1.0 + fd.abs()),
                    "seed {seed} parameter {j}: fd {fd} vs analytic {}",
                    g[j]
                );
                for c in 0..theta.len() {
                    let fdh = (gp[c] - gm[c]) / (2.0 * eps);
                    let an = h[c * theta.len() + j];
                    assert!(
                        (fdh - an).abs() < 1e-6 * (1.0 + fdh.abs()),
                        "seed {seed} hessian ({c}, {j}): fd {fdh} vs analytic {an}"
                    );
                }
            }
        }
    }

    /// The fit reaches a stationary point of the penalised objective, the
    /// model it writes predicts the utility's order, and it reads back.
    #[test]
    fn fit_is_stationary_and_the_model_ranks_as_the_utility() {
        let d = data(400, 3);
        let idx: Vec<usize> = (0..300).collect();
        let cfg = LinearConfig::default().l2(0.05);
        let u = LinearUtility::fit(&d, &idx, &cfg).unwrap();
        let (_, g, _) = u
            .likelihood_and_gradient(&d, &idx, &cfg, &[0.0; 8])
            .unwrap();
        assert!(g.iter().all(|v| v.abs() < 1e-9), "{g:?}");
        let model = u.to_model(&d, &idx).unwrap();
        for i in 300..400 {
            let f = d.example_features(i).unwrap();
            let ut = u.utilities(f).unwrap();
            let out = model.outputs(f).unwrap();
            for s in 0..3 {
                for t in 0..3 {
                    if ut[s] > ut[t] + 1e-9 {
                        assert!(out[s] < out[t], "example {i}");
                    }
                }
            }
        }
        let test: Vec<usize> = (300..400).collect();
        let acc = model.evaluate(&d.subset(&test).unwrap()).unwrap().accuracy;
        assert!(acc > 0.6, "held-out accuracy {acc}");
        let back = LinearUtility::from_model(&model).unwrap();
        let a = back.weights[0] / u.weights[0];
        assert!(a > 0.0);
        for (x, y) in back.weights.iter().zip(&u.weights) {
            assert!(
                (x / a - y).abs() < 1e-9 * (1.0 + y.abs()),
                "{x} / {a} vs {y}"
            );
        }
        // a network with a hidden layer is not a linear utility
        let net = PreferenceModel::new(3, 5, &[4], 1).unwrap();
        assert!(LinearUtility::from_model(&net).is_none());
        assert!(LinearUtility::fit(&d, &idx, &LinearConfig::default().l2(0.0)).is_err());
        assert!(LinearUtility::fit(&d, &[], &cfg).is_err());
    }

    /// A stronger penalty shrinks the weights; refitting toward a centre
    /// with a huge penalty stays at the centre.
    #[test]
    fn the_penalty_shrinks_toward_its_centre() {
        let d = data(200, 5);
        let idx: Vec<usize> = (0..d.len()).collect();
        let norm = |u: &LinearUtility| u.weights.iter().map(|v| v * v).sum::<f64>().sqrt();
        let weak = LinearUtility::fit(&d, &idx, &LinearConfig::default().l2(0.001)).unwrap();
        let strong = LinearUtility::fit(&d, &idx, &LinearConfig::default().l2(1.0)).unwrap();
        assert!(
            norm(&strong) < 0.8 * norm(&weak),
            "{} vs {}",
            norm(&strong),
            norm(&weak)
        );
        let pinned = weak
            .refit(
                &d,
                &idx[..50],
                &LinearConfig::default().l2(1e6).bias_l2(1e6),
            )
            .unwrap();
        for (a, b) in pinned.parameters().iter().zip(weak.parameters()) {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
    }

    /// A strong penalty on the weights leaves the biases free to say which
    /// strategy the evaluators prefer: strategy 0 first in 80 % of the
    /// orders whatever the features gives `b_0 - b_k` near `ln 8` (its
    /// Plackett-Luce first-place odds against two equal others) under a
    /// weight penalty of 1, but not when the biases share that penalty.
    #[test]
    fn a_strong_weight_penalty_keeps_the_strategy_biases() {
        use crate::dataset::GroupKey;
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let mut d = RankingDataset::new(3, 2).unwrap();
        for i in 0..400u32 {
            let f: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
            let first = if rng.random::<f64>() < 0.8 {
                0
            } else {
                1 + i % 2
            };
            let rank = match first {
                0 => [1, 2 + i % 2, 3 - i % 2],
                1 => [2, 1, 3],
                _ => [2, 3, 1],
            };
            d.push(&f, &rank, GroupKey::new(0, i % 18, i % 20)).unwrap();
        }
        let idx: Vec<usize> = (0..d.len()).collect();
        let free = LinearUtility::fit(&d, &idx, &LinearConfig::default().l2(1.0)).unwrap();
        let shared =
            LinearUtility::fit(&d, &idx, &LinearConfig::default().l2(1.0).bias_l2(1.0)).unwrap();
        let gap = |u: &LinearUtility| u.biases[0] - 0.5 * (u.biases[1] + u.biases[2]);
        assert!(
            (gap(&free) - 8f64.ln()).abs() < 0.4,
            "free biases: gap {} vs ln 8",
            gap(&free)
        );
        assert!(
            gap(&shared) < 0.5 * gap(&free),
            "{} vs {}",
            gap(&shared),
            gap(&free)
        );
        assert!(
            free.weights.iter().all(|w| w.abs() < 0.2),
            "{:?}",
            free.weights
        );
        assert!(LinearConfig::default().bias_l2(0.0).validate().is_err());
        let old: LinearConfig =
            serde_json::from_str(r#"{"l2":0.1,"max_iterations":100,"tolerance":1e-10}"#).unwrap();
        assert_eq!(old.bias_l2, 1e-4);
    }
}
