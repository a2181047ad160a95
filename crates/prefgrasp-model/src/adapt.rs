//! Adapting a population model to one operator from a handful of their
//! rankings: [`OperatorAdapter`].
//!
//! The paper learns one model for a population of evaluators. One operator
//! differs from the population (their personal weights, their habits); with
//! three to twenty of their rankings a network of a few hundred weights
//! cannot be retrained without forgetting what the population taught it.
//! The adapter leaves the network alone and learns a small **residual** on
//! top of its outputs, by Bayesian linear regression with a Gaussian prior
//! centred on zero (no correction):
//!
//! ```text
//! adapted_k = f_k(x) + phi_k · w           w ~ N(0, diag(tau^2)),  r_k - f_k(x) = phi_k · w + N(0, sigma^2)
//! phi_k     = [x_k, e_k,  c_1 x_k, c_1 e_k,  ...,  c_C x_k, c_C e_k,  f_k(x)]   (centred over the K strategies)
//! ```
//!
//! - `x_k` is strategy `k`'s row of the **normalised** features (the model's
//!   own normaliser), `e_k` the indicator of strategy `k` (an attitude to the
//!   strategy beyond its features), `c` an optional context vector (in the
//!   facade: the inferred task intent, so the correction can differ per
//!   task). The last entry, the population output itself, lets the
//!   operator's rankings say how far to trust the population's order (a
//!   weight of -1 would cancel it).
//! - The target is the operator's rank minus the population output, both on
//!   the rank scale the network is trained on (1 = most preferred).
//! - `phi` and the target are centred over the strategies of each command:
//!   a constant added to every output does not change a ranking.
//! - The shared part has prior standard deviation
//!   [`AdaptConfig::prior_sd`], each context part
//!   [`AdaptConfig::context_prior_sd`]; [`AdaptConfig::noise_sd`] is the
//!   operator's own inconsistency. With no rankings the posterior mean is 0
//!   and the adapted model *is* the population model; each ranking moves it
//!   only as far as the evidence carries against the prior, so commands the
//!   operator never ranked keep the population's answer unless the
//!   operator's rankings say their weights differ.
//!
//! One update is a rank-`K` addition to the `P x P` precision (`P = (M + K)
//! (1 + C) + 1`, 33 for the built-in 3 strategies, 5 features and 3 tasks) and a
//! Cholesky solve: a few microseconds.
//!
//! Which command to ask about next ([`QueryRule`]): the posterior also
//! gives the uncertainty of every score difference, so the adapter can
//! choose, from a pool, the command whose ranking is expected to teach it
//! most.

use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result, invalid};
use crate::metrics::predicted_ranks;
use crate::model::{PreferenceModel, Ranking};

/// Settings of an [`OperatorAdapter`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdaptConfig {
    /// Prior standard deviation of the shared residual weights (rank units
    /// per normalised feature unit). Default 0.3.
    pub prior_sd: f64,
    /// Prior standard deviation of each context's own residual weights.
    /// Default 0.6 (the defaults were chosen on simulated individual
    /// evaluators of seeds 101-102, not on the reported curve's seeds).
    pub context_prior_sd: f64,
    /// Standard deviation of the operator's inconsistency on the rank
    /// scale. Default 1.0.
    pub noise_sd: f64,
    /// How many rankings are kept; the oldest is dropped beyond (default 500).
    pub max_rankings: usize,
}

impl Default for AdaptConfig {
    fn default() -> Self {
        Self {
            prior_sd: 0.3,
            context_prior_sd: 0.6,
            noise_sd: 1.0,
            max_rankings: 500,
        }
    }
}

impl AdaptConfig {
    /// Checks every setting.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("prior_sd", self.prior_sd),
            ("context_prior_sd", self.context_prior_sd),
            ("noise_sd", self.noise_sd),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(field, format!("{v} is not a positive number")));
            }
        }
        if self.max_rankings == 0 {
            return Err(invalid("max_rankings", "must be at least 1"));
        }
        Ok(())
    }
}

/// How [`OperatorAdapter::choose_query`] picks the next command to ask about.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QueryRule {
    /// The command whose predicted order is least certain: the largest
    /// expected number of adjacent pairs (in the adapted order) that the
    /// posterior says are the wrong way round, `sum Phi(-|m| / s)` over the
    /// adjacent pairs' mean score gaps `m` and posterior standard deviations
    /// `s` (uncertainty sampling).
    #[default]
    Uncertainty,
    /// The command whose ranking would shrink the posterior most: the
    /// largest `log det(I + Phi S Phi^T / sigma^2)` over its `K` centred rows
    /// (D-optimal design; ignores the current scores).
    Information,
    /// The command with the smallest gap between the adapted model's best
    /// and second-best scores.
    SmallestMargin,
}

/// One ranking the adapter learned from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// The command's raw (unnormalised) `K x M` features, row-major.
    pub features: Vec<f64>,
    /// The context (empty when the adapter has none).
    pub context: Vec<f64>,
    /// The operator's rank of each strategy (1 = most preferred).
    pub rank: Vec<u32>,
}

/// A per-operator correction of a [`PreferenceModel`] learned from the
/// operator's rankings (see the module docs for the model).
///
/// Every method that takes a ranking validates it completely before
/// changing anything: on error the adapter is unchanged.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatorAdapter {
    strategies: usize,
    features: usize,
    contexts: usize,
    config: AdaptConfig,
    observations: Vec<Observation>,
    /// Posterior precision `A` (`P x P`, row-major).
    precision: Vec<f64>,
    /// `Phi^T y / sigma^2`.
    rhs: Vec<f64>,
    /// Cholesky factor of `A` (lower, row-major).
    chol: Vec<f64>,
    /// Posterior mean of the residual weights.
    mean: Vec<f64>,
}

impl OperatorAdapter {
    /// An adapter with no rankings for a model of `strategies x features`
    /// inputs and a context of `contexts` values (0 for none).
    ///
    /// # Errors
    /// [`ModelError::BadShape`] for fewer than 2 strategies or no feature,
    /// [`ModelError::InvalidConfig`] for bad settings.
    pub fn new(
        strategies: usize,
        features: usize,
        contexts: usize,
        config: AdaptConfig,
    ) -> Result<Self> {
        if strategies < 2 || features == 0 {
            return Err(ModelError::BadShape {
                strategies,
                features,
            });
        }
        config.validate()?;
        let p = (features + strategies) * (1 + contexts) + 1;
        let mut a = Self {
            strategies,
            features,
            contexts,
            config,
            observations: Vec::new(),
            precision: vec![0.0; p * p],
            rhs: vec![0.0; p],
            chol: vec![0.0; p * p],
            mean: vec![0.0; p],
        };
        a.rebuild();
        Ok(a)
    }

    /// An adapter for `model` (its strategies and features).
    ///
    /// # Errors
    /// As [`OperatorAdapter::new`].
    pub fn for_model(
        model: &PreferenceModel,
        contexts: usize,
        config: AdaptConfig,
    ) -> Result<Self> {
        Self::new(model.strategies(), model.features(), contexts, config)
    }

    /// The settings.
    pub fn config(&self) -> &AdaptConfig {
        &self.config
    }

    /// Number of strategies `K`.
    pub fn strategies(&self) -> usize {
        self.strategies
    }

    /// Number of features per strategy `M`.
    pub fn features(&self) -> usize {
        self.features
    }

    /// Length of the context vector `C`.
    pub fn contexts(&self) -> usize {
        self.contexts
    }

    /// Number of residual weights `P = (M + K)(1 + C) + 1`.
    pub fn parameter_count(&self) -> usize {
        self.rhs.len()
    }

    /// The rankings learned from, oldest first.
    pub fn observations(&self) -> &[Observation] {
        &self.observations
    }

    /// Number of rankings learned from.
    pub fn len(&self) -> usize {
        self.observations.len()
    }

    /// Whether the adapter has learned nothing (it is then the population model).
    pub fn is_empty(&self) -> bool {
        self.observations.is_empty()
    }

    /// The posterior mean of the residual weights.
    pub fn weights(&self) -> &[f64] {
        &self.mean
    }

    /// Forgets every ranking.
    pub fn clear(&mut self) {
        self.observations.clear();
        self.rebuild();
    }

    /// Learns from one ranking of a command's proposals: `features` are the
    /// command's raw `K x M` features, `context` its context (length `C`),
    /// `rank` the operator's rank of each strategy (1 = most preferred).
    ///
    /// # Errors
    /// [`ModelError::FeatureCount`] / [`ModelError::NonFiniteFeature`] for
    /// bad features, [`ModelError::ShapeMismatch`] for a context of another
    /// length or a model of another shape, [`ModelError::NonFiniteFeature`]
    /// (index `K * M + j`) for a non-finite context value `j`,
    /// [`ModelError::RankLength`] / [`ModelError::NotAPermutation`] for a
    /// bad rank. On error the adapter is unchanged.
    pub fn observe(
        &mut self,
        model: &PreferenceModel,
        features: &[f64],
        context: &[f64],
        rank: &[u32],
    ) -> Result<()> {
        self.check_model(model)?;
        self.check_input(features, context)?;
        check_rank(rank, self.strategies)?;
        let outputs = model.outputs(features)?;
        let x = normalised(model, features);
        // At the cap the oldest ranking leaves: its outputs are computed
        // before anything changes (kept rankings were validated on entry).
        let oldest = if self.observations.len() >= self.config.max_rankings {
            match self.observations.first() {
                Some(o) => Some((normalised(model, &o.features), model.outputs(&o.features)?)),
                None => None,
            }
        } else {
            None
        };
        self.accumulate(&x, context, &outputs, rank, 1.0);
        self.observations.push(Observation {
            features: features.to_vec(),
            context: context.to_vec(),
            rank: rank.to_vec(),
        });
        if let Some((xo, fo)) = oldest {
            let o = self.observations.remove(0);
            // Downdate: remove its term from the precision and right-hand side.
            self.accumulate(&xo, &o.context, &fo, &o.rank, -1.0);
        }
        self.solve();
        Ok(())
    }

    /// Recomputes the posterior from the kept rankings against `model` (e.g.
    /// after loading them, or when the population model changed).
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`] for a model of another shape, and the
    /// validation errors of [`OperatorAdapter::observe`] for a bad kept
    /// ranking (the adapter is then unchanged).
    pub fn refit(&mut self, model: &PreferenceModel) -> Result<()> {
        self.check_model(model)?;
        let mut fresh = Self::new(self.strategies, self.features, self.contexts, self.config)?;
        for o in &self.observations {
            fresh.check_input(&o.features, &o.context)?;
            check_rank(&o.rank, self.strategies)?;
            let outputs = model.outputs(&o.features)?;
            let x = normalised(model, &o.features);
            fresh.accumulate(&x, &o.context, &outputs, &o.rank, 1.0);
        }
        fresh.solve();
        fresh.observations = std::mem::take(&mut self.observations);
        *self = fresh;
        Ok(())
    }

    /// An adapter learned from `observations` against `model`.
    ///
    /// # Errors
    /// As [`OperatorAdapter::new`] and [`OperatorAdapter::refit`].
    pub fn from_observations(
        model: &PreferenceModel,
        contexts: usize,
        config: AdaptConfig,
        observations: Vec<Observation>,
    ) -> Result<Self> {
        let mut a = Self::for_model(model, contexts, config)?;
        a.observations = observations;
        if a.observations.len() > config.max_rankings {
            let drop = a.observations.len() - config.max_rankings;
            a.observations.drain(..drop);
        }
        a.refit(model)?;
        Ok(a)
    }

    /// The residual `phi_k · w` of each strategy (centred over strategies).
    ///
    /// # Errors
    /// As the input checks of [`OperatorAdapter::observe`].
    pub fn residual(
        &self,
        model: &PreferenceModel,
        features: &[f64],
        context: &[f64],
    ) -> Result<Vec<f64>> {
        self.check_model(model)?;
        self.check_input(features, context)?;
        let x = normalised(model, features);
        let f = model.outputs(features)?;
        let mut out = vec![0.0; self.strategies];
        self.residual_into(&x, context, &f, &mut out);
        Ok(out)
    }

    /// Adds the residual to `outputs` (the model's outputs for `features`)
    /// in place: allocation-free apart from the normalised copy of the
    /// features, for the control loop.
    ///
    /// # Errors
    /// As [`OperatorAdapter::residual`], and [`ModelError::ShapeMismatch`]
    /// if `outputs` does not have `K` values.
    pub fn adjust(
        &self,
        model: &PreferenceModel,
        features: &[f64],
        context: &[f64],
        outputs: &mut [f64],
    ) -> Result<()> {
        if outputs.len() != self.strategies {
            return Err(ModelError::ShapeMismatch {
                what: "outputs (K)",
                expected: self.strategies,
                found: outputs.len(),
            });
        }
        self.check_model(model)?;
        self.check_input(features, context)?;
        if self.observations.is_empty() {
            return Ok(());
        }
        let x = normalised(model, features);
        let f = outputs.to_vec();
        let mut r = vec![0.0; self.strategies];
        self.residual_into(&x, context, &f, &mut r);
        for (o, r) in outputs.iter_mut().zip(r) {
            *o += r;
        }
        Ok(())
    }

    /// The adapted outputs and ranking of a command.
    ///
    /// # Errors
    /// As [`OperatorAdapter::residual`].
    pub fn rank(
        &self,
        model: &PreferenceModel,
        features: &[f64],
        context: &[f64],
    ) -> Result<Ranking> {
        let mut outputs = model.outputs(features)?;
        self.adjust(model, features, context, &mut outputs)?;
        let ranks = predicted_ranks(&outputs);
        Ok(Ranking { outputs, ranks })
    }

    /// How much a ranking of this command is expected to teach the adapter
    /// under `rule` (larger = ask about it sooner).
    ///
    /// # Errors
    /// As [`OperatorAdapter::residual`].
    pub fn query_value(
        &self,
        model: &PreferenceModel,
        features: &[f64],
        context: &[f64],
        rule: QueryRule,
    ) -> Result<f64> {
        self.check_model(model)?;
        self.check_input(features, context)?;
        let x = normalised(model, features);
        let mut outputs = model.outputs(features)?;
        let mut r = vec![0.0; self.strategies];
        self.residual_into(&x, context, &outputs, &mut r);
        let rows = self.rows(&x, context, &outputs);
        for (o, r) in outputs.iter_mut().zip(&r) {
            *o += r;
        }
        let p = self.parameter_count();
        Ok(match rule {
            QueryRule::SmallestMargin => {
                let mut s = outputs.clone();
                s.sort_by(f64::total_cmp);
                -(s[1] - s[0])
            }
            QueryRule::Uncertainty => {
                let mut order: Vec<usize> = (0..self.strategies).collect();
                order.sort_by(|&a, &b| outputs[a].total_cmp(&outputs[b]));
                let mut d = vec![0.0; p];
                let mut total = 0.0;
                for w in order.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    for (j, dj) in d.iter_mut().enumerate() {
                        *dj = rows[a * p + j] - rows[b * p + j];
                    }
                    let var = self.posterior_quadratic(&d);
                    let m = (outputs[b] - outputs[a]).abs();
                    total += normal_cdf(-m / var.sqrt().max(1e-12));
                }
                total
            }
            QueryRule::Information => {
                // log det(I + Phi S Phi^T / sigma^2) over the K centred rows.
                let k = self.strategies;
                let s2 = self.config.noise_sd * self.config.noise_sd;
                let mut u = vec![0.0; k * p];
                for i in 0..k {
                    let (src, dst) = (&rows[i * p..(i + 1) * p], &mut u[i * p..(i + 1) * p]);
                    dst.copy_from_slice(src);
                    forward_substitute(&self.chol, p, dst);
                }
                let mut g = vec![0.0; k * k];
                for i in 0..k {
                    for j in 0..k {
                        let dot: f64 = (0..p).map(|t| u[i * p + t] * u[j * p + t]).sum();
                        g[i * k + j] = dot / s2 + f64::from(u8::from(i == j));
                    }
                }
                // The centred rows are dependent (they sum to 0), so G has a
                // unit eigenvalue; the Cholesky of an SPD matrix still works.
                let mut l = vec![0.0; k * k];
                if cholesky(&g, k, &mut l) {
                    (0..k).map(|i| 2.0 * l[i * k + i].ln()).sum()
                } else {
                    0.0
                }
            }
        })
    }

    /// The index in `pool` of the command to ask about next (`None` for an
    /// empty pool); ties go to the lower index.
    ///
    /// # Errors
    /// As [`OperatorAdapter::query_value`] for the first bad command
    /// (reported with `example` = its index for feature errors).
    pub fn choose_query<'a>(
        &self,
        model: &PreferenceModel,
        pool: impl IntoIterator<Item = (&'a [f64], &'a [f64])>,
        rule: QueryRule,
    ) -> Result<Option<usize>> {
        let mut best: Option<(usize, f64)> = None;
        for (i, (features, context)) in pool.into_iter().enumerate() {
            let v = self
                .query_value(model, features, context, rule)
                .map_err(|e| with_example(e, i))?;
            if best.is_none_or(|(_, b)| v > b) {
                best = Some((i, v));
            }
        }
        Ok(best.map(|(i, _)| i))
    }

    // ---- internals -------------------------------------------------------

    fn check_model(&self, model: &PreferenceModel) -> Result<()> {
        if model.strategies() != self.strategies {
            return Err(ModelError::ShapeMismatch {
                what: "model strategies (K) of the adapter",
                expected: self.strategies,
                found: model.strategies(),
            });
        }
        if model.features() != self.features {
            return Err(ModelError::ShapeMismatch {
                what: "model features (M) of the adapter",
                expected: self.features,
                found: model.features(),
            });
        }
        Ok(())
    }

    fn check_input(&self, features: &[f64], context: &[f64]) -> Result<()> {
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
        if context.len() != self.contexts {
            return Err(ModelError::ShapeMismatch {
                what: "context values (C)",
                expected: self.contexts,
                found: context.len(),
            });
        }
        if let Some(j) = context.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::NonFiniteFeature {
                example: 0,
                index: d + j,
                value: context[j],
            });
        }
        Ok(())
    }

    /// The `K` centred rows `phi_k` (row-major `K x P`); the last column
    /// is the population output `f_k`.
    fn rows(&self, x: &[f64], context: &[f64], f: &[f64]) -> Vec<f64> {
        let (k, m) = (self.strategies, self.features);
        let block = m + k;
        let p = self.parameter_count();
        let mut rows = vec![0.0; k * p];
        for s in 0..k {
            let row = &mut rows[s * p..(s + 1) * p];
            for g in 0..=self.contexts {
                let c = if g == 0 { 1.0 } else { context[g - 1] };
                let base = g * block;
                for f in 0..m {
                    row[base + f] = c * x[s * m + f];
                }
                row[base + m + s] = c;
            }
            row[p - 1] = f[s];
        }
        for j in 0..p {
            let mean = (0..k).map(|s| rows[s * p + j]).sum::<f64>() / k as f64;
            for s in 0..k {
                rows[s * p + j] -= mean;
            }
        }
        rows
    }

    fn residual_into(&self, x: &[f64], context: &[f64], f: &[f64], out: &mut [f64]) {
        if self.observations.is_empty() {
            out.iter_mut().for_each(|o| *o = 0.0);
            return;
        }
        let rows = self.rows(x, context, f);
        let p = self.parameter_count();
        for (s, o) in out.iter_mut().enumerate() {
            *o = rows[s * p..(s + 1) * p]
                .iter()
                .zip(&self.mean)
                .map(|(a, b)| a * b)
                .sum();
        }
    }

    /// Adds (`sign` = 1) or removes (`sign` = -1) one ranking's term.
    fn accumulate(&mut self, x: &[f64], context: &[f64], outputs: &[f64], rank: &[u32], sign: f64) {
        let k = self.strategies;
        let p = self.parameter_count();
        let rows = self.rows(x, context, outputs);
        let mut y: Vec<f64> = rank
            .iter()
            .zip(outputs)
            .map(|(&r, &f)| f64::from(r) - f)
            .collect();
        let mean = y.iter().sum::<f64>() / k as f64;
        y.iter_mut().for_each(|v| *v -= mean);
        let inv_s2 = sign / (self.config.noise_sd * self.config.noise_sd);
        for (row, ys) in rows.chunks_exact(p).zip(&y) {
            for (i, &r) in row.iter().enumerate() {
                if r == 0.0 {
                    continue;
                }
                let ri = r * inv_s2;
                self.rhs[i] += ri * ys;
                for (a, &rj) in self.precision[i * p..(i + 1) * p].iter_mut().zip(row) {
                    *a += ri * rj;
                }
            }
        }
    }

    /// Resets the precision to the prior and the right-hand side to 0.
    fn rebuild(&mut self) {
        let p = self.parameter_count();
        let block = self.features + self.strategies;
        self.precision.iter_mut().for_each(|v| *v = 0.0);
        self.rhs.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..p {
            let sd = if i < block || i + 1 == p {
                self.config.prior_sd
            } else {
                self.config.context_prior_sd
            };
            self.precision[i * p + i] = 1.0 / (sd * sd);
        }
        self.solve();
    }

    fn solve(&mut self) {
        let p = self.parameter_count();
        // The precision is the prior's diagonal plus a Gram matrix: SPD.
        if !cholesky(&self.precision, p, &mut self.chol) {
            // Numerically impossible for valid settings; keep the prior mean.
            self.mean.iter_mut().for_each(|v| *v = 0.0);
            return;
        }
        let mut m = self.rhs.clone();
        forward_substitute(&self.chol, p, &mut m);
        backward_substitute(&self.chol, p, &mut m);
        self.mean = m;
    }

    /// `d^T A^{-1} d`.
    fn posterior_quadratic(&self, d: &[f64]) -> f64 {
        let p = self.parameter_count();
        let mut u = d.to_vec();
        forward_substitute(&self.chol, p, &mut u);
        u.iter().map(|v| v * v).sum()
    }
}

/// Checks that `rank` is a permutation of `1..=k`.
fn check_rank(rank: &[u32], k: usize) -> Result<()> {
    if rank.len() != k {
        return Err(ModelError::RankLength {
            example: 0,
            expected: k,
            found: rank.len(),
        });
    }
    let mut seen = vec![false; k];
    for &r in rank {
        match (r as usize).checked_sub(1).and_then(|i| seen.get_mut(i)) {
            Some(s) if !*s => *s = true,
            _ => {
                return Err(ModelError::NotAPermutation {
                    example: 0,
                    rank: rank.to_vec(),
                    strategies: k,
                });
            }
        }
    }
    Ok(())
}

fn with_example(e: ModelError, i: usize) -> ModelError {
    match e {
        ModelError::FeatureCount {
            expected, found, ..
        } => ModelError::FeatureCount {
            example: i,
            expected,
            found,
        },
        ModelError::NonFiniteFeature { index, value, .. } => ModelError::NonFiniteFeature {
            example: i,
            index,
            value,
        },
        other => other,
    }
}

fn normalised(model: &PreferenceModel, features: &[f64]) -> Vec<f64> {
    let mut x = features.to_vec();
    if let Some(n) = model.normaliser() {
        n.apply(&mut x);
    }
    x
}

/// Cholesky factor `l` (lower, row-major) of the SPD `n x n` matrix `a`;
/// false if `a` is not numerically positive definite.
fn cholesky(a: &[f64], n: usize, l: &mut [f64]) -> bool {
    l.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for t in 0..j {
                s -= l[i * n + t] * l[j * n + t];
            }
            if i == j {
                if !(s.is_finite() && s > 0.0) {
                    return false;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    true
}

/// Solves `L u = b` in place.
fn forward_substitute(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for t in 0..i {
            s -= l[i * n + t] * b[t];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solves `L^T u = b` in place.
fn backward_substitute(l: &[f64], n: usize, b: &mut [f64]) {
    for i in (0..n).rev() {
        let mut s = b[i];
        for t in i + 1..n {
            s -= l[t * n + i] * b[t];
        }
        b[i] = s / l[i * n + i];
    }
}

/// The standard normal CDF (complementary error function of Numerical
/// Recipes' Chebyshev fit, relative error < 1.2e-7).
fn normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    /// A 2-strategy, 1-feature model whose network outputs 1.5 for both
    /// strategies whatever the input (all weights 0, output biases 1.5), no
    /// normaliser.
    fn flat_model() -> PreferenceModel {
        let mut m = PreferenceModel::new(2, 1, &[2], 1).expect("model");
        let params = m.network_mut().parameters_mut();
        params.iter_mut().for_each(|p| *p = 0.0);
        let n = params.len();
        params[n - 2..].iter_mut().for_each(|p| *p = 1.5);
        m
    }

    #[test]
    fn normal_cdf_matches_reference_values() {
        // Reference values of the standard normal CDF.
        assert_abs_diff_eq!(normal_cdf(0.0), 0.5, epsilon = 1e-7);
        assert_abs_diff_eq!(normal_cdf(1.0), 0.841_344_746, epsilon = 1e-6);
        assert_abs_diff_eq!(normal_cdf(-1.96), 0.024_997_895, epsilon = 1e-6);
    }

    #[test]
    fn one_ranking_gives_the_hand_worked_posterior() {
        // K = 2, M = 1, C = 0: phi has P = 3 entries [x, e_0, e_1]; the
        // flat model outputs 1.5 for both, so the centred target of rank
        // [1, 2] is y = [-0.5, 0.5]. Features x = [2, 0] give centred rows
        // phi_0 = [1, 0.5, -0.5], phi_1 = -phi_0. With tau = 1, sigma = 1:
        // A = I + 2 phi_0 phi_0^T, b = 2 * (-0.5) * phi_0 = -phi_0, so
        // w = A^{-1} b = -phi_0 / (1 + 2 |phi_0|^2) = -phi_0 / 4
        // (|phi_0|^2 = 1.5), and the residual of strategy 0 is
        // phi_0 · w = -1.5 / 4 = -0.375, of strategy 1 +0.375.
        let model = flat_model();
        let config = AdaptConfig {
            prior_sd: 1.0,
            context_prior_sd: 1.0,
            noise_sd: 1.0,
            max_rankings: 10,
        };
        let mut a = OperatorAdapter::new(2, 1, 0, config).expect("adapter");
        assert_eq!(a.parameter_count(), 4);
        a.observe(&model, &[2.0, 0.0], &[], &[1, 2])
            .expect("observe");
        assert_abs_diff_eq!(a.weights()[0], -0.25, epsilon = 1e-12);
        assert_abs_diff_eq!(a.weights()[1], -0.125, epsilon = 1e-12);
        assert_abs_diff_eq!(a.weights()[2], 0.125, epsilon = 1e-12);
        // The population-output column is 0 after centring (flat model).
        assert_abs_diff_eq!(a.weights()[3], 0.0, epsilon = 1e-12);
        let r = a.residual(&model, &[2.0, 0.0], &[]).expect("residual");
        assert_abs_diff_eq!(r[0], -0.375, epsilon = 1e-12);
        assert_abs_diff_eq!(r[1], 0.375, epsilon = 1e-12);
        let ranking = a.rank(&model, &[2.0, 0.0], &[]).expect("rank");
        assert_eq!(ranking.ranks, vec![1, 2]);
    }

    #[test]
    fn no_ranking_is_the_population_model() {
        let model = flat_model();
        let a = OperatorAdapter::for_model(&model, 3, AdaptConfig::default()).expect("adapter");
        let r = a
            .residual(&model, &[0.3, -2.0], &[0.2, 0.3, 0.5])
            .expect("residual");
        assert_eq!(r, vec![0.0, 0.0]);
    }

    #[test]
    fn bad_input_is_named_and_leaves_the_adapter_unchanged() {
        let model = flat_model();
        let mut a = OperatorAdapter::for_model(&model, 1, AdaptConfig::default()).expect("adapter");
        a.observe(&model, &[1.0, 0.0], &[1.0], &[2, 1])
            .expect("observe");
        let before = a.clone();
        assert!(matches!(
            a.observe(&model, &[1.0, 0.0], &[1.0], &[1, 1]),
            Err(ModelError::NotAPermutation { .. })
        ));
        assert!(matches!(
            a.observe(&model, &[1.0, 0.0], &[1.0], &[0, 1]),
            Err(ModelError::NotAPermutation { .. })
        ));
        assert!(matches!(
            a.observe(&model, &[1.0, 0.0], &[1.0], &[1, 2, 3]),
            Err(ModelError::RankLength { .. })
        ));
        assert!(matches!(
            a.observe(&model, &[f64::NAN, 0.0], &[1.0], &[1, 2]),
            Err(ModelError::NonFiniteFeature { index: 0, .. })
        ));
        assert!(matches!(
            a.observe(&model, &[1.0, 0.0], &[f64::INFINITY], &[1, 2]),
            Err(ModelError::NonFiniteFeature { index: 2, .. })
        ));
        assert!(matches!(
            a.observe(&model, &[1.0, 0.0], &[], &[1, 2]),
            Err(ModelError::ShapeMismatch { .. })
        ));
        assert_eq!(a, before);
    }

    #[test]
    fn a_consistent_operator_is_learned_and_the_buffer_is_capped() {
        // The operator always prefers the strategy with the larger feature;
        // the flat population model cannot tell them apart.
        let model = flat_model();
        let config = AdaptConfig {
            max_rankings: 5,
            ..AdaptConfig::default()
        };
        let mut a = OperatorAdapter::for_model(&model, 0, config).expect("adapter");
        for i in 0..8 {
            // Alternate which strategy has the larger feature, so that no
            // attitude to a strategy can explain the rankings.
            let x = (0.2 + 0.1 * f64::from(i)) * if i % 2 == 0 { 1.0 } else { -1.0 };
            let rank = if x > 0.0 { [1, 2] } else { [2, 1] };
            a.observe(&model, &[x, -x], &[], &rank).expect("observe");
        }
        assert_eq!(a.len(), 5);
        // A command it never saw, the other way round.
        let r = a.rank(&model, &[-0.7, 0.4], &[]).expect("rank");
        assert_eq!(r.ranks, vec![2, 1]);
        // Refit from the kept rankings reproduces the incremental posterior.
        let mut b = a.clone();
        b.refit(&model).expect("refit");
        for (x, y) in a.weights().iter().zip(b.weights()) {
            assert_abs_diff_eq!(*x, *y, epsilon = 1e-9);
        }
    }

    #[test]
    fn queries_prefer_the_uncertain_command() {
        let model = flat_model();
        let mut a = OperatorAdapter::for_model(&model, 0, AdaptConfig::default()).expect("adapter");
        a.observe(&model, &[2.0, -2.0], &[], &[1, 2])
            .expect("observe");
        // Command 0 has features like the one ranked (the adapted order is
        // clear); command 1 has equal features (a tie, maximally unsure).
        let pool: Vec<(&[f64], &[f64])> = vec![(&[3.0, -3.0], &[]), (&[0.5, 0.5], &[])];
        for rule in [QueryRule::Uncertainty, QueryRule::SmallestMargin] {
            assert_eq!(
                a.choose_query(&model, pool.clone(), rule).expect("query"),
                Some(1)
            );
        }
        // Information prefers the larger feature difference (more variance
        // along the direction still uncertain).
        let pool: Vec<(&[f64], &[f64])> = vec![(&[0.1, 0.0], &[]), (&[5.0, 0.0], &[])];
        assert_eq!(
            a.choose_query(&model, pool, QueryRule::Information)
                .expect("query"),
            Some(1)
        );
        assert_eq!(
            a.choose_query(
                &model,
                Vec::<(&[f64], &[f64])>::new(),
                QueryRule::Uncertainty
            )
            .expect("empty"),
            None
        );
    }
}
