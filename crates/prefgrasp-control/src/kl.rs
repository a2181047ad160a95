//! KL divergences between the robot and human attribute populations
//! (eq. 12, 13), and the hybrid strategy's weights `λ_a`, `γ` built from
//! them.
//!
//! Reading: eq. 12 and 13 compare the robot population `R̿` (the grasps the
//! robot knows to be good, all tasks pooled) with the human population `H̿`
//! (operator grasps, all tasks pooled), each summarised by a Gaussian.
//! `λ_a = KL(R_a || H_a)` is small where robot and human use attribute `a`
//! alike, so the hybrid's mimic term `(1/γ)(1/λ_a)(R_a - H_a)²` (eq. 14)
//! follows the operator closely there. Two guards the paper leaves open:
//! `λ_a` and `γ` are floored (`MimicWeightParams::floor`) so identical
//! populations do not give an infinite weight.

use serde::{Deserialize, Serialize};

use crate::error::{ControlError, Result};
pub use crate::gaussian::Population;
use crate::gaussian::{Attr, DIM, GaussianTaskModel, TaskSamples, spd_logdet_inverse};

/// Univariate KL divergence `KL(N(μ_r, σ_r²) || N(μ_h, σ_h²))` (eq. 12):
/// `ln(σ_h/σ_r) + (σ_r² + (μ_r - μ_h)²) / (2σ_h²) - ½`.
///
/// # Errors
/// [`ControlError::InvalidSetting`] unless both standard deviations are
/// finite and positive and the means finite.
pub fn kl_univariate(mu_r: f64, sigma_r: f64, mu_h: f64, sigma_h: f64) -> Result<f64> {
    for (field, v) in [("sigma_r", sigma_r), ("sigma_h", sigma_h)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(ControlError::InvalidSetting {
                field,
                reason: format!("{v} must be finite and positive"),
            });
        }
    }
    for (field, v) in [("mu_r", mu_r), ("mu_h", mu_h)] {
        if !v.is_finite() {
            return Err(ControlError::InvalidSetting {
                field,
                reason: format!("{v} is not finite"),
            });
        }
    }
    Ok((sigma_h / sigma_r).ln()
        + (sigma_r * sigma_r + (mu_r - mu_h).powi(2)) / (2.0 * sigma_h * sigma_h)
        - 0.5)
}

/// Multivariate KL divergence `KL(N(μ_R, Σ_R) || N(μ_H, Σ_H))` (eq. 13):
/// `½ (tr(Σ_H⁻¹ Σ_R) + (μ_H - μ_R)ᵀ Σ_H⁻¹ (μ_H - μ_R) - k + ln(|Σ_H| / |Σ_R|))`.
/// Means have `k` values; covariances are row-major `k x k`.
///
/// # Errors
/// [`ControlError::WrongLength`] for inconsistent sizes,
/// [`ControlError::NonFinite`] for a non-finite mean,
/// [`ControlError::SingularCovariance`] / [`ControlError::NonFiniteParameter`]
/// for a covariance that is not symmetric positive definite.
pub fn kl_multivariate(mu_r: &[f64], cov_r: &[f64], mu_h: &[f64], cov_h: &[f64]) -> Result<f64> {
    let k = mu_r.len();
    for (what, got, expected) in [
        ("mu_h", mu_h.len(), k),
        ("cov_r", cov_r.len(), k * k),
        ("cov_h", cov_h.len(), k * k),
    ] {
        if got != expected {
            return Err(ControlError::WrongLength {
                what,
                expected,
                got,
            });
        }
    }
    for (what, v) in [("mu_r", mu_r), ("mu_h", mu_h)] {
        if let Some((index, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(ControlError::NonFinite { what, index, value });
        }
    }
    let (ld_r, _) = spd_logdet_inverse("robot population", k, cov_r)?;
    let (ld_h, inv_h) = spd_logdet_inverse("human population", k, cov_h)?;
    let mut tr = 0.0;
    let mut maha = 0.0;
    for i in 0..k {
        for j in 0..k {
            tr += inv_h[i * k + j] * cov_r[j * k + i];
            maha += (mu_h[i] - mu_r[i]) * inv_h[i * k + j] * (mu_h[j] - mu_r[j]);
        }
    }
    Ok(0.5 * (tr + maha - k as f64 + ld_h - ld_r))
}

/// Settings of [`MimicWeights::from_populations`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MimicWeightParams {
    /// Ridge added to the population covariances.
    pub ridge: f64,
    /// Lower bound on `λ_a` and `γ`.
    pub floor: f64,
}

impl Default for MimicWeightParams {
    fn default() -> Self {
        Self {
            ridge: 1e-6,
            floor: 1e-3,
        }
    }
}

impl MimicWeightParams {
    /// Sets the ridge.
    pub fn ridge(mut self, ridge: f64) -> Self {
        self.ridge = ridge;
        self
    }
    /// Sets the floor.
    pub fn floor(mut self, floor: f64) -> Self {
        self.floor = floor;
        self
    }
}

/// The weights of the hybrid strategy's mimic term (eq. 14): `λ_a` per
/// attribute (eq. 12) and `γ` (eq. 13).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MimicWeightsRaw", into = "MimicWeightsRaw")]
pub struct MimicWeights {
    /// `λ_a = KL(R_a || H_a)`, floored.
    pub lambda: Attr,
    /// `γ = KL(R || H)`, floored.
    pub gamma: f64,
}

#[derive(Serialize, Deserialize)]
struct MimicWeightsRaw {
    lambda: Attr,
    gamma: f64,
}

impl TryFrom<MimicWeightsRaw> for MimicWeights {
    type Error = ControlError;
    fn try_from(r: MimicWeightsRaw) -> Result<Self> {
        Self::new(r.lambda, r.gamma)
    }
}

impl From<MimicWeights> for MimicWeightsRaw {
    fn from(w: MimicWeights) -> Self {
        Self {
            lambda: w.lambda,
            gamma: w.gamma,
        }
    }
}

impl MimicWeights {
    /// Weights from a robot and a human population.
    ///
    /// # Errors
    /// [`ControlError::InvalidSetting`] for a non-positive floor or a
    /// negative ridge, [`ControlError::TooFewSamples`], and the errors of
    /// [`kl_multivariate`].
    pub fn from_populations(
        robot: &[Attr],
        human: &[Attr],
        params: MimicWeightParams,
    ) -> Result<Self> {
        if !(params.floor.is_finite() && params.floor > 0.0) {
            return Err(ControlError::InvalidSetting {
                field: "floor",
                reason: format!("{} must be finite and positive", params.floor),
            });
        }
        if !(params.ridge.is_finite() && params.ridge >= 0.0) {
            return Err(ControlError::InvalidSetting {
                field: "ridge",
                reason: format!("{} must be finite and >= 0", params.ridge),
            });
        }
        let r = Population::from_samples(robot, params.ridge)?;
        let h = Population::from_samples(human, params.ridge)?;
        let mut lambda = [0.0; DIM];
        for (a, l) in lambda.iter_mut().enumerate() {
            *l = kl_univariate(r.mean[a], r.std(a), h.mean[a], h.std(a))?.max(params.floor);
        }
        let gamma =
            kl_multivariate(&r.mean, &r.covariance, &h.mean, &h.covariance)?.max(params.floor);
        Ok(Self { lambda, gamma })
    }

    /// Weights from labelled robot and human samples (tasks pooled).
    ///
    /// # Errors
    /// As [`MimicWeights::from_populations`].
    pub fn from_samples(
        robot: &TaskSamples,
        human: &TaskSamples,
        params: MimicWeightParams,
    ) -> Result<Self> {
        Self::from_populations(&robot.pooled(), &human.pooled(), params)
    }

    /// Weights given directly (each finite and positive).
    ///
    /// # Errors
    /// [`ControlError::InvalidSetting`].
    pub fn new(lambda: Attr, gamma: f64) -> Result<Self> {
        if lambda
            .iter()
            .chain([&gamma])
            .any(|v| !(v.is_finite() && *v > 0.0))
        {
            return Err(ControlError::InvalidSetting {
                field: "lambda/gamma",
                reason: "must be finite and positive".into(),
            });
        }
        Ok(Self { lambda, gamma })
    }

    /// The coefficient `1 / (γ λ_a)` of `(R_a - H_a)²` in eq. 14.
    pub fn coefficients(&self) -> Attr {
        let mut c = [0.0; DIM];
        for (a, v) in c.iter_mut().enumerate() {
            *v = 1.0 / (self.gamma * self.lambda[a]);
        }
        c
    }
}

/// The multivariate KL divergence (eq. 13) between two tasks' Gaussians of
/// two models (e.g. the robot and human models of one task).
///
/// # Errors
/// [`ControlError::UnknownTask`] for an index out of range.
pub fn task_kl(
    robot: &GaussianTaskModel,
    robot_task: usize,
    human: &GaussianTaskModel,
    human_task: usize,
) -> Result<f64> {
    let unknown = |t: usize| ControlError::UnknownTask {
        task: format!("#{t}"),
    };
    let (mr, cr) = (
        robot
            .means()
            .get(robot_task)
            .ok_or_else(|| unknown(robot_task))?,
        robot
            .covariances()
            .get(robot_task)
            .ok_or_else(|| unknown(robot_task))?,
    );
    let (mh, ch) = (
        human
            .means()
            .get(human_task)
            .ok_or_else(|| unknown(human_task))?,
        human
            .covariances()
            .get(human_task)
            .ok_or_else(|| unknown(human_task))?,
    );
    let fr: Vec<f64> = cr.iter().flatten().copied().collect();
    let fh: Vec<f64> = ch.iter().flatten().copied().collect();
    kl_multivariate(mr, &fr, mh, &fh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn univariate_hand_worked() {
        // Same distribution: 0.
        assert_relative_eq!(kl_univariate(1.0, 2.0, 1.0, 2.0).unwrap(), 0.0);
        // N(0,1) || N(1,1): ½.
        assert_relative_eq!(kl_univariate(0.0, 1.0, 1.0, 1.0).unwrap(), 0.5);
        // N(0,1) || N(0,4) (σ_h = 2): ln 2 + 1/8 - ½.
        assert_relative_eq!(
            kl_univariate(0.0, 1.0, 0.0, 2.0).unwrap(),
            2f64.ln() + 0.125 - 0.5,
            epsilon = 1e-15
        );
        assert!(kl_univariate(0.0, 0.0, 0.0, 1.0).is_err());
    }

    #[test]
    fn multivariate_hand_worked() {
        // Diagonal: sum of univariate divergences.
        let (mr, cr) = ([0.0, 1.0], [1.0, 0.0, 0.0, 4.0]);
        let (mh, ch) = ([1.0, 1.0], [2.0, 0.0, 0.0, 1.0]);
        let expect = kl_univariate(0.0, 1.0, 1.0, 2f64.sqrt()).unwrap()
            + kl_univariate(1.0, 2.0, 1.0, 1.0).unwrap();
        assert_relative_eq!(
            kl_multivariate(&mr, &cr, &mh, &ch).unwrap(),
            expect,
            epsilon = 1e-14
        );
        // Correlated, worked by hand: Σ_R = I, Σ_H = [[2,1],[1,2]], Δμ = (1,0).
        // Σ_H⁻¹ = [[2,-1],[-1,2]]/3: tr = 4/3, maha = 2/3, ln det Σ_H = ln 3.
        let got = kl_multivariate(
            &[0.0, 0.0],
            &[1.0, 0.0, 0.0, 1.0],
            &[1.0, 0.0],
            &[2.0, 1.0, 1.0, 2.0],
        )
        .unwrap();
        assert_relative_eq!(
            got,
            0.5 * (4.0 / 3.0 + 2.0 / 3.0 - 2.0 + 3f64.ln()),
            epsilon = 1e-14
        );
        assert!(kl_multivariate(&[0.0], &[1.0], &[0.0, 0.0], &[1.0]).is_err());
        assert!(kl_multivariate(&[0.0], &[-1.0], &[0.0], &[1.0]).is_err());
    }

    #[test]
    fn weights_from_populations() {
        let mut robot = Vec::new();
        let mut human = Vec::new();
        for i in 0..50 {
            let t = i as f64 / 49.0 - 0.5;
            let mut r = [0.0; DIM];
            let mut h = [0.0; DIM];
            for a in 0..DIM {
                r[a] = t * (1.0 + a as f64 * 0.1) + ((i * 7 + a * 3) % 11) as f64 * 0.01;
                h[a] = r[a];
            }
            h[6] += 0.5; // shifted thumb closure
            robot.push(r);
            human.push(h);
        }
        let w =
            MimicWeights::from_populations(&robot, &human, MimicWeightParams::default()).unwrap();
        // Identical attributes hit the floor, the shifted one does not.
        assert_relative_eq!(w.lambda[0], 1e-3);
        assert!(w.lambda[6] > 0.1);
        assert!(w.gamma > 0.1);
        let c = w.coefficients();
        assert!(c[0] > c[6]);
        assert!(
            MimicWeights::try_from(MimicWeightsRaw {
                lambda: [1.0; DIM],
                gamma: 0.0
            })
            .is_err()
        );
        assert!(MimicWeights::new([1.0; DIM], 2.0).is_ok());
    }
}
