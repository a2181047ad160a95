//! The support region of the robot task model (DESIGN.md decision 4,
//! second wave; `docs/paper-map.md`).
//!
//! The Gaussian posterior `P_b(R)` of eq. 8 is defined everywhere, but it
//! is knowledge only where the robot task model `M_r` was fitted on data.
//! Far from every task mean the class with the widest covariance wins and
//! the literal programs of eq. 9 and 14 have spurious optima there. C1 and
//! C3 are therefore solved on the *support* of `M_r`:
//!
//! ```text
//! min_b (R - μ_b)ᵀ Σ_b⁻¹ (R - μ_b) <= χ²_d(q)
//! ```
//!
//! the union of the tasks' `q`-quantile Mahalanobis ellipsoids (`d = 9`
//! attributes; `q = 0.99` by default, threshold ≈ 21.666). The solver
//! treats each task's ellipsoid as one convex constraint and keeps the best
//! answer over the tasks (see [`crate::search`]).

use prefgrasp_kinematics::AttributeBounds;
use prefgrasp_kinematics::attributes::PALM_DIRECTION;

use crate::error::{ControlError, Result};
use crate::feasible::project;
use crate::gaussian::{Attr, DIM, GaussianTaskModel};

/// The default support quantile `q` (the 99 % ellipsoids).
pub const DEFAULT_SUPPORT_QUANTILE: f64 = 0.99;

/// Relative margin the solver keeps inside an ellipsoid when it moves a
/// point onto it, so round-off never leaves the region.
const INSIDE: f64 = 1.0 - 1e-12;

/// The `q`-quantile of the χ² distribution with `dof` degrees of freedom:
/// `2 P⁻¹(dof/2, q)` with `P` the regularised lower incomplete gamma
/// function (puruspe).
///
/// # Errors
/// [`ControlError::InvalidSetting`] (`support_quantile`) unless `0 < q < 1`
/// and `dof >= 1`.
pub fn chi_squared_quantile(q: f64, dof: usize) -> Result<f64> {
    if !(q > 0.0 && q < 1.0) {
        return Err(ControlError::InvalidSetting {
            field: "support_quantile",
            reason: format!("{q} must lie in (0, 1)"),
        });
    }
    if dof == 0 {
        return Err(ControlError::InvalidSetting {
            field: "support_quantile",
            reason: "the χ² distribution needs at least one degree of freedom".into(),
        });
    }
    let x = 2.0 * puruspe::invgammp(q, 0.5 * dof as f64);
    if !(x.is_finite() && x > 0.0) {
        return Err(ControlError::InvalidSetting {
            field: "support_quantile",
            reason: format!("the χ²_{dof} quantile of {q} is not representable ({x})"),
        });
    }
    Ok(x)
}

/// The threshold `χ²_d(q)` of a support setting (`None`: no support
/// constraint).
///
/// # Errors
/// As [`chi_squared_quantile`].
pub fn support_threshold(quantile: Option<f64>) -> Result<Option<f64>> {
    quantile.map(|q| chi_squared_quantile(q, DIM)).transpose()
}

/// Whether `x` lies in the support region: its smallest squared
/// Mahalanobis distance to a task mean and whether that is within
/// `threshold`.
///
/// # Errors
/// As [`GaussianTaskModel::mahalanobis_squared`].
pub fn support_distance(model: &GaussianTaskModel, x: &[f64]) -> Result<f64> {
    Ok(model
        .mahalanobis_squared(x)?
        .into_iter()
        .fold(f64::INFINITY, f64::min))
}

/// One task's ellipsoid `e_b(x) = (x - μ_b)ᵀ Σ_b⁻¹ (x - μ_b) <= t`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Region<'a> {
    pub model: &'a GaussianTaskModel,
    pub task: usize,
    pub threshold: f64,
}

impl Region<'_> {
    /// `e_b(x)` and its gradient `2 Σ_b⁻¹ (x - μ_b)`.
    pub fn eval(&self, x: &Attr) -> (f64, Attr) {
        let (q, y) = self.model.mahalanobis(self.task, x);
        (q, y.map(|v| 2.0 * v))
    }

    /// `e_b(x)`.
    pub fn value(&self, x: &Attr) -> f64 {
        self.model.mahalanobis(self.task, x).0
    }

    /// Whether `x` is inside.
    pub fn contains(&self, x: &Attr) -> bool {
        self.value(x) <= self.threshold
    }

    /// `Σ_b⁻¹`.
    pub fn precision(&self) -> &[[f64; DIM]; DIM] {
        &self.model.precisions()[self.task]
    }

    /// A feasible point (box, unit palm direction) inside the ellipsoid,
    /// near the feasible point `x`: `x` itself when inside; otherwise a few
    /// Newton steps on `e_b` along its gradient in the solver's metric
    /// (`s²`, the task model's spread), each followed by the projection
    /// onto the box and the unit sphere — the second-order correction of
    /// an SQP step that left the curved boundary. When that does not get
    /// inside, the non-direction attributes are moved toward the mean along
    /// the segment (the palm direction kept) as little as needed, and when
    /// the palm direction alone is too far, the whole point is moved toward
    /// the mean and re-projected. `None` when no such point is found.
    pub fn restore(&self, x: &Attr, bounds: &AttributeBounds) -> Option<Attr> {
        let s2 = self.model.attribute_scale().map(|s| s.max(1e-6).powi(2));
        self.restore_in(x, bounds, &s2)
    }

    /// [`Region::restore`] with the Newton steps taken along
    /// `metric ⊙ ∇e_b` (an inverse diagonal metric: the solver passes the
    /// inverse diagonal of its model Hessian, so the correction costs the
    /// objective as little as possible).
    pub fn restore_in(&self, x: &Attr, bounds: &AttributeBounds, metric: &Attr) -> Option<Attr> {
        if self.contains(x) {
            return Some(*x);
        }
        let t = self.threshold * INSIDE;
        let mut y = *x;
        for _ in 0..6 {
            let (e, g) = self.eval(&y);
            if e <= self.threshold {
                return Some(y);
            }
            let mut sg = [0.0; DIM];
            let mut gsg = 0.0;
            for a in 0..DIM {
                sg[a] = metric[a] * g[a];
                gsg += g[a] * sg[a];
            }
            if gsg.is_nan() || gsg <= 0.0 {
                break;
            }
            // Aim a little inside: e is convex, so the linear model
            // undershoots and the step lands just outside otherwise.
            let alpha = (e - t * (1.0 - 1e-9)) / gsg;
            let mut z = [0.0; DIM];
            for a in 0..DIM {
                z[a] = y[a] - alpha * sg[a];
            }
            y = project(&z, bounds);
        }
        if self.contains(&y) {
            return Some(y);
        }
        if let Some(y) = self.shrink_rest(x, t, bounds) {
            return Some(y);
        }
        // The palm direction is too far by itself: move the whole point
        // toward the (projected) mean, re-project, bisect on the share kept.
        let mu = project(&self.model.means()[self.task], bounds);
        let at = |s: f64| -> Attr {
            let mut y = [0.0; DIM];
            for a in 0..DIM {
                y[a] = mu[a] + s * (x[a] - mu[a]);
            }
            project(&y, bounds)
        };
        let start = self.shrink_rest(&mu, t, bounds)?;
        if !self.contains(&start) {
            return None;
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        let mut best = start;
        // 24 halvings: the share kept to 6e-8, well inside what the solver
        // runs from this start resolve.
        for _ in 0..24 {
            let m = 0.5 * (lo + hi);
            match self.shrink_rest(&at(m), t, bounds) {
                Some(y) => {
                    best = y;
                    lo = m;
                }
                None => hi = m,
            }
        }
        Some(best)
    }

    /// Moves the non-direction attributes of the feasible `x` toward the
    /// mean, `n(s) = μ_n + s (x_n - μ_n)`, to the largest `s <= 1` with
    /// `e_b <= t`; `None` if no `s` in `[0, 1]` gets there.
    fn shrink_rest(&self, x: &Attr, t: f64, bounds: &AttributeBounds) -> Option<Attr> {
        let mu = &self.model.means()[self.task];
        let p = self.precision();
        let mut d = [0.0; DIM];
        for a in 0..DIM {
            d[a] = x[a] - mu[a];
        }
        // e(s) = A s² + 2 B s + C with d = (d_dir, d_rest): C the palm
        // direction's block, A the rest's, B the cross term (P symmetric) —
        // the blocks alone, as the other components of each part are 0.
        let (dir, rest) = (PALM_DIRECTION, PALM_DIRECTION.end..DIM);
        let block = |is: std::ops::Range<usize>, js: std::ops::Range<usize>| -> f64 {
            let mut s = 0.0;
            for i in is {
                let mut r = 0.0;
                for j in js.clone() {
                    r += p[i][j] * d[j];
                }
                s += d[i] * r;
            }
            s
        };
        let (a2, b, c) = (
            block(rest.clone(), rest.clone()),
            block(dir.clone(), rest.clone()),
            block(dir.clone(), dir),
        );
        if a2 + 2.0 * b + c <= t {
            return Some(*x);
        }
        if c > t {
            return None;
        }
        let s = if a2 <= 0.0 {
            return None;
        } else {
            let disc = b * b - a2 * (c - t);
            if disc < 0.0 {
                return None;
            }
            ((-b + disc.sqrt()) / a2).clamp(0.0, 1.0)
        };
        let mut y = *x;
        for a in 0..DIM {
            if !PALM_DIRECTION.contains(&a) {
                y[a] = (mu[a] + s * d[a]).clamp(bounds.lower[a], bounds.upper[a]);
            }
        }
        (self.value(&y) <= self.threshold).then_some(y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi_squared_quantiles_match_tables() {
        // Tabulated quantiles of χ²_9 and χ²_1, χ²_2 (closed forms).
        for (q, k, want) in [
            (0.99, 9, 21.665994),
            (0.95, 9, 16.918978),
            (0.5, 9, 8.342833),
            (0.01, 9, 2.087901),
            (0.95, 1, 3.841459),
        ] {
            let got = chi_squared_quantile(q, k).unwrap();
            assert!((got - want).abs() < 1e-5, "q {q} k {k}: {got} vs {want}");
        }
        // χ²_2 quantile is -2 ln(1 - q).
        for q in [0.1, 0.5, 0.9, 0.999] {
            let got = chi_squared_quantile(q, 2).unwrap();
            assert!((got + 2.0 * (1.0_f64 - q).ln()).abs() < 1e-9 * got.max(1.0));
        }
        for bad in [0.0, 1.0, -0.1, f64::NAN, 1.5] {
            assert!(matches!(
                chi_squared_quantile(bad, 9),
                Err(ControlError::InvalidSetting {
                    field: "support_quantile",
                    ..
                })
            ));
        }
    }
}
