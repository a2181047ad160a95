//! The local solver of the intent (eq. 9) and hybrid (eq. 14) programs:
//! sequential quadratic programming (SQP) whose small QP subproblems a dense
//! primal active-set method solves, with clarabel as its fallback and as an
//! option ([`QpBackend`]; DESIGN.md decision 4). The global search that
//! chooses the starts and the support regions is [`crate::search`].
//!
//! At an iterate `x` (feasible: inside the box, unit palm direction, inside
//! the support ellipsoid `e_b(x) <= t` of the region searched) the
//! objective `f(x) = ½ Σ_b (P_b(x) - T_b)² + Σ_a w_a (x_a - H_a)²` is
//! modelled by its Gauss-Newton quadratic: gradient `g = Jᵀ(P - T) +
//! 2 w ⊙ (x - H)`, Hessian `JᵀJ + 2 diag(w)`, plus the curvature the unit
//! sphere adds along its tangent (`max(0, -g_dir·x_dir)` on the
//! palm-direction block), the curvature of the support constraint
//! (`2 λ Σ_b⁻¹`, `λ` its multiplier at the last step) and a Levenberg
//! damping `μ D`. The QP
//!
//! ```text
//! min_d ½ dᵀ B d + gᵀ d   s.t.  L - x <= d <= U - x,   x_dirᵀ d_dir = 0,
//!                               e_b(x) + ∇e_b(x)ᵀ d <= t
//! ```
//!
//! (the unit-norm and the ellipsoid constraints linearised) is solved in
//! coordinates scaled by the task model's per-attribute spread `s`, with a
//! trust region `|d_a| <= Δ s_a` added to the box. The step is taken with
//! an Armijo backtracking line search on `f`; each trial point is projected
//! back onto the unit sphere inside its box and, if it left the ellipsoid,
//! moved back into it toward the task mean. The damping and the trust
//! radius adapt: a failed step raises `μ` and shrinks `Δ`, full steps lower
//! `μ` and, at the trust boundary, widen `Δ`. The trust region matters
//! because the task posterior is flat far from the decision boundaries:
//! without it a Gauss-Newton step driven by the mimic term alone jumps
//! across the region where the intent is satisfied. A run stops when the
//! KKT residual — the largest component of the scaled projected-gradient
//! step onto the linearised feasible set — falls below
//! [`SqpSettings::kkt_tolerance`]; a point that passes only because the
//! posterior is saturated there is reported as [`SolveStatus::Flat`].

use std::time::{Duration, Instant};

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use prefgrasp_kinematics::AttributeBounds;
use prefgrasp_kinematics::attributes::PALM_DIRECTION;
use serde::{Deserialize, Serialize};

use crate::error::{ControlError, Result};
use crate::feasible::{project, project_linearised, violation};
use crate::gaussian::{Attr, DIM, GaussianTaskModel};
use crate::support::Region;

/// Which QP solver solves the SQP subproblems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum QpBackend {
    /// clarabel's interior-point solver for every subproblem, set up once
    /// per solve and updated in place (`update_P`, `update_q`, `update_A`,
    /// `update_b`; presolve off) for every further subproblem.
    Clarabel,
    /// A dense primal active-set method for this QP's structure (box plus
    /// one equality, 9 variables), with clarabel as the fallback whenever
    /// it does not finish. The same solutions as [`QpBackend::Clarabel`]
    /// (tested on random QPs and on whole solves) in about a tenth of the
    /// time: the default, because clarabel alone misses the 1 ms budget
    /// for the three strategies (see `docs/benchmarks.md`).
    #[default]
    ActiveSet,
}

/// Settings of the SQP solver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SqpSettings {
    /// SQP iterations per start.
    pub max_iterations: usize,
    /// Stop when the scaled KKT residual is at most this.
    pub kkt_tolerance: f64,
    /// Starts the SQP runs from in each support region besides the warm
    /// start and the continuation's ends: the best candidates by objective
    /// value (the operator's grasp, the task means and the scan along the
    /// segments between them; see [`crate::search`]).
    pub max_starts: usize,
    /// Points scanned along each segment between the operator's grasp and
    /// a task mean and between two task means.
    #[serde(default = "default_scan_points")]
    pub scan_points: usize,
    /// A budget of SQP runs per search, for a control loop whose cycle
    /// must end in time: `None` (the default) runs every start the search
    /// chooses; `Some(n)` stops after `n` runs (a run handed on to another
    /// task's ellipsoid counts again; the continuation's stages do not) and
    /// returns the best point found. With a warm start from the previous
    /// cycle the first runs are the warm start's, the hybrid's
    /// continuation in `κ` is skipped (the warm start is where a chain
    /// would lead), and so are the starts scanned from the command toward
    /// each task's mean (every region keeps the command and its mean as
    /// starts), so a budget trades the search's global reach in one
    /// cycle for a bounded cycle; what it costs is measured in
    /// `docs/benchmarks.md` (`teleop_stream`).
    #[serde(default)]
    pub max_runs: Option<usize>,
    /// Initial Levenberg damping `μ` (relative to the scaled metric).
    pub initial_damping: f64,
    /// Initial trust radius: the largest change of one attribute in one
    /// step, in units of its spread (the task model's pooled standard
    /// deviation).
    pub initial_trust_radius: f64,
    /// Largest trust radius.
    pub max_trust_radius: f64,
    /// Armijo sufficient-decrease constant.
    pub armijo: f64,
    /// Halvings of the step before the damping is raised instead.
    pub max_backtracks: usize,
    /// The QP solver.
    pub backend: QpBackend,
}

fn default_scan_points() -> usize {
    7
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 30,
            kkt_tolerance: 1e-6,
            max_starts: 1,
            scan_points: default_scan_points(),
            max_runs: None,
            initial_damping: 1e-3,
            initial_trust_radius: 1.0,
            max_trust_radius: 10.0,
            armijo: 1e-4,
            max_backtracks: 8,
            backend: QpBackend::ActiveSet,
        }
    }
}

impl SqpSettings {
    /// Sets the iterations per start.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }
    /// Sets the KKT tolerance.
    pub fn kkt_tolerance(mut self, tol: f64) -> Self {
        self.kkt_tolerance = tol;
        self
    }
    /// Sets the number of starts optimised.
    pub fn max_starts(mut self, n: usize) -> Self {
        self.max_starts = n;
        self
    }
    /// Sets the budget of SQP runs per search ([`SqpSettings::max_runs`]).
    pub fn max_runs(mut self, n: Option<usize>) -> Self {
        self.max_runs = n;
        self
    }
    /// Sets the points scanned per segment.
    pub fn scan_points(mut self, n: usize) -> Self {
        self.scan_points = n;
        self
    }
    /// Sets the QP backend.
    pub fn backend(mut self, backend: QpBackend) -> Self {
        self.backend = backend;
        self
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`ControlError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, reason: String| Err(ControlError::InvalidSetting { field, reason });
        if self.max_starts == 0 {
            return bad("max_starts", "must be at least 1".into());
        }
        if self.max_runs == Some(0) {
            return bad("max_runs", "a budget must allow at least 1 run".into());
        }
        if !(self.kkt_tolerance.is_finite() && self.kkt_tolerance > 0.0) {
            return bad(
                "kkt_tolerance",
                format!("{} must be positive", self.kkt_tolerance),
            );
        }
        if !(self.initial_damping.is_finite() && self.initial_damping > 0.0) {
            return bad(
                "initial_damping",
                format!("{} must be positive", self.initial_damping),
            );
        }
        if !(self.initial_trust_radius.is_finite()
            && self.initial_trust_radius > 0.0
            && self.max_trust_radius >= self.initial_trust_radius
            && self.max_trust_radius.is_finite())
        {
            return bad(
                "initial_trust_radius",
                format!(
                    "{} and max_trust_radius {} must be positive and ordered",
                    self.initial_trust_radius, self.max_trust_radius
                ),
            );
        }
        if !(self.armijo > 0.0 && self.armijo < 0.5) {
            return bad("armijo", format!("{} must be in (0, 0.5)", self.armijo));
        }
        Ok(())
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum SolveStatus {
    /// The KKT residual fell below the tolerance.
    Converged,
    /// A closed-form answer (the mimic strategy's projection).
    ClosedForm,
    /// No step decreased the objective, or the objective moved by less than
    /// `1e-8` (relative to `1 + |f|`) over five iterations, although the
    /// KKT residual is above the tolerance; the best feasible point is
    /// returned.
    Stalled,
    /// The iteration limit was reached; the best feasible point is returned.
    MaxIterations,
    /// The KKT test holds only because the task posterior is saturated
    /// there (its gradient vanishes while `P(R)` is far from `T`): a point
    /// in a flat region, not a certified optimum. The global search found
    /// nothing better.
    Flat,
}

impl SolveStatus {
    /// Whether the solve reached its optimality test.
    pub fn is_optimal(self) -> bool {
        matches!(self, SolveStatus::Converged | SolveStatus::ClosedForm)
    }
}

/// What a solve did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// How it ended (for the returned point's run).
    pub status: SolveStatus,
    /// SQP iterations, all starts together.
    pub iterations: usize,
    /// QP subproblems solved.
    pub qp_solves: usize,
    /// Starts evaluated.
    pub starts: usize,
    /// Starts the SQP ran from.
    pub starts_optimised: usize,
    /// The objective at the returned point.
    pub objective: f64,
    /// The scaled KKT residual at the returned point (0 for closed forms).
    pub kkt_residual: f64,
    /// Largest violation of the bounds or of the unit palm direction.
    pub max_violation: f64,
    /// Support regions (task ellipsoids) searched; 0 for the literal
    /// program without support constraint and for closed forms.
    #[serde(default)]
    pub regions: usize,
    /// Local runs that ended at a saturated flat point
    /// ([`SolveStatus::Flat`]); the answer is another run's unless all
    /// were flat.
    #[serde(default)]
    pub flat_runs: usize,
    /// The task whose support ellipsoid the answer was found in (`None`
    /// without support constraint and for closed forms).
    #[serde(default)]
    pub support_task: Option<usize>,
    /// Local runs started from a trade-off curve of the hybrid program
    /// (issue 33; `crate::search`), probes included: run from the regions
    /// whose best run's intent term is at least 1e-3 but saturated. 0
    /// elsewhere.
    #[serde(default)]
    pub curve_runs: usize,
    /// Wall-clock time.
    pub elapsed: Duration,
}

/// The tasks' posterior `P_b(x)` (eq. 8) and, with `jacobian`, its
/// Jacobian, passed to `f` (the Jacobian empty without): in stack buffers
/// for up to `P` tasks (`J` with the Jacobian), the usual few, and on the
/// heap for more.
fn with_posterior<const P: usize, const J: usize, R>(
    model: &GaussianTaskModel,
    x: &Attr,
    jacobian: bool,
    f: impl FnOnce(&[f64], &[Attr]) -> R,
) -> R {
    let nb = model.task_count();
    let nj = if jacobian { nb } else { 0 };
    let (mut ps, mut js) = ([0.0; P], [[0.0; DIM]; J]);
    let (mut ph, mut jh);
    let (p, j): (&mut [f64], &mut [Attr]) = if nb <= P && nj <= J {
        (&mut ps[..nb], &mut js[..nj])
    } else {
        ph = vec![0.0; nb];
        jh = vec![[0.0; DIM]; nj];
        (&mut ph, &mut jh)
    };
    model.eval(x, p, if jacobian { Some(&mut *j) } else { None });
    f(p, j)
}

/// The objective of eq. 9 (no mimic term) or eq. 14.
pub(crate) struct Objective<'a> {
    pub model: &'a GaussianTaskModel,
    pub target: &'a [f64],
    /// `(w_a, H_a)`: the mimic term `Σ_a w_a (x_a - H_a)²`.
    pub mimic: Option<(Attr, Attr)>,
}

struct Eval {
    f: f64,
    g: Attr,
    /// Gauss-Newton Hessian (unscaled).
    b: [[f64; DIM]; DIM],
}

impl Objective<'_> {
    pub fn value(&self, x: &Attr) -> f64 {
        let mut f = with_posterior::<16, 0, _>(self.model, x, false, |p, _| {
            0.5 * p
                .iter()
                .zip(self.target)
                .map(|(a, t)| (a - t) * (a - t))
                .sum::<f64>()
        });
        if let Some((w, h)) = &self.mimic {
            for a in 0..DIM {
                f += w[a] * (x[a] - h[a]).powi(2);
            }
        }
        f
    }

    /// Whether the task posterior is saturated at `x` and nothing else
    /// shapes the objective there: no mimic term, every scaled component
    /// of the posterior's Jacobian below `1e-9` while `max_b |P_b - T_b|`
    /// is at least `1e-3` — the intent term is flat and tells nothing.
    pub fn saturated(&self, x: &Attr, scale: &Attr) -> bool {
        // With a mimic term the point is a strict local minimum of the
        // program whatever the posterior does (the mimic term's curvature
        // and, on the support's boundary, its multiplier certify it).
        if self
            .mimic
            .as_ref()
            .is_some_and(|(w, _)| w.iter().any(|&c| c > 0.0))
        {
            return false;
        }
        with_posterior::<8, 8, _>(self.model, x, true, |p, j| {
            let miss = p
                .iter()
                .zip(self.target)
                .map(|(a, t)| (a - t).abs())
                .fold(0.0, f64::max);
            let slope = j
                .iter()
                .flat_map(|row| row.iter().zip(scale).map(|(v, s)| (v * s).abs()))
                .fold(0.0, f64::max);
            miss >= 1e-3 && slope < 1e-9
        })
    }

    /// Whether the intent term `I = ½ Σ_b (P_b - T_b)²` at `x` is at least
    /// `gate` while it no longer pulls: its gradient in scaled coordinates
    /// is below `1e-3 I` in every component (the posterior is saturated
    /// there, so a local run cannot tell where the intent could be met;
    /// issue 33).
    pub fn intent_stalled(&self, x: &Attr, scale: &Attr, gate: f64) -> bool {
        with_posterior::<8, 8, _>(self.model, x, true, |p, j| {
            let mut term = 0.0;
            let mut g = [0.0; DIM];
            for k in 0..p.len() {
                let r = p[k] - self.target[k];
                term += 0.5 * r * r;
                for a in 0..DIM {
                    g[a] += r * j[k][a];
                }
            }
            term >= gate && (0..DIM).all(|a| (g[a] * scale[a]).abs() < 1e-3 * term)
        })
    }

    fn eval(&self, x: &Attr) -> Eval {
        let (mut f, mut g, mut b) = with_posterior::<8, 8, _>(self.model, x, true, |p, j| {
            let mut f = 0.0;
            let mut g = [0.0; DIM];
            let mut b = [[0.0; DIM]; DIM];
            for k in 0..p.len() {
                let r = p[k] - self.target[k];
                f += 0.5 * r * r;
                for a in 0..DIM {
                    g[a] += j[k][a] * r;
                    for c in 0..DIM {
                        b[a][c] += j[k][a] * j[k][c];
                    }
                }
            }
            (f, g, b)
        });
        if let Some((w, h)) = &self.mimic {
            for a in 0..DIM {
                let d = x[a] - h[a];
                f += w[a] * d * d;
                g[a] += 2.0 * w[a] * d;
                b[a][a] += 2.0 * w[a];
            }
        }
        Eval { f, g, b }
    }
}

/// The scaled QP: `min ½ δᵀ H δ + qᵀ δ` s.t. `lo <= δ <= hi`, `cᵀ δ_dir = 0`
/// and, with a support region, the linearised ellipsoid `aᵀ δ <= β`
/// (`β >= 0`, so `δ = 0` is feasible).
struct Qp {
    h: [[f64; DIM]; DIM],
    q: Attr,
    lo: Attr,
    hi: Attr,
    c: [f64; 3],
    g: Option<(Attr, f64)>,
}

const ROWS: usize = 2 + 2 * DIM;

struct ClarabelQp {
    solver: DefaultSolver<f64>,
}

fn p_values(h: &[[f64; DIM]; DIM]) -> Vec<f64> {
    let mut v = Vec::with_capacity(DIM * (DIM + 1) / 2);
    for j in 0..DIM {
        for row in h.iter().take(j + 1) {
            v.push(row[j]);
        }
    }
    v
}

fn a_values(qp: &Qp) -> Vec<f64> {
    let mut v = Vec::with_capacity(3 + 3 * DIM);
    for j in 0..DIM {
        if j < 3 {
            v.push(qp.c[j]);
        }
        v.push(1.0);
        v.push(-1.0);
        // The support row; a zero row `0 <= 1` without a region.
        v.push(qp.g.map_or(0.0, |(a, _)| a[j]));
    }
    v
}

fn b_values(qp: &Qp) -> Vec<f64> {
    let mut b = vec![0.0; ROWS];
    for a in 0..DIM {
        b[1 + a] = qp.hi[a];
        b[1 + DIM + a] = -qp.lo[a];
    }
    b[1 + 2 * DIM] = qp.g.map_or(1.0, |(_, beta)| beta.max(0.0));
    b
}

impl ClarabelQp {
    fn new(qp: &Qp) -> Result<Self> {
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        for j in 0..DIM {
            rowval.extend(0..=j);
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(DIM, DIM, colptr, rowval, p_values(&qp.h));
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        for j in 0..DIM {
            if j < 3 {
                rowval.push(0);
            }
            rowval.push(1 + j);
            rowval.push(1 + DIM + j);
            rowval.push(1 + 2 * DIM);
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(ROWS, DIM, colptr, rowval, a_values(qp));
        let cones: [SupportedConeT<f64>; 2] = [ZeroConeT(1), NonnegativeConeT(2 * DIM + 1)];
        let settings = DefaultSettings {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            max_iter: 100,
            ..DefaultSettings::default()
        };
        let solver =
            DefaultSolver::new(&p, &qp.q, &a, &b_values(qp), &cones, settings).map_err(|e| {
                ControlError::Solver {
                    message: e.to_string(),
                }
            })?;
        Ok(Self { solver })
    }

    fn update(&mut self, qp: &Qp) -> Result<()> {
        let err = |e: clarabel::solver::DataUpdateError| ControlError::Solver {
            message: e.to_string(),
        };
        self.solver.update_P(&p_values(&qp.h)).map_err(err)?;
        self.solver.update_q(&qp.q.to_vec()).map_err(err)?;
        self.solver.update_A(&a_values(qp)).map_err(err)?;
        self.solver.update_b(&b_values(qp)).map_err(err)?;
        Ok(())
    }

    /// The solution and the support row's multiplier.
    fn solve(&mut self) -> Option<(Attr, f64)> {
        self.solver.solve();
        let s = &self.solver.solution;
        match s.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x: Attr = s.x.as_slice().try_into().ok()?;
                let lam = s.z.get(1 + 2 * DIM).copied().unwrap_or(0.0).max(0.0);
                x.iter().all(|v| v.is_finite()).then_some((x, lam))
            }
            _ => None,
        }
    }
}

/// Solves a small dense linear system by Gaussian elimination with partial
/// pivoting; `None` if singular.
fn dense_solve(m: &mut [[f64; DIM + 2]], rhs: &mut [f64], n: usize) -> bool {
    for col in 0..n {
        let mut piv = col;
        for r in col + 1..n {
            if m[r][col].abs() > m[piv][col].abs() {
                piv = r;
            }
        }
        if m[piv][col].abs() <= 1e-300 || m[piv][col].is_nan() {
            return false;
        }
        m.swap(col, piv);
        rhs.swap(col, piv);
        for r in col + 1..n {
            let f = m[r][col] / m[col][col];
            if f != 0.0 {
                for k in col..n {
                    m[r][k] -= f * m[col][k];
                }
                rhs[r] -= f * rhs[col];
            }
        }
    }
    for col in (0..n).rev() {
        let mut s = rhs[col];
        for k in col + 1..n {
            s -= m[col][k] * rhs[k];
        }
        rhs[col] = s / m[col][col];
    }
    true
}

/// Primal active-set method for [`Qp`] (`H` positive definite), from the
/// feasible point `δ = 0`: the working set holds bounds, the tangent-plane
/// equality and, when it blocks a step, the support row. Returns the
/// solution and the support row's multiplier (0 when it is inactive);
/// `None` if it does not finish.
fn active_set(qp: &Qp) -> Option<(Attr, f64)> {
    #[derive(Clone, Copy, PartialEq)]
    enum W {
        Free,
        Lower,
        Upper,
    }
    let mut x = [0.0; DIM];
    let mut w = [W::Free; DIM];
    for a in 0..DIM {
        if qp.hi[a] - qp.lo[a] <= 0.0 {
            w[a] = W::Lower;
            x[a] = qp.lo[a];
        }
    }
    let (ga, gb) = match qp.g {
        Some((a, b)) => (a, b.max(0.0)),
        None => ([0.0; DIM], f64::INFINITY),
    };
    let gnorm = ga.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let mut g_on = false;
    let cnorm = qp.c.iter().map(|v| v.abs()).fold(0.0, f64::max);
    for _ in 0..80 {
        let mut free = [0usize; DIM];
        let mut nf = 0;
        for a in 0..DIM {
            if w[a] == W::Free {
                free[nf] = a;
                nf += 1;
            }
        }
        let free = &free[..nf];
        let with_eq = free
            .iter()
            .any(|&a| a < 3 && qp.c[a].abs() > 1e-12 * cnorm.max(1e-300));
        let with_g = g_on && free.iter().any(|&a| ga[a].abs() > 1e-12 * gnorm);
        let ie = nf;
        let ig = nf + usize::from(with_eq);
        let n = ig + usize::from(with_g);
        let mut m = [[0.0; DIM + 2]; DIM + 2];
        let mut rhs = [0.0; DIM + 2];
        for (r, &a) in free.iter().enumerate() {
            let mut s = -qp.q[a];
            for b in 0..DIM {
                if w[b] != W::Free {
                    s -= qp.h[a][b] * x[b];
                }
            }
            rhs[r] = s;
            for (k, &b) in free.iter().enumerate() {
                m[r][k] = qp.h[a][b];
            }
            if with_eq && a < 3 {
                m[r][ie] = qp.c[a];
                m[ie][r] = qp.c[a];
            }
            if with_g {
                m[r][ig] = ga[a];
                m[ig][r] = ga[a];
            }
        }
        if with_eq {
            let mut s = 0.0;
            for (b, &cb) in qp.c.iter().enumerate() {
                if w[b] != W::Free {
                    s -= cb * x[b];
                }
            }
            rhs[ie] = s;
        }
        if with_g {
            let mut s = gb;
            for b in 0..DIM {
                if w[b] != W::Free {
                    s -= ga[b] * x[b];
                }
            }
            rhs[ig] = s;
        }
        if n > 0 && !dense_solve(&mut m[..n], &mut rhs[..n], n) {
            return None;
        }
        let nu = if with_eq { rhs[ie] } else { 0.0 };
        let lam = if with_g { rhs[ig] } else { 0.0 };
        // Step toward the equality-constrained minimiser.
        let mut p = [0.0; DIM];
        let mut pmax = 0.0_f64;
        for (r, &a) in free.iter().enumerate() {
            p[a] = rhs[r] - x[a];
            pmax = pmax.max(p[a].abs());
        }
        let xmax = x.iter().map(|v| v.abs()).fold(1.0, f64::max);
        if pmax > 1e-13 * xmax {
            let mut alpha = 1.0;
            let mut block = None;
            for &a in free {
                if p[a] > 0.0 {
                    let t = (qp.hi[a] - x[a]) / p[a];
                    if t < alpha {
                        alpha = t.max(0.0);
                        block = Some((a, W::Upper));
                    }
                } else if p[a] < 0.0 {
                    let t = (qp.lo[a] - x[a]) / p[a];
                    if t < alpha {
                        alpha = t.max(0.0);
                        block = Some((a, W::Lower));
                    }
                }
            }
            let mut g_block = false;
            if !g_on && qp.g.is_some() {
                let ap: f64 = (0..DIM).map(|a| ga[a] * p[a]).sum();
                if ap > 0.0 {
                    let ax: f64 = (0..DIM).map(|a| ga[a] * x[a]).sum();
                    let t = ((gb - ax) / ap).max(0.0);
                    if t < alpha {
                        alpha = t;
                        g_block = true;
                        block = None;
                    }
                }
            }
            for &a in free {
                x[a] += alpha * p[a];
            }
            if g_block {
                g_on = true;
                continue;
            } else if let Some((a, side)) = block {
                w[a] = side;
                x[a] = if side == W::Upper { qp.hi[a] } else { qp.lo[a] };
                continue;
            }
            // A full step reaches the working set's minimiser, whose
            // multipliers `nu` and `lam` this solve has given: the check below
            // needs no second solve.
        }
        // Multipliers of the working bounds and of the support row.
        let mut worst = None;
        let mut worst_v = 0.0;
        for a in 0..DIM {
            if w[a] == W::Free || qp.hi[a] - qp.lo[a] <= 0.0 {
                continue;
            }
            let mut grad = qp.q[a] + if a < 3 && with_eq { nu * qp.c[a] } else { 0.0 };
            grad += lam * ga[a];
            for b in 0..DIM {
                grad += qp.h[a][b] * x[b];
            }
            // Lower: need grad >= 0; upper: need grad <= 0.
            let v = if w[a] == W::Lower { -grad } else { grad };
            if v > worst_v {
                worst_v = v;
                worst = Some(a);
            }
        }
        let release_g = with_g && -lam > worst_v;
        if release_g && -lam > 1e-12 {
            g_on = false;
            continue;
        }
        match worst {
            Some(a) if worst_v > 1e-12 => w[a] = W::Free,
            _ => return Some((x, lam.max(0.0))),
        }
    }
    None
}

struct QpSolver {
    backend: QpBackend,
    clarabel: Option<ClarabelQp>,
    solves: usize,
}

impl QpSolver {
    fn new(backend: QpBackend) -> Self {
        Self {
            backend,
            clarabel: None,
            solves: 0,
        }
    }

    fn solve(&mut self, qp: &Qp) -> Result<Option<(Attr, f64)>> {
        self.solves += 1;
        if self.backend == QpBackend::ActiveSet
            && let Some(x) = active_set(qp)
        {
            return Ok(Some(x));
        }
        match &mut self.clarabel {
            Some(c) => c.update(qp)?,
            None => self.clarabel = Some(ClarabelQp::new(qp)?),
        }
        Ok(self.clarabel.as_mut().and_then(ClarabelQp::solve))
    }
}

/// One local run's outcome.
pub(crate) struct Run {
    pub x: Attr,
    pub f: f64,
    pub kkt: f64,
    pub status: SolveStatus,
    pub iterations: usize,
}

/// The support row `aᵀ δ <= β` at `x` in scaled coordinates.
fn support_row(region: &Region<'_>, x: &Attr, scale: &Attr) -> (Attr, f64) {
    let (e, ge) = region.eval(x);
    let mut a = [0.0; DIM];
    for i in 0..DIM {
        a[i] = scale[i] * ge[i];
    }
    (a, (region.threshold - e).max(0.0))
}

/// The scaled KKT residual at a feasible `x` with gradient `g`: the
/// largest component of the scaled projected-gradient step, the solution
/// of `min ½|δ|² + (s ⊙ g)ᵀ δ` over the linearised feasible set (box,
/// tangent plane of the unit palm direction, the support row when the
/// ellipsoid is within reach).
pub(crate) fn kkt_residual(
    x: &Attr,
    g: &Attr,
    scale: &Attr,
    bounds: &AttributeBounds,
    region: Option<&Region<'_>>,
) -> f64 {
    if let Some(r) = region {
        let mut qp = Qp {
            h: [[0.0; DIM]; DIM],
            q: [0.0; DIM],
            lo: [0.0; DIM],
            hi: [0.0; DIM],
            c: [x[0], x[1], x[2]],
            g: Some(support_row(r, x, scale)),
        };
        for a in 0..DIM {
            qp.h[a][a] = 1.0;
            qp.q[a] = scale[a] * g[a];
            qp.lo[a] = ((bounds.lower[a] - x[a]) / scale[a]).min(0.0);
            qp.hi[a] = ((bounds.upper[a] - x[a]) / scale[a]).max(0.0);
        }
        if let Some((d, _)) = active_set(&qp) {
            return d.iter().map(|v| v.abs()).fold(0.0, f64::max);
        }
    }
    let mut y = [0.0; DIM];
    for a in 0..DIM {
        y[a] = x[a] - scale[a] * scale[a] * g[a];
    }
    let p = project_linearised(&y, x, bounds);
    (0..DIM)
        .map(|a| (x[a] - p[a]).abs() / scale[a])
        .fold(0.0, f64::max)
}

/// A trial point: projected onto the box and the unit palm direction,
/// then into the support region (along `metric ⊙ ∇e_b`, default the
/// solver's `s²`).
fn admit(
    x: &Attr,
    bounds: &AttributeBounds,
    region: Option<&Region<'_>>,
    metric: Option<&Attr>,
) -> Option<Attr> {
    let p = project(x, bounds);
    match (region, metric) {
        (None, _) => Some(p),
        (Some(r), Some(m)) => r.restore_in(&p, bounds, m),
        (Some(r), None) => r.restore(&p, bounds),
    }
}

fn sqp_from(
    obj: &Objective<'_>,
    bounds: &AttributeBounds,
    region: Option<&Region<'_>>,
    scale: &Attr,
    x0: Attr,
    settings: &SqpSettings,
    qp_solver: &mut QpSolver,
) -> Result<Run> {
    let mut x = x0;
    let mut e = obj.eval(&x);
    let mut mu = settings.initial_damping;
    let mut radius = settings.initial_trust_radius;
    let mut kkt = kkt_residual(&x, &e.g, scale, bounds, region);
    let mut status = SolveStatus::MaxIterations;
    let mut iterations = 0;
    // The support row's multiplier of the last step: its curvature
    // `λ ∇²e_b = 2 λ Σ_b⁻¹` joins the model Hessian.
    let mut lam = 0.0;
    // The objective a few iterations back: a run whose objective no longer
    // moves (less than `PROGRESS` over `WINDOW` iterations) while its KKT
    // residual stays above the tolerance is crawling along a curved
    // boundary with a tiny trust region; it stops as `Stalled`.
    const WINDOW: usize = 5;
    const PROGRESS: f64 = 1e-8;
    let mut history = [f64::INFINITY; WINDOW];
    while iterations < settings.max_iterations {
        if kkt <= settings.kkt_tolerance {
            status = SolveStatus::Converged;
            break;
        }
        iterations += 1;
        let u = [x[0], x[1], x[2]];
        // The unit sphere's multiplier from the Lagrangian's gradient (the
        // support row's included): its curvature joins the direction block.
        let mut lg = [e.g[0], e.g[1], e.g[2]];
        if let Some(r) = region
            && lam > 0.0
        {
            let (_, ge) = r.eval(&x);
            for i in 0..3 {
                lg[i] += lam * ge[i];
            }
        }
        let normal = lg[0] * u[0] + lg[1] * u[1] + lg[2] * u[2];
        let sphere = (-normal).max(0.0);
        let mut qp = Qp {
            h: [[0.0; DIM]; DIM],
            q: [0.0; DIM],
            lo: [0.0; DIM],
            hi: [0.0; DIM],
            c: u,
            g: region.map(|r| support_row(r, &x, scale)),
        };
        for a in 0..DIM {
            qp.q[a] = scale[a] * e.g[a];
            qp.lo[a] = ((bounds.lower[a] - x[a]) / scale[a]).min(0.0);
            qp.hi[a] = ((bounds.upper[a] - x[a]) / scale[a]).max(0.0);
            for c in 0..DIM {
                qp.h[a][c] = scale[a] * e.b[a][c] * scale[c];
            }
        }
        for a in PALM_DIRECTION {
            qp.h[a][a] += sphere * scale[a] * scale[a];
        }
        if let Some(r) = region
            && lam > 0.0
        {
            let p = r.precision();
            for a in 0..DIM {
                for c in 0..DIM {
                    qp.h[a][c] += 2.0 * lam * scale[a] * p[a][c] * scale[c];
                }
            }
        }
        // The inverse diagonal of the model Hessian (unscaled, with the
        // support curvature): the metric in which a trial point that left
        // the ellipsoid is moved back, so the correction costs f little.
        let mut inv_diag = [0.0; DIM];
        for a in 0..DIM {
            let mut d = e.b[a][a] + mu / (scale[a] * scale[a]);
            if let Some(r) = region {
                d += 2.0 * lam * r.precision()[a][a];
            }
            inv_diag[a] = if d > 0.0 {
                1.0 / d
            } else {
                scale[a] * scale[a]
            };
        }
        let mut accepted = false;
        while !accepted && mu < 1e10 && radius > 1e-10 {
            let mut h = qp.h;
            for (a, row) in h.iter_mut().enumerate() {
                row[a] += mu;
            }
            let mut trial = Qp { h, ..qp };
            for a in 0..DIM {
                trial.lo[a] = trial.lo[a].max(-radius);
                trial.hi[a] = trial.hi[a].min(radius);
            }
            let Some((delta, lam_qp)) = qp_solver.solve(&trial)? else {
                mu *= 10.0;
                continue;
            };
            let mut d = [0.0; DIM];
            let mut slope = 0.0;
            for a in 0..DIM {
                d[a] = scale[a] * delta[a];
                slope += e.g[a] * d[a];
            }
            if slope >= 0.0 {
                // A KKT point of the QP at d = 0 (up to the QP's accuracy).
                mu *= 10.0;
                radius *= 0.5;
                continue;
            }
            let reach = delta.iter().map(|v| v.abs()).fold(0.0, f64::max);
            // Near a minimiser the predicted decrease falls to the level of
            // f's rounding error: then any step that does not increase f is
            // taken.
            let slack = 4.0 * f64::EPSILON * e.f.abs();
            let mut alpha = 1.0;
            for _ in 0..=settings.max_backtracks {
                let mut xt = [0.0; DIM];
                for a in 0..DIM {
                    xt[a] = x[a] + alpha * d[a];
                }
                if let Some(xt) = admit(&xt, bounds, region, Some(&inv_diag)) {
                    let ft = obj.value(&xt);
                    let sufficient = ft <= e.f + settings.armijo * alpha * slope;
                    let round_off = ft <= e.f && -alpha * slope <= slack;
                    if sufficient || round_off {
                        x = xt;
                        accepted = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if accepted {
                lam = lam_qp;
                if alpha == 1.0 {
                    mu = (mu / 3.0).max(1e-12);
                    if reach >= 0.99 * radius {
                        radius = (2.0 * radius).min(settings.max_trust_radius);
                    }
                } else {
                    mu *= 2.0;
                    radius = (0.5 * radius).max(alpha * reach).max(1e-6);
                }
            } else {
                mu *= 10.0;
                radius *= 0.25;
            }
        }
        if !accepted {
            status = SolveStatus::Stalled;
            break;
        }
        e = obj.eval(&x);
        kkt = kkt_residual(&x, &e.g, scale, bounds, region);
        let back = history[iterations % WINDOW];
        history[iterations % WINDOW] = e.f;
        if kkt > settings.kkt_tolerance && back - e.f < PROGRESS * (1.0 + e.f.abs()) {
            status = SolveStatus::Stalled;
            break;
        }
    }
    if kkt <= settings.kkt_tolerance {
        status = SolveStatus::Converged;
        if obj.saturated(&x, scale) {
            status = SolveStatus::Flat;
        }
    }
    Ok(Run {
        x,
        f: e.f,
        kkt,
        status,
        iterations,
    })
}

/// The solver's metric: the task model's attribute spread, floored.
pub(crate) fn metric(model: &GaussianTaskModel) -> Attr {
    model.attribute_scale().map(|s| s.max(1e-6))
}

/// Local runs of one search, with their counts.
pub(crate) struct Runner<'a> {
    pub obj: &'a Objective<'a>,
    pub bounds: &'a AttributeBounds,
    pub settings: &'a SqpSettings,
    scale: Attr,
    qp: QpSolver,
    /// SQP iterations so far.
    pub iterations: usize,
    /// Runs so far.
    pub runs: usize,
    /// Runs that ended at a saturated flat point.
    pub flat_runs: usize,
    /// QP subproblems solved by other runners on this runner's behalf
    /// (continuation stages).
    pub extra_qp_solves: usize,
}

impl<'a> Runner<'a> {
    pub fn new(
        obj: &'a Objective<'a>,
        bounds: &'a AttributeBounds,
        settings: &'a SqpSettings,
    ) -> Self {
        Self {
            obj,
            bounds,
            settings,
            scale: metric(obj.model),
            qp: QpSolver::new(settings.backend),
            iterations: 0,
            runs: 0,
            flat_runs: 0,
            extra_qp_solves: 0,
        }
    }

    /// QP subproblems solved so far.
    pub fn qp_solves(&self) -> usize {
        self.qp.solves
    }

    /// One SQP run from the feasible `x0` (inside `region` when given).
    pub fn run(
        &mut self,
        x0: Attr,
        region: Option<&Region<'_>>,
        settings: Option<&SqpSettings>,
    ) -> Result<Run> {
        let settings = settings.unwrap_or(self.settings);
        let run = sqp_from(
            self.obj,
            self.bounds,
            region,
            &self.scale,
            x0,
            settings,
            &mut self.qp,
        )?;
        self.iterations += run.iterations;
        self.runs += 1;
        if run.status == SolveStatus::Flat {
            self.flat_runs += 1;
        }
        Ok(run)
    }
}

/// Minimises `obj` over the feasible set (and `region`, when given) from
/// every one of `starts` (each projected onto the feasible set and into
/// the region first; starts that cannot be brought into the region are
/// skipped). Bounds and settings must be valid.
pub(crate) fn minimise(
    obj: &Objective<'_>,
    bounds: &AttributeBounds,
    region: Option<&Region<'_>>,
    starts: &[Attr],
    settings: &SqpSettings,
) -> Result<(Attr, SolveReport)> {
    let t0 = Instant::now();
    let mut runner = Runner::new(obj, bounds, settings);
    let mut best: Option<Run> = None;
    for s in starts {
        let Some(x0) = admit(s, bounds, region, None) else {
            continue;
        };
        let run = runner.run(x0, region, None)?;
        if best.as_ref().is_none_or(|b| run.f < b.f) {
            best = Some(run);
        }
    }
    let best = best.ok_or_else(|| ControlError::InvalidSetting {
        field: "starts",
        reason: "no start could be brought into the feasible set".into(),
    })?;
    let report = SolveReport {
        status: best.status,
        iterations: runner.iterations,
        qp_solves: runner.qp_solves(),
        starts: starts.len(),
        starts_optimised: runner.runs,
        objective: best.f,
        kkt_residual: best.kkt,
        max_violation: violation(&best.x, bounds),
        regions: usize::from(region.is_some()),
        flat_runs: runner.flat_runs,
        support_task: region.map(|r| r.task),
        curve_runs: 0,
        elapsed: t0.elapsed(),
    };
    Ok((best.x, report))
}

/// The objective and KKT residual of eq. 9 / 14 at a feasible point (for
/// tests and diagnostics), with the support row of `region` when given.
pub(crate) fn objective_and_kkt(
    obj: &Objective<'_>,
    bounds: &AttributeBounds,
    region: Option<&Region<'_>>,
    x: &Attr,
) -> (f64, f64) {
    let scale = metric(obj.model);
    let e = obj.eval(x);
    (e.f, kkt_residual(x, &e.g, &scale, bounds, region))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_qp(seed: u64, with_row: bool) -> Qp {
        // A deterministic pseudo-random PD QP.
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut m = [[0.0; DIM]; DIM];
        for row in &mut m {
            for v in row.iter_mut() {
                *v = next();
            }
        }
        let mut h = [[0.0; DIM]; DIM];
        for i in 0..DIM {
            for j in 0..DIM {
                h[i][j] = (0..DIM).map(|k| m[k][i] * m[k][j]).sum::<f64>();
            }
            h[i][i] += 0.1;
        }
        let q = [0; DIM].map(|_| 3.0 * next());
        let lo = [0; DIM].map(|_| -0.5 * next().abs());
        let hi = [0; DIM].map(|_| 0.5 * next().abs());
        let c = [next(), next(), next()];
        // A support row that cuts the box (beta >= 0: 0 stays feasible).
        let g = with_row.then(|| ([0; DIM].map(|_| next()), 0.3 * next().abs()));
        Qp { h, q, lo, hi, c, g }
    }

    /// `with_posterior` gives what the model's own posterior and Jacobian
    /// are, to the bit, in its stack buffers (up to 8 or 16 tasks) and on
    /// the heap (forced with no stack room, and past the room), and the
    /// objective built on it is eq. 9's `½ Σ_b (P_b - T_b)²` (issue 29).
    #[test]
    fn posterior_buffers_on_stack_and_heap_agree() {
        for n in [2, 8, 9, 17] {
            let names: Vec<String> = (0..n).map(|i| format!("t{i}")).collect();
            let mut cov = [[0.0; DIM]; DIM];
            for (i, row) in cov.iter_mut().enumerate() {
                row[i] = 0.5 + 0.05 * i as f64;
            }
            let means: Vec<Attr> = (0..n)
                .map(|b| {
                    let mut m = [0.0; DIM];
                    m[0] = 0.3 * b as f64;
                    m[4] = -0.1 * b as f64;
                    m
                })
                .collect();
            let model = GaussianTaskModel::from_parts(
                crate::task::TaskSet::new(names).expect("tasks"),
                means,
                vec![cov; n],
                vec![1.0; n],
            )
            .expect("model");
            let mut x = [0.1; DIM];
            x[0] = 0.7;
            let (p_ref, j_ref) = model.posterior_jacobian(&x).expect("posterior");
            let copy = |p: &[f64], j: &[Attr]| (p.to_vec(), j.to_vec());
            let stack = with_posterior::<8, 8, _>(&model, &x, true, copy);
            let heap = with_posterior::<0, 0, _>(&model, &x, true, copy);
            assert_eq!(stack, (p_ref.clone(), j_ref.clone()), "{n} tasks");
            assert_eq!(heap, (p_ref.clone(), j_ref), "{n} tasks");
            let p_only = with_posterior::<16, 0, _>(&model, &x, false, copy);
            assert_eq!(p_only, (p_ref.clone(), Vec::new()), "{n} tasks");
            let target: Vec<f64> = (0..n).map(|b| if b == 1 { 1.0 } else { 0.0 }).collect();
            let obj = Objective {
                model: &model,
                target: &target,
                mimic: None,
            };
            let by_hand = 0.5
                * p_ref
                    .iter()
                    .zip(&target)
                    .map(|(a, t)| (a - t) * (a - t))
                    .sum::<f64>();
            assert_eq!(obj.value(&x), by_hand, "{n} tasks");
            // eval sums ½ r² task by task: the same value up to rounding
            assert!((obj.eval(&x).f - by_hand).abs() <= 1e-15, "{n} tasks");
        }
    }

    #[test]
    fn active_set_matches_clarabel() {
        for seed in 0..80 {
            let qp = random_qp(seed, seed % 2 == 1);
            let (a, lam_a) = active_set(&qp).expect("active set finishes");
            let mut c = ClarabelQp::new(&qp).unwrap();
            let (b, lam_b) = c.solve().expect("clarabel solves");
            assert!(lam_a >= 0.0 && (lam_a - lam_b).abs() < 1e-4 * (1.0 + lam_b));
            if let Some((row, beta)) = qp.g {
                let v: f64 = (0..DIM).map(|i| row[i] * a[i]).sum();
                assert!(v <= beta + 1e-12, "seed {seed}: support row {v} > {beta}");
                // Complementarity.
                assert!(lam_a == 0.0 || (v - beta).abs() < 1e-9);
            }
            let obj = |x: &Attr| {
                let mut v = 0.0;
                for i in 0..DIM {
                    v += qp.q[i] * x[i];
                    for j in 0..DIM {
                        v += 0.5 * x[i] * qp.h[i][j] * x[j];
                    }
                }
                v
            };
            for i in 0..DIM {
                assert!(a[i] >= qp.lo[i] - 1e-12 && a[i] <= qp.hi[i] + 1e-12);
                assert!(
                    (a[i] - b[i]).abs() < 1e-5,
                    "seed {seed} i {i}: {} vs {}",
                    a[i],
                    b[i]
                );
            }
            let eq: f64 = (0..3).map(|i| qp.c[i] * a[i]).sum();
            assert!(eq.abs() < 1e-12);
            assert!(obj(&a) <= obj(&b) + 1e-9);
            // Updating the solver in place gives the same as a fresh one.
            let qp2 = random_qp(seed + 1000, seed % 2 == 0);
            c.update(&qp2).unwrap();
            let (b2, _) = c.solve().unwrap();
            let (b3, _) = ClarabelQp::new(&qp2).unwrap().solve().unwrap();
            for i in 0..DIM {
                assert!(
                    (b2[i] - b3[i]).abs() < 1e-5,
                    "seed {seed} i {i}: {} vs {} (active set {:?})",
                    b2[i],
                    b3[i],
                    active_set(&qp2).map(|v| v.0[i])
                );
            }
        }
    }
}
