//! Gaussian class models over grasp attributes (eq. 6-8; DESIGN.md
//! decisions 2 and 3).
//!
//! One Gaussian per task, fitted from labelled attribute samples
//! ([`TaskSamples`]) by [`GaussianParams::fit`]. The same model serves as
//! the robot task model `M_r` (over robot attributes, eq. 6-8) and as the
//! intent model `M` (over human attributes, eq. 5).
//!
//! Reading of eq. 7-8: the paper calls `M_r` "Naïve Bayes" but writes a
//! full covariance `Σ_b`; we fit a full covariance by default and offer
//! the diagonal (naïve) form as [`CovarianceKind::Diagonal`]. A ridge
//! `ρ I` is added to every covariance so that thin sample sets (a palm
//! direction that hardly varies) stay invertible. Everything is computed in
//! log space: `ln P(R|b) + ln P(b)` per task, then a log-sum-exp
//! normalisation, so far-away attributes give a well-defined posterior
//! rather than `0/0`.

use faer::Mat;
use faer::linalg::solvers::DenseSolveCore;
use prefgrasp_kinematics::GraspAttributes;
use prefgrasp_kinematics::attributes::{ATTRIBUTE_COUNT, PALM_DIRECTION};
use serde::{Deserialize, Serialize};

use crate::error::{ControlError, Result};
use crate::task::{TaskDistribution, TaskSet};

/// Dimension of the attribute space (`d` of eq. 7).
pub const DIM: usize = ATTRIBUTE_COUNT;
/// One attribute vector.
pub type Attr = [f64; DIM];
/// A `DIM x DIM` matrix, row-major.
pub type Matrix = [[f64; DIM]; DIM];

/// Checks a caller's attribute slice: right length, finite.
pub(crate) fn check_attr(what: &'static str, x: &[f64]) -> Result<Attr> {
    let a: Attr = x.try_into().map_err(|_| ControlError::WrongLength {
        what,
        expected: DIM,
        got: x.len(),
    })?;
    for (index, &value) in a.iter().enumerate() {
        if !value.is_finite() {
            return Err(ControlError::NonFinite { what, index, value });
        }
    }
    Ok(a)
}

/// Labelled attribute samples: for each task of a [`TaskSet`], a list of
/// attribute vectors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskSamples {
    tasks: TaskSet,
    samples: Vec<Vec<Attr>>,
}

impl TaskSamples {
    /// No samples yet for the tasks `tasks`.
    pub fn new(tasks: TaskSet) -> Self {
        let samples = vec![Vec::new(); tasks.len()];
        Self { tasks, samples }
    }

    /// Adds one sample (any [`DIM`] finite values) to task `task`.
    ///
    /// # Errors
    /// [`ControlError::UnknownTask`], [`ControlError::WrongLength`],
    /// [`ControlError::NonFinite`].
    pub fn push(&mut self, task: usize, sample: &[f64]) -> Result<()> {
        let a = check_attr("sample", sample)?;
        let slot = self
            .samples
            .get_mut(task)
            .ok_or_else(|| ControlError::UnknownTask {
                task: format!("#{task}"),
            })?;
        slot.push(a);
        Ok(())
    }

    /// Adds one grasp to task `task`.
    ///
    /// # Errors
    /// [`ControlError::UnknownTask`].
    pub fn push_attributes(&mut self, task: usize, grasp: &GraspAttributes) -> Result<()> {
        self.push(task, grasp.as_slice())
    }

    /// The tasks.
    pub fn tasks(&self) -> &TaskSet {
        &self.tasks
    }

    /// The samples of task `task` (empty for an unknown task).
    pub fn samples(&self, task: usize) -> &[Attr] {
        self.samples.get(task).map_or(&[], Vec::as_slice)
    }

    /// Every sample with its task index.
    pub fn iter(&self) -> impl Iterator<Item = (usize, &Attr)> {
        self.samples
            .iter()
            .enumerate()
            .flat_map(|(b, v)| v.iter().map(move |a| (b, a)))
    }

    /// Every sample, tasks pooled.
    pub fn pooled(&self) -> Vec<Attr> {
        self.iter().map(|(_, a)| *a).collect()
    }

    /// Total number of samples.
    pub fn len(&self) -> usize {
        self.samples.iter().map(Vec::len).sum()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Full or diagonal ("naïve") class covariances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum CovarianceKind {
    /// Full covariance matrices (eq. 7 as printed).
    #[default]
    Full,
    /// Diagonal covariances: the attributes independent given the task
    /// (the "Naïve Bayes" of the text).
    Diagonal,
}

/// Class priors `P(b)` (eq. 8).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Priors {
    /// The share of each task's samples.
    #[default]
    Empirical,
    /// `1 / B` each.
    Uniform,
    /// Given, one per task (positive, normalised on fit).
    Given(Vec<f64>),
}

/// Settings of the Gaussian class model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaussianParams {
    /// Full or diagonal covariances.
    pub covariance: CovarianceKind,
    /// Ridge `ρ >= 0` added to each covariance's diagonal (attribute units
    /// squared; the default `1e-6` floors a standard deviation at 1 mm for
    /// the palm centre).
    pub ridge: f64,
    /// Class priors.
    pub priors: Priors,
}

impl Default for GaussianParams {
    fn default() -> Self {
        Self {
            covariance: CovarianceKind::Full,
            ridge: 1e-6,
            priors: Priors::Empirical,
        }
    }
}

impl GaussianParams {
    /// Sets the covariance kind.
    pub fn covariance(mut self, kind: CovarianceKind) -> Self {
        self.covariance = kind;
        self
    }

    /// Sets the ridge.
    pub fn ridge(mut self, ridge: f64) -> Self {
        self.ridge = ridge;
        self
    }

    /// Sets the priors.
    pub fn priors(mut self, priors: Priors) -> Self {
        self.priors = priors;
        self
    }

    /// Fits one Gaussian per task: the sample mean, the unbiased sample
    /// covariance (`n - 1`) plus the ridge, and the priors.
    ///
    /// # Errors
    /// [`ControlError::InvalidSetting`] for a negative or non-finite ridge
    /// or bad given priors; [`ControlError::TooFewSamples`] for a task with
    /// fewer than 2 samples; [`ControlError::SingularCovariance`] when a
    /// covariance is singular (e.g. ridge 0 and degenerate samples).
    pub fn fit(&self, data: &TaskSamples) -> Result<GaussianTaskModel> {
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return Err(ControlError::InvalidSetting {
                field: "ridge",
                reason: format!("{} must be finite and >= 0", self.ridge),
            });
        }
        let tasks = data.tasks().clone();
        let nb = tasks.len();
        let mut means = Vec::with_capacity(nb);
        let mut covs = Vec::with_capacity(nb);
        for b in 0..nb {
            let s = data.samples(b);
            // The unbiased sample mean and covariance (the same estimate as
            // the KL populations); the ridge is added after masking.
            let pop = Population::from_samples(s, 0.0).map_err(|e| match e {
                ControlError::TooFewSamples {
                    count, required, ..
                } => ControlError::TooFewSamples {
                    task: tasks.names()[b].clone(),
                    count,
                    required,
                },
                other => other,
            })?;
            let mean = pop.mean;
            let mut cov = [[0.0; DIM]; DIM];
            for (i, row) in cov.iter_mut().enumerate() {
                row.copy_from_slice(&pop.covariance[i * DIM..(i + 1) * DIM]);
            }
            for (i, row) in cov.iter_mut().enumerate() {
                if self.covariance == CovarianceKind::Diagonal {
                    for (j, v) in row.iter_mut().enumerate() {
                        if i != j {
                            *v = 0.0;
                        }
                    }
                }
                row[i] += self.ridge;
            }
            means.push(mean);
            covs.push(cov);
        }
        let priors = match &self.priors {
            Priors::Empirical => {
                let total = data.len() as f64;
                (0..nb)
                    .map(|b| data.samples(b).len() as f64 / total)
                    .collect()
            }
            Priors::Uniform => vec![1.0 / nb as f64; nb],
            Priors::Given(p) => p.clone(),
        };
        let mut model = GaussianTaskModel::from_parts(tasks, means, covs, priors)?;
        model.kind = self.covariance;
        Ok(model)
    }
}

/// Priors whose sum is this close to 1 are taken as normalised already.
const PRIOR_SUM_TOLERANCE: f64 = 1e-12;

/// The stored form of a [`GaussianTaskModel`]: its parameters only; the
/// derived quantities are recomputed (and the parameters checked) on load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaussianModelParts {
    /// The tasks.
    pub tasks: TaskSet,
    /// The means.
    pub means: Vec<Attr>,
    /// The covariances (ridge included).
    pub covariances: Vec<Matrix>,
    /// The priors.
    pub priors: Vec<f64>,
}

impl TryFrom<GaussianModelParts> for GaussianTaskModel {
    type Error = ControlError;
    fn try_from(p: GaussianModelParts) -> Result<Self> {
        Self::from_parts(p.tasks, p.means, p.covariances, p.priors)
    }
}

impl From<GaussianTaskModel> for GaussianModelParts {
    fn from(m: GaussianTaskModel) -> Self {
        Self {
            tasks: m.tasks,
            means: m.means,
            covariances: m.covariances,
            priors: m.priors,
        }
    }
}

/// A fitted Gaussian class model: one mean and covariance per task, and
/// priors. Serves as `M_r` (eq. 6-8) and as `M` (eq. 5).
///
/// Serialised as its [`GaussianModelParts`]; loading checks them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GaussianModelParts", into = "GaussianModelParts")]
pub struct GaussianTaskModel {
    tasks: TaskSet,
    kind: CovarianceKind,
    means: Vec<Attr>,
    covariances: Vec<Matrix>,
    priors: Vec<f64>,
    precisions: Vec<Matrix>,
    /// The precisions transposed (`Σ_b⁻¹` as computed need not be exactly
    /// symmetric): [`GaussianTaskModel::mahalanobis`] walks them by column.
    precisions_t: Vec<Matrix>,
    log_dets: Vec<f64>,
    /// `ln P(b) - ½ ln det Σ_b - d/2 ln 2π`.
    log_weights: Vec<f64>,
    scale: Attr,
}

/// `ln det` and inverse of a symmetric positive definite matrix (faer
/// Cholesky); an error if it is not SPD or badly conditioned.
pub(crate) fn spd_logdet_inverse(task: &str, k: usize, m: &[f64]) -> Result<(f64, Vec<f64>)> {
    let singular = |reason: String| ControlError::SingularCovariance {
        task: task.to_owned(),
        reason,
    };
    for (index, &value) in m.iter().enumerate() {
        if !value.is_finite() {
            return Err(ControlError::NonFiniteParameter {
                task: task.to_owned(),
                what: "covariance",
                index,
                value,
            });
        }
    }
    for i in 0..k {
        for j in 0..i {
            let (a, b) = (m[i * k + j], m[j * k + i]);
            if (a - b).abs() > 1e-9 * (m[i * k + i].abs() + m[j * k + j].abs()) {
                return Err(singular(format!("not symmetric at ({i}, {j}): {a} vs {b}")));
            }
        }
    }
    let mat = Mat::<f64>::from_fn(k, k, |i, j| m[i * k + j]);
    let llt = mat
        .llt(faer::Side::Lower)
        .map_err(|e| singular(format!("Cholesky failed: {e:?}")))?;
    let l = llt.L();
    let (mut lo, mut hi, mut logdet) = (f64::INFINITY, 0.0_f64, 0.0);
    for i in 0..k {
        let d = l[(i, i)];
        lo = lo.min(d);
        hi = hi.max(d);
        logdet += 2.0 * d.ln();
    }
    if !(lo > 0.0 && (lo / hi).powi(2) > 1e-14 && logdet.is_finite()) {
        return Err(singular(format!(
            "condition number above 1e14 (Cholesky pivots {lo:e}..{hi:e})"
        )));
    }
    let inv = llt.inverse();
    let mut out = vec![0.0; k * k];
    for i in 0..k {
        for j in 0..k {
            // Symmetrise against round-off.
            out[i * k + j] = 0.5 * (inv[(i, j)] + inv[(j, i)]);
        }
    }
    Ok((logdet, out))
}

impl GaussianTaskModel {
    /// A model from its parameters (for hand-worked models and for models
    /// fitted elsewhere).
    ///
    /// # Errors
    /// [`ControlError::WrongLength`] when the numbers of means, covariances
    /// and priors differ from the number of tasks;
    /// [`ControlError::NonFiniteParameter`]; [`ControlError::SingularCovariance`]
    /// for a covariance that is not symmetric positive definite;
    /// [`ControlError::InvalidSetting`] for priors that are not positive.
    pub fn from_parts(
        tasks: TaskSet,
        means: Vec<Attr>,
        covariances: Vec<Matrix>,
        priors: Vec<f64>,
    ) -> Result<Self> {
        let nb = tasks.len();
        for (what, got) in [
            ("means", means.len()),
            ("covariances", covariances.len()),
            ("priors", priors.len()),
        ] {
            if got != nb {
                return Err(ControlError::WrongLength {
                    what,
                    expected: nb,
                    got,
                });
            }
        }
        if priors.iter().any(|p| !(p.is_finite() && *p > 0.0)) {
            return Err(ControlError::InvalidSetting {
                field: "priors",
                reason: format!("{priors:?} must be finite and positive"),
            });
        }
        let psum: f64 = priors.iter().sum();
        // Priors that already sum to 1 up to rounding are kept as given, so
        // that storing a model and loading it again gives the same model
        // (dividing by a sum of 1 ± 1 ulp again would move them by an ulp:
        // found by the `gaussian_model` fuzz target).
        let normalised: Vec<f64> = if (psum - 1.0).abs() <= PRIOR_SUM_TOLERANCE {
            priors.clone()
        } else {
            priors.iter().map(|p| p / psum).collect()
        };
        // Priors whose sum overflows, or whose normalised form underflows to
        // 0 (a log prior of -inf), cannot be stored or read back.
        if !psum.is_finite() || normalised.iter().any(|&p| p <= 0.0) {
            return Err(ControlError::InvalidSetting {
                field: "priors",
                reason: format!(
                    "{priors:?} sum to {psum} and normalise to {normalised:?}: the sum must be finite and each share positive"
                ),
            });
        }
        let priors = normalised;
        let mut precisions = Vec::with_capacity(nb);
        let mut log_dets = Vec::with_capacity(nb);
        let mut log_weights = Vec::with_capacity(nb);
        let mut diagonal = true;
        for b in 0..nb {
            let name = &tasks.names()[b];
            for (index, &value) in means[b].iter().enumerate() {
                if !value.is_finite() {
                    return Err(ControlError::NonFiniteParameter {
                        task: name.clone(),
                        what: "mean",
                        index,
                        value,
                    });
                }
            }
            let flat: Vec<f64> = covariances[b].iter().flatten().copied().collect();
            let (logdet, inv) = spd_logdet_inverse(name, DIM, &flat)?;
            let mut p = [[0.0; DIM]; DIM];
            for i in 0..DIM {
                for j in 0..DIM {
                    p[i][j] = inv[i * DIM + j];
                    if i != j && covariances[b][i][j] != 0.0 {
                        diagonal = false;
                    }
                }
            }
            precisions.push(p);
            log_dets.push(logdet);
            log_weights.push(
                priors[b].ln()
                    - 0.5 * logdet
                    - 0.5 * DIM as f64 * (2.0 * std::f64::consts::PI).ln(),
            );
        }
        // Pooled within-task standard deviation per attribute; one common
        // value for the three palm-direction components.
        let mut scale = [0.0; DIM];
        for (i, s) in scale.iter_mut().enumerate() {
            *s = (0..nb)
                .map(|b| priors[b] * covariances[b][i][i])
                .sum::<f64>()
                .sqrt();
        }
        let dir = (PALM_DIRECTION.map(|i| scale[i] * scale[i]).sum::<f64>() / 3.0).sqrt();
        for i in PALM_DIRECTION {
            scale[i] = dir;
        }
        let precisions_t = precisions
            .iter()
            .map(|p| std::array::from_fn(|j| std::array::from_fn(|i| p[i][j])))
            .collect();
        Ok(Self {
            tasks,
            kind: if diagonal {
                CovarianceKind::Diagonal
            } else {
                CovarianceKind::Full
            },
            means,
            covariances,
            priors,
            precisions,
            precisions_t,
            log_dets,
            log_weights,
            scale,
        })
    }

    /// The tasks.
    pub fn tasks(&self) -> &TaskSet {
        &self.tasks
    }

    /// Number of tasks `B`.
    pub fn task_count(&self) -> usize {
        self.tasks.len()
    }

    /// Full or diagonal.
    pub fn covariance_kind(&self) -> CovarianceKind {
        self.kind
    }

    /// The means `μ_b`.
    pub fn means(&self) -> &[Attr] {
        &self.means
    }

    /// The covariances `Σ_b` (ridge included).
    pub fn covariances(&self) -> &[Matrix] {
        &self.covariances
    }

    /// The priors `P(b)`.
    pub fn priors(&self) -> &[f64] {
        &self.priors
    }

    /// `ln det Σ_b`.
    pub fn log_dets(&self) -> &[f64] {
        &self.log_dets
    }

    /// The pooled within-task standard deviation of each attribute (the
    /// three palm-direction components share one value). The solver uses it
    /// as its metric.
    pub fn attribute_scale(&self) -> &Attr {
        &self.scale
    }

    /// `ln P(R|b)` of eq. 7 for every task.
    ///
    /// # Errors
    /// [`ControlError::WrongLength`], [`ControlError::NonFinite`].
    pub fn log_likelihoods(&self, x: &[f64]) -> Result<Vec<f64>> {
        let x = check_attr("attributes", x)?;
        Ok((0..self.task_count())
            .map(|b| {
                let (q, _) = self.mahalanobis(b, &x);
                self.log_weights[b] - self.priors[b].ln() - 0.5 * q
            })
            .collect())
    }

    /// `ln P_b(R)` of eq. 8 for every task, by log-sum-exp.
    ///
    /// # Errors
    /// As [`GaussianTaskModel::log_likelihoods`].
    pub fn log_posterior(&self, x: &[f64]) -> Result<Vec<f64>> {
        let x = check_attr("attributes", x)?;
        let mut l: Vec<f64> = (0..self.task_count())
            .map(|b| self.log_weights[b] - 0.5 * self.mahalanobis(b, &x).0)
            .collect();
        let m = l.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lse = m + l.iter().map(|v| (v - m).exp()).sum::<f64>().ln();
        for v in &mut l {
            *v -= lse;
        }
        Ok(l)
    }

    /// The posterior `P_b(R)` of eq. 8 (the robot probability vector of
    /// eq. 6 when this is `M_r`).
    ///
    /// # Errors
    /// As [`GaussianTaskModel::log_likelihoods`].
    pub fn posterior(&self, x: &[f64]) -> Result<Vec<f64>> {
        let x = check_attr("attributes", x)?;
        let mut p = vec![0.0; self.task_count()];
        self.eval(&x, &mut p, None);
        Ok(p)
    }

    /// The posterior and its Jacobian `∂P_b/∂R_a` (one row per task):
    /// `∂P_b/∂R = P_b (g_b - Σ_c P_c g_c)` with `g_b = -Σ_b⁻¹ (R - μ_b)`.
    ///
    /// # Errors
    /// As [`GaussianTaskModel::log_likelihoods`].
    pub fn posterior_jacobian(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<Attr>)> {
        let x = check_attr("attributes", x)?;
        let mut p = vec![0.0; self.task_count()];
        let mut j = vec![[0.0; DIM]; self.task_count()];
        self.eval(&x, &mut p, Some(&mut j));
        Ok((p, j))
    }

    /// The posterior as a task distribution (the intent `T` of eq. 5 when
    /// this model is `M`).
    ///
    /// # Errors
    /// As [`GaussianTaskModel::log_likelihoods`].
    pub fn posterior_distribution(&self, x: &[f64]) -> Result<TaskDistribution> {
        TaskDistribution::new(self.posterior(x)?)
    }

    /// The squared Mahalanobis distance `(R - μ_b)ᵀ Σ_b⁻¹ (R - μ_b)` of
    /// `x` to every task's mean (the support region's test, issue 12).
    ///
    /// # Errors
    /// As [`GaussianTaskModel::log_likelihoods`].
    pub fn mahalanobis_squared(&self, x: &[f64]) -> Result<Vec<f64>> {
        let x = check_attr("attributes", x)?;
        Ok((0..self.task_count())
            .map(|b| self.mahalanobis(b, &x).0)
            .collect())
    }

    /// The precisions `Σ_b⁻¹`.
    pub(crate) fn precisions(&self) -> &[Matrix] {
        &self.precisions
    }

    /// `(R - μ_b)ᵀ Σ_b⁻¹ (R - μ_b)` and `Σ_b⁻¹ (R - μ_b)`.
    #[inline]
    pub(crate) fn mahalanobis(&self, b: usize, x: &Attr) -> (f64, Attr) {
        let mut d = [0.0; DIM];
        for i in 0..DIM {
            d[i] = x[i] - self.means[b][i];
        }
        // y = P d column by column: each y_i sums p_ij d_j in the order of
        // j, as a row-by-row product does (the same bits), and the columns
        // are contiguous (the rows of the transpose), so the i loop is
        // vectorised
        let pt = &self.precisions_t[b];
        let mut y = [0.0; DIM];
        for j in 0..DIM {
            let dj = d[j];
            for i in 0..DIM {
                y[i] += pt[j][i] * dj;
            }
        }
        let mut q = 0.0;
        for i in 0..DIM {
            q += d[i] * y[i];
        }
        (q, y)
    }

    /// Posterior into `p`, and its Jacobian into `jac` if asked; no checks.
    pub(crate) fn eval(&self, x: &Attr, p: &mut [f64], jac: Option<&mut [Attr]>) {
        let nb = self.task_count();
        let mut ys = [[0.0; DIM]; 8];
        let mut ys_heap;
        let ys: &mut [Attr] = if nb <= 8 {
            &mut ys[..nb]
        } else {
            ys_heap = vec![[0.0; DIM]; nb];
            &mut ys_heap
        };
        let mut m = f64::NEG_INFINITY;
        for b in 0..nb {
            let (q, y) = self.mahalanobis(b, x);
            ys[b] = y;
            p[b] = self.log_weights[b] - 0.5 * q;
            m = m.max(p[b]);
        }
        let mut s = 0.0;
        for v in p.iter_mut() {
            *v = (*v - m).exp();
            s += *v;
        }
        for v in p.iter_mut() {
            *v /= s;
        }
        if let Some(jac) = jac {
            // ∂ℓ_b/∂R = -y_b; ∂P_b/∂R = P_b (-y_b + Σ_c P_c y_c).
            let mut ybar = [0.0; DIM];
            for b in 0..nb {
                for i in 0..DIM {
                    ybar[i] += p[b] * ys[b][i];
                }
            }
            for b in 0..nb {
                for i in 0..DIM {
                    jac[b][i] = p[b] * (ybar[i] - ys[b][i]);
                }
            }
        }
    }
}

/// A Gaussian summary of an attribute population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Population {
    /// Sample mean.
    pub mean: Attr,
    /// Unbiased sample covariance plus the ridge, row-major.
    pub covariance: Vec<f64>,
}

impl Population {
    /// Summarises samples (at least 2) with a ridge on the covariance.
    ///
    /// # Errors
    /// [`ControlError::TooFewSamples`].
    pub fn from_samples(samples: &[Attr], ridge: f64) -> Result<Self> {
        if samples.len() < 2 {
            return Err(ControlError::TooFewSamples {
                task: "population".into(),
                count: samples.len(),
                required: 2,
            });
        }
        let n = samples.len() as f64;
        let mut mean = [0.0; DIM];
        for x in samples {
            for i in 0..DIM {
                mean[i] += x[i] / n;
            }
        }
        let mut covariance = vec![0.0; DIM * DIM];
        for x in samples {
            for i in 0..DIM {
                for j in 0..DIM {
                    covariance[i * DIM + j] += (x[i] - mean[i]) * (x[j] - mean[j]) / (n - 1.0);
                }
            }
        }
        for i in 0..DIM {
            covariance[i * DIM + i] += ridge;
        }
        Ok(Self { mean, covariance })
    }

    /// The standard deviation of attribute `a`.
    pub fn std(&self, a: usize) -> f64 {
        self.covariance[a * DIM + a].sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn two_task_model() -> GaussianTaskModel {
        let tasks = TaskSet::new(["a", "b"]).unwrap();
        let mut c0 = [[0.0; DIM]; DIM];
        let mut c1 = [[0.0; DIM]; DIM];
        for i in 0..DIM {
            c0[i][i] = 0.5 + 0.1 * i as f64;
            c1[i][i] = 1.0 + 0.05 * i as f64;
        }
        c0[0][1] = 0.2;
        c0[1][0] = 0.2;
        c1[3][5] = -0.3;
        c1[5][3] = -0.3;
        let mut m1 = [0.0; DIM];
        m1[0] = 1.0;
        m1[4] = -0.5;
        GaussianTaskModel::from_parts(tasks, vec![[0.0; DIM], m1], vec![c0, c1], vec![0.3, 0.7])
            .unwrap()
    }

    #[test]
    fn posterior_matches_direct_formula() {
        let m = two_task_model();
        let x = [0.3, -0.2, 0.1, 0.0, 0.4, -0.1, 0.2, 0.5, 0.9];
        // eq. 7 and 8 directly, in linear space.
        let mut lik = [0.0; 2];
        for (b, l) in lik.iter_mut().enumerate() {
            let (q, _) = m.mahalanobis(b, &x);
            *l = (-0.5 * q).exp()
                / ((m.log_dets[b]).exp() * (2.0 * std::f64::consts::PI).powi(DIM as i32)).sqrt();
        }
        let den = lik[0] * 0.3 + lik[1] * 0.7;
        let p = m.posterior(&x).unwrap();
        assert_relative_eq!(p[0], lik[0] * 0.3 / den, max_relative = 1e-12);
        assert_relative_eq!(p[1], lik[1] * 0.7 / den, max_relative = 1e-12);
        let lp = m.log_posterior(&x).unwrap();
        assert_relative_eq!(lp[1].exp(), p[1], max_relative = 1e-12);
        let ll = m.log_likelihoods(&x).unwrap();
        assert_relative_eq!(ll[0].exp(), lik[0], max_relative = 1e-12);
    }

    #[test]
    fn far_points_have_a_finite_posterior() {
        let m = two_task_model();
        let x = [1e3; DIM];
        let p = m.posterior(&x).unwrap();
        assert!(p.iter().all(|v| v.is_finite()));
        assert_relative_eq!(p.iter().sum::<f64>(), 1.0, epsilon = 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let m = two_task_model();
        let x = [0.3, -0.2, 0.1, 0.0, 0.4, -0.1, 0.2, 0.5, 0.9];
        let (_, j) = m.posterior_jacobian(&x).unwrap();
        let h = 1e-6;
        for a in 0..DIM {
            let (mut xp, mut xm) = (x, x);
            xp[a] += h;
            xm[a] -= h;
            let (pp, pm) = (m.posterior(&xp).unwrap(), m.posterior(&xm).unwrap());
            for b in 0..2 {
                let fd = (pp[b] - pm[b]) / (2.0 * h);
                assert!(
                    (fd - j[b][a]).abs() < 1e-8,
                    "b {b} a {a}: {fd} vs {}",
                    j[b][a]
                );
            }
        }
    }

    #[test]
    fn fit_recovers_mean_and_covariance_and_diagonal_option() {
        let tasks = TaskSet::new(["only", "other"]).unwrap();
        let mut s = TaskSamples::new(tasks);
        let pts = [[1.0, 2.0], [3.0, 2.0], [2.0, 5.0], [2.0, -1.0]];
        for p in pts {
            let mut a = [0.0; DIM];
            a[0] = p[0];
            a[1] = p[1];
            a[2] = p[0] + p[1];
            s.push(0, &a).unwrap();
            s.push(1, &[0.5; DIM]).unwrap();
        }
        s.push(1, &[0.7; DIM]).unwrap();
        let m = GaussianParams::default().ridge(1e-3).fit(&s).unwrap();
        assert_relative_eq!(m.means()[0][0], 2.0);
        assert_relative_eq!(m.means()[0][1], 2.0);
        // var x = (1+1+0+0)/3, var y = (0+0+9+9)/3, cov = 0 ; ridge on diag.
        assert_relative_eq!(m.covariances()[0][0][0], 2.0 / 3.0 + 1e-3, epsilon = 1e-12);
        assert_relative_eq!(m.covariances()[0][1][1], 6.0 + 1e-3, epsilon = 1e-12);
        assert_relative_eq!(m.covariances()[0][0][2], 2.0 / 3.0, epsilon = 1e-12);
        assert_relative_eq!(m.priors()[0], 4.0 / 9.0, epsilon = 1e-12);
        assert_eq!(m.covariance_kind(), CovarianceKind::Full);
        let d = GaussianParams::default()
            .ridge(1e-3)
            .covariance(CovarianceKind::Diagonal)
            .priors(Priors::Uniform)
            .fit(&s)
            .unwrap();
        assert_eq!(d.covariances()[0][0][2], 0.0);
        assert_eq!(d.covariance_kind(), CovarianceKind::Diagonal);
        assert_relative_eq!(d.priors()[0], 0.5);
        // x2 = x0 + x1 exactly: singular without a ridge.
        let err = GaussianParams::default().ridge(0.0).fit(&s).unwrap_err();
        assert!(
            matches!(err, ControlError::SingularCovariance { .. }),
            "{err}"
        );
    }

    #[test]
    fn stored_parts_round_trip_and_are_checked() {
        let m = two_task_model();
        let parts = GaussianModelParts::from(m.clone());
        let back = GaussianTaskModel::try_from(parts.clone()).unwrap();
        assert_eq!(back, m);
        let mut bad = parts;
        bad.priors.pop();
        assert!(matches!(
            GaussianTaskModel::try_from(bad),
            Err(ControlError::WrongLength { what: "priors", .. })
        ));
    }

    #[test]
    fn loading_a_stored_model_is_idempotent_for_any_priors() {
        use rand::{RngExt, SeedableRng};
        let m = two_task_model();
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for _ in 0..2000 {
            let n = rng.random_range(2..7);
            let names: Vec<String> = (0..n).map(|i| format!("t{i}")).collect();
            let priors: Vec<f64> = (0..n)
                .map(|_| 10f64.powf(rng.random_range(-6.0..3.0)))
                .collect();
            let model = GaussianTaskModel::from_parts(
                TaskSet::new(names).unwrap(),
                vec![m.means()[0]; n],
                vec![m.covariances()[0]; n],
                priors.clone(),
            )
            .unwrap();
            let sum: f64 = model.priors().iter().sum();
            assert!((sum - 1.0).abs() <= 1e-12, "{priors:?} -> sum {sum}");
            let again =
                GaussianTaskModel::try_from(GaussianModelParts::from(model.clone())).unwrap();
            assert_eq!(again, model, "priors {priors:?}");
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let m = two_task_model();
        assert!(matches!(
            m.posterior(&[0.0; 4]),
            Err(ControlError::WrongLength { got: 4, .. })
        ));
        let mut x = [0.0; DIM];
        x[3] = f64::INFINITY;
        assert!(matches!(
            m.posterior(&x),
            Err(ControlError::NonFinite { index: 3, .. })
        ));
        let tasks = TaskSet::new(["a"]).unwrap();
        let mut c = [[0.0; DIM]; DIM];
        c[0][0] = f64::NAN;
        assert!(matches!(
            GaussianTaskModel::from_parts(tasks.clone(), vec![[0.0; DIM]], vec![c], vec![1.0]),
            Err(ControlError::NonFiniteParameter { .. })
        ));
        let mut c = [[0.0; DIM]; DIM];
        for (i, row) in c.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        c[8][8] = -1.0;
        assert!(matches!(
            GaussianTaskModel::from_parts(tasks.clone(), vec![[0.0; DIM]], vec![c], vec![1.0]),
            Err(ControlError::SingularCovariance { .. })
        ));
        let mut s = TaskSamples::new(tasks);
        s.push(0, &[0.0; DIM]).unwrap();
        assert!(matches!(
            GaussianParams::default().fit(&s),
            Err(ControlError::TooFewSamples { count: 1, .. })
        ));
        assert!(GaussianParams::default().ridge(-1.0).fit(&s).is_err());
    }
}
