//! The constrained solver of the intent (eq. 9) and hybrid (eq. 14)
//! programs: sequential quadratic programming (SQP) whose subproblems
//! clarabel solves (DESIGN.md decision 4).
//!
//! At an iterate `x` (feasible: inside the box, unit palm direction) the
//! objective `f(x) = ½ Σ_b (P_b(x) - T_b)² + Σ_a w_a (x_a - H_a)²` is
//! modelled by its Gauss-Newton quadratic: gradient `g = Jᵀ(P - T) +
//! 2 w ⊙ (x - H)`, Hessian `JᵀJ + 2 diag(w)`, plus the curvature the unit
//! sphere adds along its tangent (`max(0, -g_dir·x_dir)` on the
//! palm-direction block) and a Levenberg damping `μ D`. The QP
//!
//! ```text
//! min_d ½ dᵀ B d + gᵀ d   s.t.  L - x <= d <= U - x,   x_dirᵀ d_dir = 0
//! ```
//!
//! (the unit-norm constraint linearised) is solved in coordinates scaled by
//! the task model's per-attribute spread `s`, with a trust region
//! `|d_a| <= Δ s_a` added to the box, the step is taken with an Armijo
//! backtracking line search on `f`, and the palm direction is re-projected
//! onto the unit sphere inside its box after each step. The damping and the
//! trust radius adapt: a failed step raises `μ` and shrinks `Δ`, full
//! steps lower `μ` and, at the trust boundary, widen `Δ`. The trust region
//! matters because the task posterior is flat far from the decision
//! boundaries: without it a Gauss-Newton step driven by the mimic term
//! alone jumps across the region where the intent is satisfied. A run stops when the
//! KKT residual — the scaled projected-gradient step
//! `max_a |x_a - Π(x - s² ⊙ g)_a| / s_a`, `Π` the projection onto the
//! linearised feasible set — falls below [`SqpSettings::kkt_tolerance`].
//!
//! Several starts are evaluated, in priority order: a warm start, the
//! operator's grasp `H` projected onto the feasible set, the mean of the
//! most likely task, the other task means. The SQP runs from the first
//! [`SqpSettings::max_starts`] of them and from any later one that begins
//! below the best result so far; the best point found is returned, so the
//! result is never worse than any start.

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
    /// Number of starts the SQP runs from, in priority order (warm start,
    /// `H`, the mean of the most likely task, the other means); a later
    /// start is also run when it begins below the best result so far.
    pub max_starts: usize,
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

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 30,
            kkt_tolerance: 1e-6,
            max_starts: 3,
            initial_damping: 1e-3,
            initial_trust_radius: 1.0,
            max_trust_radius: 2.0,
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
    /// No step decreased the objective although the KKT residual is above
    /// the tolerance; the best feasible point is returned.
    Stalled,
    /// The iteration limit was reached; the best feasible point is returned.
    MaxIterations,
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
    /// Wall-clock time.
    pub elapsed: Duration,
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
        let mut p = [0.0; 16];
        let nb = self.model.task_count();
        let mut heap;
        let p: &mut [f64] = if nb <= 16 {
            &mut p[..nb]
        } else {
            heap = vec![0.0; nb];
            &mut heap
        };
        self.model.eval(x, p, None);
        let mut f = 0.5
            * p.iter()
                .zip(self.target)
                .map(|(a, t)| (a - t) * (a - t))
                .sum::<f64>();
        if let Some((w, h)) = &self.mimic {
            for a in 0..DIM {
                f += w[a] * (x[a] - h[a]).powi(2);
            }
        }
        f
    }

    fn eval(&self, x: &Attr) -> Eval {
        let nb = self.model.task_count();
        let mut p = vec![0.0; nb];
        let mut j = vec![[0.0; DIM]; nb];
        self.model.eval(x, &mut p, Some(&mut j));
        let mut f = 0.0;
        let mut g = [0.0; DIM];
        let mut b = [[0.0; DIM]; DIM];
        for k in 0..nb {
            let r = p[k] - self.target[k];
            f += 0.5 * r * r;
            for a in 0..DIM {
                g[a] += j[k][a] * r;
                for c in 0..DIM {
                    b[a][c] += j[k][a] * j[k][c];
                }
            }
        }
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

/// The scaled KKT residual at a feasible `x` with gradient `g`.
pub(crate) fn kkt_residual(x: &Attr, g: &Attr, scale: &Attr, bounds: &AttributeBounds) -> f64 {
    let mut y = [0.0; DIM];
    for a in 0..DIM {
        y[a] = x[a] - scale[a] * scale[a] * g[a];
    }
    let p = project_linearised(&y, x, bounds);
    (0..DIM)
        .map(|a| (x[a] - p[a]).abs() / scale[a])
        .fold(0.0, f64::max)
}

/// The scaled QP: `min ½ δᵀ H δ + qᵀ δ` s.t. `lo <= δ <= hi`, `cᵀ δ_dir = 0`.
struct Qp {
    h: [[f64; DIM]; DIM],
    q: Attr,
    lo: Attr,
    hi: Attr,
    c: [f64; 3],
}

const ROWS: usize = 1 + 2 * DIM;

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

fn a_values(c: &[f64; 3]) -> Vec<f64> {
    let mut v = Vec::with_capacity(3 * 3 + 2 * (DIM - 3));
    for j in 0..DIM {
        if j < 3 {
            v.push(c[j]);
        }
        v.push(1.0);
        v.push(-1.0);
    }
    v
}

fn b_values(qp: &Qp) -> Vec<f64> {
    let mut b = vec![0.0; ROWS];
    for a in 0..DIM {
        b[1 + a] = qp.hi[a];
        b[1 + DIM + a] = -qp.lo[a];
    }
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
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(ROWS, DIM, colptr, rowval, a_values(&qp.c));
        let cones: [SupportedConeT<f64>; 2] = [ZeroConeT(1), NonnegativeConeT(2 * DIM)];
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
        self.solver.update_A(&a_values(&qp.c)).map_err(err)?;
        self.solver.update_b(&b_values(qp)).map_err(err)?;
        Ok(())
    }

    fn solve(&mut self) -> Option<Attr> {
        self.solver.solve();
        let s = &self.solver.solution;
        match s.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x: Attr = s.x.as_slice().try_into().ok()?;
                x.iter().all(|v| v.is_finite()).then_some(x)
            }
            _ => None,
        }
    }
}

/// Solves a small dense linear system by Gaussian elimination with partial
/// pivoting; `None` if singular.
fn dense_solve(m: &mut [[f64; DIM + 1]], rhs: &mut [f64], n: usize) -> bool {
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
/// feasible point `δ = 0`. `None` if it does not finish.
fn active_set(qp: &Qp) -> Option<Attr> {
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
    let cnorm = qp.c.iter().map(|v| v.abs()).fold(0.0, f64::max);
    for _ in 0..60 {
        let free: Vec<usize> = (0..DIM).filter(|&a| w[a] == W::Free).collect();
        let with_eq = free
            .iter()
            .any(|&a| a < 3 && qp.c[a].abs() > 1e-12 * cnorm.max(1e-300));
        let n = free.len() + usize::from(with_eq);
        let mut m = [[0.0; DIM + 1]; DIM + 1];
        let mut rhs = [0.0; DIM + 1];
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
                m[r][free.len()] = qp.c[a];
                m[free.len()][r] = qp.c[a];
            }
        }
        let mut nu = 0.0;
        if with_eq {
            let mut s = 0.0;
            for (b, &cb) in qp.c.iter().enumerate() {
                if w[b] != W::Free {
                    s -= cb * x[b];
                }
            }
            rhs[free.len()] = s;
        }
        if n > 0 && !dense_solve(&mut m[..n], &mut rhs[..n], n) {
            return None;
        }
        if with_eq {
            nu = rhs[free.len()];
        }
        // Step toward the equality-constrained minimiser.
        let mut p = [0.0; DIM];
        let mut pmax = 0.0_f64;
        for (r, &a) in free.iter().enumerate() {
            p[a] = rhs[r] - x[a];
            pmax = pmax.max(p[a].abs());
        }
        let xmax = x.iter().map(|v| v.abs()).fold(1.0, f64::max);
        if pmax <= 1e-13 * xmax {
            // Multipliers of the working bounds.
            let mut worst = None;
            let mut worst_v = 0.0;
            for a in 0..DIM {
                if w[a] == W::Free || qp.hi[a] - qp.lo[a] <= 0.0 {
                    continue;
                }
                let mut grad = qp.q[a] + if a < 3 && with_eq { nu * qp.c[a] } else { 0.0 };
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
            match worst {
                Some(a) if worst_v > 1e-12 => w[a] = W::Free,
                _ => return Some(x),
            }
            continue;
        }
        let mut alpha = 1.0;
        let mut block = None;
        for &a in &free {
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
        for &a in &free {
            x[a] += alpha * p[a];
        }
        if let Some((a, side)) = block {
            w[a] = side;
            x[a] = if side == W::Upper { qp.hi[a] } else { qp.lo[a] };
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
    fn solve(&mut self, qp: &Qp) -> Result<Option<Attr>> {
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

struct Run {
    x: Attr,
    f: f64,
    kkt: f64,
    status: SolveStatus,
    iterations: usize,
}

fn sqp_from(
    obj: &Objective<'_>,
    bounds: &AttributeBounds,
    scale: &Attr,
    x0: Attr,
    settings: &SqpSettings,
    qp_solver: &mut QpSolver,
) -> Result<Run> {
    let mut x = x0;
    let mut e = obj.eval(&x);
    let mut mu = settings.initial_damping;
    let mut radius = settings.initial_trust_radius;
    let mut kkt = kkt_residual(&x, &e.g, scale, bounds);
    let mut status = SolveStatus::MaxIterations;
    let mut iterations = 0;
    while iterations < settings.max_iterations {
        if kkt <= settings.kkt_tolerance {
            status = SolveStatus::Converged;
            break;
        }
        iterations += 1;
        let u = [x[0], x[1], x[2]];
        let normal = e.g[0] * u[0] + e.g[1] * u[1] + e.g[2] * u[2];
        let sphere = (-normal).max(0.0);
        let mut qp = Qp {
            h: [[0.0; DIM]; DIM],
            q: [0.0; DIM],
            lo: [0.0; DIM],
            hi: [0.0; DIM],
            c: u,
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
            let Some(delta) = qp_solver.solve(&trial)? else {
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
                let xt = project(&xt, bounds);
                let ft = obj.value(&xt);
                let sufficient = ft <= e.f + settings.armijo * alpha * slope;
                let round_off = ft <= e.f && -alpha * slope <= slack;
                if sufficient || round_off {
                    x = xt;
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if accepted {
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
        kkt = kkt_residual(&x, &e.g, scale, bounds);
    }
    if kkt <= settings.kkt_tolerance {
        status = SolveStatus::Converged;
    }
    Ok(Run {
        x,
        f: e.f,
        kkt,
        status,
        iterations,
    })
}

/// Minimises `obj` over the feasible set from `starts` (each projected
/// onto the feasible set first). Bounds and settings must be valid.
pub(crate) fn minimise(
    obj: &Objective<'_>,
    bounds: &AttributeBounds,
    starts: &[Attr],
    settings: &SqpSettings,
) -> Result<(Attr, SolveReport)> {
    let t0 = Instant::now();
    let mut scale = *obj.model.attribute_scale();
    for s in &mut scale {
        *s = s.max(1e-6);
    }
    // Starts in priority order (the caller's order); the first
    // `max_starts` are optimised, and so is any later start that begins
    // below the best result so far, so the result is never worse than any
    // start.
    let cand: Vec<(f64, Attr)> = starts
        .iter()
        .map(|s| {
            let x = project(s, bounds);
            (obj.value(&x), x)
        })
        .collect();
    let mut qp_solver = QpSolver {
        backend: settings.backend,
        clarabel: None,
        solves: 0,
    };
    let mut best: Option<Run> = None;
    let mut iterations = 0;
    let mut n_opt = 0;
    for (k, (f0, x0)) in cand.iter().enumerate() {
        let wanted = k < settings.max_starts || best.as_ref().is_some_and(|b| *f0 < b.f);
        if !wanted {
            continue;
        }
        n_opt += 1;
        let run = sqp_from(obj, bounds, &scale, *x0, settings, &mut qp_solver)?;
        iterations += run.iterations;
        if best.as_ref().is_none_or(|b| run.f < b.f) {
            best = Some(run);
        }
    }
    let best = best.ok_or_else(|| ControlError::InvalidSetting {
        field: "starts",
        reason: "no start to run from".into(),
    })?;
    let report = SolveReport {
        status: best.status,
        iterations,
        qp_solves: qp_solver.solves,
        starts: cand.len(),
        starts_optimised: n_opt,
        objective: best.f,
        kkt_residual: best.kkt,
        max_violation: violation(&best.x, bounds),
        elapsed: t0.elapsed(),
    };
    Ok((best.x, report))
}

/// The objective and KKT residual of eq. 9 / 14 at a feasible point (for
/// tests and diagnostics).
pub(crate) fn objective_and_kkt(
    obj: &Objective<'_>,
    bounds: &AttributeBounds,
    x: &Attr,
) -> (f64, f64) {
    let mut scale = *obj.model.attribute_scale();
    for s in &mut scale {
        *s = s.max(1e-6);
    }
    let e = obj.eval(x);
    (e.f, kkt_residual(x, &e.g, &scale, bounds))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_qp(seed: u64) -> Qp {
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
        Qp { h, q, lo, hi, c }
    }

    #[test]
    fn active_set_matches_clarabel() {
        for seed in 0..40 {
            let qp = random_qp(seed);
            let a = active_set(&qp).expect("active set finishes");
            let mut c = ClarabelQp::new(&qp).unwrap();
            let b = c.solve().expect("clarabel solves");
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
            let qp2 = random_qp(seed + 1000);
            c.update(&qp2).unwrap();
            let b2 = c.solve().unwrap();
            let b3 = ClarabelQp::new(&qp2).unwrap().solve().unwrap();
            for i in 0..DIM {
                assert!((b2[i] - b3[i]).abs() < 1e-6);
            }
        }
    }
}
