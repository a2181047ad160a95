//! The trade-off curves of the hybrid program's support search (C3, eq. 14
//! on the support; issue 33).
//!
//! When the operator's intent is certain but the mimic optimum lies in
//! another task's ellipsoid `b`, the posterior there is saturated and a
//! local run stays at the mimic optimum. The better point, if any, lies on
//! `b`'s boundary on the side facing another task `c`, where `c`'s
//! posterior has already risen: the intended task, or any other one (for an
//! intent on a third task, `½ Σ (P - T)²` falls from 1 at `P = e_b` to 0.75
//! at `P = (e_b + e_c) / 2`). The intent term depends on the point mostly
//! through the log-odds `(e_b - e_c) / 2` of the two tasks, so on `b`'s
//! boundary (`e_b = t`) it is a function `φ(e_c)`, and a boundary optimum of
//! `m + φ(e_c)` (`m` the mimic term) satisfies `∇m + φ' ∇e_c + λ ∇e_b = 0`:
//! it is the point
//!
//! ```text
//! x(α) = argmin { m(x) + α e_c(x) : e_b(x) <= t }   (box and unit sphere relaxed)
//! ```
//!
//! of the curve for `α = φ'`. The search walks the curve on a grid of `α`
//! and starts a local run from its lowest interior local minimum.
//!
//! Each point is cheap: with `A = W + α Σ_c⁻¹` (`W` the mimic weights) and
//! the generalised eigenvectors `V` of `(Σ_b⁻¹, A)` (`Vᵀ A V = I`,
//! `Vᵀ Σ_b⁻¹ V = D`), all command-independent and kept, the stationarity
//! condition `(A + λ Σ_b⁻¹) x = W H + α Σ_c⁻¹ μ_c + λ Σ_b⁻¹ μ_b` becomes
//! `x = μ_b + V y`, `y_i = z_i / (1 + λ d_i)` with `z = Vᵀ W (H - μ_b) +
//! α Vᵀ Σ_c⁻¹ (μ_c - μ_b)`, and `e_b(x) = Σ_i d_i y_i²`: the multiplier `λ`
//! is the root of a scalar secular equation (Newton on `1/√e_b`, as for a
//! trust-region step).

use std::sync::OnceLock;

use faer::{Mat, Side};

use crate::gaussian::{Attr, DIM, GaussianTaskModel, Matrix};

/// The curve's `α` grid: quarter decades from 1e-3 to 1e3, relative to
/// `tr(W) / tr(Σ_c⁻¹)`.
const GRID: std::ops::RangeInclusive<i32> = -12..=12;

/// One `α` of one pair's curve, command-independent.
struct Point {
    /// The generalised eigenvalues `d`.
    d: Attr,
    /// The generalised eigenvectors `V` (columns).
    v: Matrix,
    /// `Vᵀ W`.
    g: Matrix,
    /// `α Vᵀ Σ_c⁻¹ (μ_c - μ_b)`.
    q: Attr,
}

/// The curves of one task model, threshold and set of mimic weights, made
/// per pair `(b, c)` when first asked for.
pub(crate) struct Curves {
    weights: Attr,
    tasks: usize,
    pairs: Vec<OnceLock<Option<Vec<Point>>>>,
}

impl Curves {
    /// Empty curves for `tasks` tasks and the mimic weights `weights`.
    pub fn new(tasks: usize, weights: Attr) -> Self {
        Self {
            weights,
            tasks,
            pairs: (0..tasks * tasks).map(|_| OnceLock::new()).collect(),
        }
    }

    /// The mimic weights these curves were made for.
    pub fn weights(&self) -> &Attr {
        &self.weights
    }

    /// The points of the curve between region `b` and task `c` for the
    /// operator's grasp `h`, in the order of the grid (`None` where a
    /// factorisation failed, or for `b == c`).
    pub fn points(
        &self,
        model: &GaussianTaskModel,
        b: usize,
        c: usize,
        h: &Attr,
        t: f64,
    ) -> Option<Vec<Attr>> {
        if b == c || b >= self.tasks || c >= self.tasks {
            return None;
        }
        let pair = self.pairs[b * self.tasks + c]
            .get_or_init(|| make_pair(model, &self.weights, b, c))
            .as_ref()?;
        let mb = &model.means()[b];
        let dh: Attr = std::array::from_fn(|i| h[i] - mb[i]);
        Some(pair.iter().map(|p| p.at(&dh, mb, t)).collect())
    }
}

impl Point {
    /// The curve point for `H - μ_b = dh`.
    fn at(&self, dh: &Attr, mb: &Attr, t: f64) -> Attr {
        let mut z = self.q;
        for (i, zi) in z.iter_mut().enumerate() {
            *zi += (0..DIM).map(|j| self.g[i][j] * dh[j]).sum::<f64>();
        }
        let e = |lam: f64| -> (f64, f64) {
            let mut e = 0.0;
            let mut de = 0.0;
            for i in 0..DIM {
                let s = 1.0 + lam * self.d[i];
                let y = z[i] / s;
                e += self.d[i] * y * y;
                de -= 2.0 * self.d[i] * self.d[i] * y * y / s;
            }
            (e, de)
        };
        let mut lam = 0.0;
        let (mut ev, mut de) = e(lam);
        // Newton on ψ(λ) = 1/√e(λ) - 1/√t from λ = 0 (left of the root:
        // ψ is increasing and concave there, so the iterates rise to it).
        for _ in 0..50 {
            if ev <= t * (1.0 + 1e-9) || de >= 0.0 {
                break;
            }
            let psi = 1.0 / ev.sqrt() - 1.0 / t.sqrt();
            let dpsi = -0.5 * de / (ev * ev.sqrt());
            let step = -psi / dpsi;
            if !(step.is_finite() && step > 0.0) {
                break;
            }
            lam += step;
            (ev, de) = e(lam);
        }
        let mut x = *mb;
        for i in 0..DIM {
            let mut v = 0.0;
            for k in 0..DIM {
                v += self.v[i][k] * z[k] / (1.0 + lam * self.d[k]);
            }
            x[i] += v;
        }
        x
    }
}

/// The command-independent part of every grid point of the pair `(b, c)`.
fn make_pair(model: &GaussianTaskModel, w: &Attr, b: usize, c: usize) -> Option<Vec<Point>> {
    let (pb, pc) = (&model.precisions()[b], &model.precisions()[c]);
    let (mb, mc) = (&model.means()[b], &model.means()[c]);
    let trace_c: f64 = (0..DIM).map(|i| pc[i][i]).sum();
    let unit = w.iter().sum::<f64>() / trace_c;
    if !(unit.is_finite() && unit > 0.0) {
        return None;
    }
    let dm: Attr = std::array::from_fn(|i| mc[i] - mb[i]);
    let pc_dm: Attr = std::array::from_fn(|i| (0..DIM).map(|j| pc[i][j] * dm[j]).sum());
    GRID.map(|k| {
        let alpha = unit * 10f64.powf(f64::from(k) / 4.0);
        let a = Mat::<f64>::from_fn(DIM, DIM, |i, j| {
            alpha * pc[i][j] + if i == j { w[i] } else { 0.0 }
        });
        let l = a.llt(Side::Lower).ok()?;
        let l = l.L();
        // M = L⁻¹ Σ_b⁻¹ L⁻ᵀ, then V = L⁻ᵀ U.
        let pbm = Mat::<f64>::from_fn(DIM, DIM, |i, j| pb[i][j]);
        // L⁻¹ by faer's triangular solve against the identity.
        let mut linv = Mat::<f64>::identity(DIM, DIM);
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
            l,
            linv.as_mut(),
            faer::Par::Seq,
        );
        let m = &linv * &pbm * linv.transpose();
        let m = Mat::<f64>::from_fn(DIM, DIM, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
        let evd = m.self_adjoint_eigen(Side::Lower).ok()?;
        let (s, u) = (evd.S(), evd.U());
        let vmat = linv.transpose() * u;
        let mut d = [0.0; DIM];
        let mut v = [[0.0; DIM]; DIM];
        let mut g = [[0.0; DIM]; DIM];
        let mut q = [0.0; DIM];
        for kk in 0..DIM {
            d[kk] = s[kk];
            if !(d[kk].is_finite() && d[kk] > 0.0) {
                return None;
            }
            for i in 0..DIM {
                v[i][kk] = vmat[(i, kk)];
                g[kk][i] = vmat[(i, kk)] * w[i];
                q[kk] += alpha * vmat[(i, kk)] * pc_dm[i];
            }
        }
        Some(Point { d, v, g, q })
    })
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gaussian::GaussianTaskModel;
    use crate::task::TaskSet;

    /// A two-task model with the given means and covariances.
    fn model(means: [Attr; 2], covs: [Matrix; 2]) -> GaussianTaskModel {
        GaussianTaskModel::from_parts(
            TaskSet::new(["a", "b"]).unwrap(),
            means.to_vec(),
            covs.to_vec(),
            vec![0.5, 0.5],
        )
        .unwrap()
    }

    #[test]
    fn curve_points_solve_their_stationarity_on_the_boundary() {
        let mut ca = [[0.0; DIM]; DIM];
        let mut cb = [[0.0; DIM]; DIM];
        for i in 0..DIM {
            ca[i][i] = 0.01 * (1.0 + i as f64);
            cb[i][i] = 0.02 / (1.0 + i as f64);
            if i > 0 {
                ca[i][i - 1] = 0.002;
                ca[i - 1][i] = 0.002;
            }
        }
        let ma = [0.0; DIM];
        let mut mc = [0.0; DIM];
        mc[0] = 1.0;
        mc[4] = -0.5;
        let m = model([ma, mc], [ca, cb]);
        let w: Attr = std::array::from_fn(|i| 1.0 + 0.1 * i as f64);
        let mut h = [0.0; DIM];
        h[1] = 0.1;
        h[3] = -0.05;
        let t = 21.666;
        let curves = Curves::new(2, w);
        let pts = curves.points(&m, 0, 1, &h, t).unwrap();
        assert_eq!(pts.len(), GRID.count());
        let (pb, pc) = (&m.precisions()[0], &m.precisions()[1]);
        let unit = w.iter().sum::<f64>() / (0..DIM).map(|i| pc[i][i]).sum::<f64>();
        for (k, x) in GRID.zip(&pts) {
            let alpha = unit * 10f64.powf(f64::from(k) / 4.0);
            let e = m.mahalanobis(0, x).0;
            assert!(e <= t * (1.0 + 1e-8), "inside: {e}");
            // ∇m + α ∇e_c = -λ ∇e_b with λ >= 0, λ = 0 unless on the boundary.
            let gm: Attr = std::array::from_fn(|i| {
                2.0 * w[i] * (x[i] - h[i])
                    + 2.0 * alpha * (0..DIM).map(|j| pc[i][j] * (x[j] - mc[j])).sum::<f64>()
            });
            let gb: Attr = std::array::from_fn(|i| {
                2.0 * (0..DIM).map(|j| pb[i][j] * (x[j] - ma[j])).sum::<f64>()
            });
            let lam = -(0..DIM).map(|i| gm[i] * gb[i]).sum::<f64>()
                / (0..DIM).map(|i| gb[i] * gb[i]).sum::<f64>();
            // The size of the terms that cancel.
            let scale = (0..DIM)
                .map(|i| {
                    (2.0 * w[i] * (x[i] - h[i])).abs()
                        + (gm[i] - 2.0 * w[i] * (x[i] - h[i])).abs()
                        + (lam * gb[i]).abs()
                })
                .fold(1e-300, f64::max);
            let resid = (0..DIM)
                .map(|i| (gm[i] + lam * gb[i]).abs())
                .fold(0.0, f64::max);
            assert!(
                resid <= 1e-6 * scale,
                "α #{k}: stationarity residual {resid} of {scale}"
            );
            if e < t * (1.0 - 1e-6) {
                assert!(lam.abs() <= 1e-6 * (1.0 + lam.abs()), "inside, λ {lam}");
            } else {
                assert!(lam >= -1e-9, "λ {lam} < 0");
            }
        }
        // Small α: near the mimic optimum H (inside here); large α: near
        // the boundary point closest to c's mean.
        assert!(m.mahalanobis(0, &pts[0]).0 < t);
        assert!((m.mahalanobis(0, &pts[pts.len() - 1]).0 - t).abs() <= 1e-6 * t);
    }
}
