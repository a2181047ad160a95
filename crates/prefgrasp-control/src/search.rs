//! The global search of the intent (C1, eq. 9) and hybrid (C3, eq. 14)
//! programs over the support region of the robot task model (issue 12;
//! `docs/paper-map.md`, "support region").
//!
//! The programs are nonconvex: the posterior `P(R)` is flat (saturated)
//! deep inside each task's region and far from all of them, and moves only
//! near the decision boundaries, where `P(R) = T` can hold for an
//! ambiguous intent. A local SQP run started in a flat place stops there
//! (its gradient vanishes). The search therefore
//!
//! 1. builds cheap candidates: the warm start, the operator's grasp `H`
//!    and every task mean, and a scan of points along the segments between
//!    `H` and each mean and between every two means — the segments cross
//!    the decision boundaries;
//! 2. brings each candidate onto the feasible set (box, unit palm
//!    direction) and into the support ellipsoid of its nearest task (the
//!    warm start and `H` into every task's), and evaluates the objective;
//! 3. for C3, runs the continuation in the mimic weight `κ` from both
//!    ends: from small `κ` (starting at the candidate best for the intent
//!    term) and from large `κ` (starting at the candidate best for the
//!    mimic term), each chain's end joining the candidates;
//! 4. in each task's ellipsoid, runs the SQP from the chains' ends, the
//!    warm start, and the [`SqpSettings::max_starts`] best other
//!    candidates, regions in order of their best candidate; a run that
//!    stops on its ellipsoid's boundary inside another task's ellipsoid
//!    (not a boundary of the union) goes on in that one; the best point
//!    over all regions is returned. The objective is non-negative, so a
//!    point with objective below `1e-15` ends the search;
//! 5. for C3, in every searched region whose best run ends where the intent
//!    term is at least `1e-3` but saturated (it no longer pulls: the mimic
//!    optimum sits in that task's region), walks the trade-off curve
//!    between staying near `H` and nearing each other task on that
//!    region's boundary (the private `curve` module, issue 33); the
//!    curve's best interior point, when it starts within 30 % of the best
//!    answer, gets a probe of 4 SQP iterations, and a probe that has fallen
//!    below the best answer is run to convergence
//!    ([`SolveReport::curve_runs`](crate::solver::SolveReport)); the better
//!    answer is returned;
//! 6. restarts the best run from its end, with fresh damping and trust
//!    radius, while it had not converged (iteration limit or stall) and the
//!    restart lowers the objective (at most four times, within the budget).
//!
//! Without a support constraint (`support_quantile = None`) the same
//! search runs on the literal program, all candidates in one region.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use prefgrasp_kinematics::AttributeBounds;

use crate::curve::Curves;
use crate::error::{ControlError, Result};
use crate::feasible::{project, violation};
use crate::gaussian::{Attr, DIM, Matrix};
use crate::solver::{Objective, Run, Runner, SolveReport, SolveStatus, SqpSettings};
use crate::support::Region;

/// An objective below this ends the search (the objectives are sums of
/// squares).
const ZERO: f64 = 1e-12;

/// Restarts of the best run where it did not converge (issue 33).
const RESTARTS: usize = 4;

/// Two candidates closer than this (max-norm) count as one.
const SAME: f64 = 1e-12;

/// The trade-off curves are searched when the answer's intent term is at
/// least this while it no longer pulls (the most a point of a curve can
/// gain is about that term).
const GATE: f64 = 1e-3;

/// A curve's start is run only when its objective is at most this much
/// (relatively) above the answer's. Measured on issue 33's full reference
/// (810 pattern answers) and the control bench's commands: every curve run
/// that lowered the answer started at most 21 % above it, while 85 % of
/// those that did not started 25 % or more above it.
const CURVE_SLACK: f64 = 0.3;

/// The iterations a curve run gets to fall below the best answer before
/// it is continued: on the control bench's commands the objective of every
/// curve run is within 1e-3 of its final value after 4.
const CURVE_PROBE: usize = 4;

/// The curve runs' iteration limit, in multiples of the settings'.
const CURVE_ITERATIONS: usize = 3;

/// A continuation chain: the stage objectives, solved in turn.
pub(crate) struct Chain<'a> {
    pub stages: Vec<Objective<'a>>,
    /// `None`: one chain, from the candidate best for the first stage.
    /// `Some(m)`: one chain in every region, from the operator's grasp
    /// brought into the region along `m ⊙ ∇e_b` (the mimic end: `m` the
    /// inverse mimic coefficients, so the start is near the region's point
    /// closest to `H` in the mimic term's metric).
    pub from_human: Option<Attr>,
}

/// The candidates that do not depend on the command — the task means and
/// the scan between every two means, each brought into its region — kept by
/// a strategy between calls (a control loop asks for them every cycle).
/// They are recomputed whenever the task model, the bounds, the support
/// threshold or the scan differ from those they were made for, so a kept
/// set gives exactly the candidates a fresh scan gives.
#[derive(Default)]
pub(crate) struct CandidateCache(Mutex<Option<Arc<Fixed>>>);

impl Clone for CandidateCache {
    /// An empty cache (it fills on the first search).
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for CandidateCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("CandidateCache")
    }
}

/// The fixed candidates and what they were made for.
struct Fixed {
    threshold: Option<f64>,
    scan_points: usize,
    bounds: AttributeBounds,
    means: Vec<Attr>,
    precisions: Vec<Matrix>,
    /// The means' candidates, then the segments': region and admitted
    /// point (`None` when it could not be brought into its region).
    at_means: Vec<(usize, Option<Attr>)>,
    between_means: Vec<(usize, Option<Attr>)>,
    /// The trade-off curves of the last mimic weights asked for (issue 33).
    curves: Mutex<Option<Arc<Curves>>>,
}

/// What the search is given.
pub(crate) struct Search<'a> {
    pub obj: &'a Objective<'a>,
    pub bounds: &'a AttributeBounds,
    /// `χ²_d(q)`, or `None` for the literal program.
    pub threshold: Option<f64>,
    /// The operator's grasp `H`.
    pub human: Attr,
    /// The previous cycle's answer.
    pub warm: Option<Attr>,
    pub chains: Vec<Chain<'a>>,
    pub settings: &'a SqpSettings,
    /// Where the command-independent candidates are kept between calls.
    pub cache: Option<&'a CandidateCache>,
}

struct Candidate {
    region: usize,
    f: f64,
    x: Attr,
    priority: bool,
}

fn close(a: &Attr, b: &Attr) -> bool {
    (0..DIM).all(|i| (a[i] - b[i]).abs() <= SAME)
}

impl Search<'_> {
    fn region(&self, b: usize) -> Option<Region<'_>> {
        self.threshold.map(|threshold| Region {
            model: self.obj.model,
            task: b,
            threshold,
        })
    }

    /// The task whose ellipsoid is nearest (squared Mahalanobis).
    fn nearest(&self, x: &Attr) -> usize {
        let model = self.obj.model;
        let mut best = (0, f64::INFINITY);
        for b in 0..model.task_count() {
            let (q, _) = model.mahalanobis(b, x);
            if q < best.1 {
                best = (b, q);
            }
        }
        best.0
    }

    /// The region a run that ended at `x` in region `b` goes on in: when `x`
    /// is on `b`'s boundary (within 1e-6 relative) and strictly inside
    /// another task's ellipsoid, the one it is deepest in.
    fn handoff(&self, b: usize, x: &Attr) -> Option<usize> {
        let t = self.threshold?;
        let model = self.obj.model;
        if model.mahalanobis(b, x).0 < t * (1.0 - 1e-6) {
            return None;
        }
        (0..model.task_count())
            .filter(|&c| c != b)
            .map(|c| (c, model.mahalanobis(c, x).0))
            .filter(|&(_, q)| q < t * (1.0 - 1e-3))
            .min_by(|a, c| a.1.total_cmp(&c.1))
            .map(|(c, _)| c)
    }

    /// `x` projected onto the feasible set and into region `b`.
    fn admit(&self, x: &Attr, b: usize) -> Option<Attr> {
        let p = project(x, self.bounds);
        match self.region(b) {
            None => Some(p),
            Some(r) => r.restore(&p, self.bounds),
        }
    }

    fn push(&self, out: &mut Vec<Candidate>, x: &Attr, b: usize, priority: bool) {
        let y = self.admit(x, b);
        self.push_admitted(out, b, y, priority);
    }

    fn push_admitted(&self, out: &mut Vec<Candidate>, b: usize, y: Option<Attr>, priority: bool) {
        if let Some(y) = y {
            out.push(Candidate {
                region: b,
                f: self.obj.value(&y),
                x: y,
                priority,
            });
        }
    }

    /// The number of regions candidates are put in.
    fn region_count(&self) -> usize {
        if self.threshold.is_some() {
            self.obj.model.task_count()
        } else {
            1
        }
    }

    /// The region a scanned point goes to.
    fn region_of(&self, x: &Attr) -> usize {
        if self.region_count() == 1 {
            0
        } else {
            self.nearest(x)
        }
    }

    /// The `n` scan points strictly between `a` and `c`, projected.
    fn scan(&self, a: &Attr, c: &Attr) -> impl Iterator<Item = Attr> + '_ {
        let n = self.settings.scan_points;
        let (a, c) = (*a, *c);
        (1..=n).map(move |k| {
            let t = k as f64 / (n + 1) as f64;
            let mut x = [0.0; DIM];
            for i in 0..DIM {
                x[i] = a[i] + t * (c[i] - a[i]);
            }
            project(&x, self.bounds)
        })
    }

    /// The command-independent candidates, made now.
    fn fixed(&self) -> Fixed {
        let model = self.obj.model;
        let means = model.means();
        let single = self.region_count() == 1;
        let at_means = means
            .iter()
            .enumerate()
            .map(|(b, m)| {
                let b = if single { 0 } else { b };
                (b, self.admit(m, b))
            })
            .collect();
        let mut between_means = Vec::new();
        for b in 0..means.len() {
            for c in b + 1..means.len() {
                for x in self.scan(&means[b], &means[c]) {
                    let r = self.region_of(&x);
                    between_means.push((r, self.admit(&x, r)));
                }
            }
        }
        Fixed {
            threshold: self.threshold,
            scan_points: self.settings.scan_points,
            bounds: *self.bounds,
            means: means.to_vec(),
            precisions: model.precisions().to_vec(),
            at_means,
            between_means,
            curves: Mutex::new(None),
        }
    }

    /// Whether `f` was made for this search's model, bounds and settings.
    fn fits(&self, f: &Fixed) -> bool {
        f.threshold == self.threshold
            && f.scan_points == self.settings.scan_points
            && f.bounds == *self.bounds
            && f.means == self.obj.model.means()
            && f.precisions == self.obj.model.precisions()
    }

    /// The command-independent candidates: the kept ones when they fit,
    /// else made (and kept).
    fn fixed_candidates(&self) -> Arc<Fixed> {
        let Some(cache) = self.cache else {
            return Arc::new(self.fixed());
        };
        if let Ok(kept) = cache.0.lock()
            && let Some(f) = kept.as_ref()
            && self.fits(f)
        {
            return Arc::clone(f);
        }
        let made = Arc::new(self.fixed());
        if let Ok(mut kept) = cache.0.lock() {
            *kept = Some(Arc::clone(&made));
        }
        made
    }

    fn candidates(&self, fixed: &Fixed) -> Vec<Candidate> {
        let model = self.obj.model;
        let nb = model.task_count();
        let regions = self.region_count();
        let mut out = Vec::with_capacity(8 * nb * nb + 4 * nb);
        for b in 0..regions {
            if let Some(w) = &self.warm {
                self.push(&mut out, w, b, true);
            }
            self.push(&mut out, &self.human, b, false);
        }
        for &(b, y) in &fixed.at_means {
            self.push_admitted(&mut out, b, y, false);
        }
        // With a run budget and a warm start (a control loop's cycle) the
        // scan from the command toward each mean is skipped: the budget's
        // runs start from the warm start and the best of the rest, and
        // every region keeps the command and its mean as starts.
        if self.settings.max_runs.is_none() || self.warm.is_none() {
            for m in model.means() {
                for x in self.scan(&self.human, m) {
                    self.push(&mut out, &x, self.region_of(&x), false);
                }
            }
        }
        for &(b, y) in &fixed.between_means {
            self.push_admitted(&mut out, b, y, false);
        }
        out
    }

    /// The start the trade-off curve between region `b` and task `c` gives
    /// ([`crate::curve`]): the lowest interior local minimum of the
    /// objective along the curve's grid (its points compared as they are,
    /// inside the ellipsoid with the box and sphere relaxed; the `α → 0` end
    /// is the region's point nearest `H`, a candidate already), admitted.
    /// `None` when the objective only rises along the curve.
    fn best_on_curve(&self, fixed: &Fixed, b: usize, c: usize) -> Option<Attr> {
        let t = self.threshold?;
        let (w, h) = self.obj.mimic.as_ref()?;
        let curves = {
            let mut kept = fixed.curves.lock().ok()?;
            match kept.as_ref() {
                Some(k) if k.weights() == w => Arc::clone(k),
                _ => {
                    let made = Arc::new(Curves::new(self.obj.model.task_count(), *w));
                    *kept = Some(Arc::clone(&made));
                    made
                }
            }
        };
        let points = curves.points(self.obj.model, b, c, h, t)?;
        let f: Vec<f64> = points.iter().map(|x| self.obj.value(x)).collect();
        let k = (1..f.len())
            .filter(|&k| f[k] < f[k - 1] && f.get(k + 1).is_none_or(|&n| f[k] <= n))
            .min_by(|&i, &j| f[i].total_cmp(&f[j]))?;
        self.admit(&points[k], b)
    }

    /// A local run from `x` in region `b`, and its region. The constraint
    /// is the union of the ellipsoids: a run that stops on its own
    /// ellipsoid's boundary inside another one is not at the union's
    /// boundary; it goes on in that one (twice at most, within the budget).
    fn run_on(
        &self,
        runner: &mut Runner<'_>,
        runs: &mut usize,
        budget: usize,
        b: usize,
        x: Attr,
    ) -> Result<(usize, Run)> {
        let region = self.region(b);
        let mut run = runner.run(x, region.as_ref(), None)?;
        *runs += 1;
        let mut at = b;
        for _ in 0..2 {
            if *runs >= budget {
                break;
            }
            let Some(next) = self.handoff(at, &run.x) else {
                break;
            };
            let r = self.region(next);
            let more = runner.run(run.x, r.as_ref(), None)?;
            *runs += 1;
            if more.f >= run.f {
                break;
            }
            run = more;
            at = next;
        }
        Ok((at, run))
    }

    /// A lower bound of the objective over region `b` (`0` without a
    /// mimic term or support): the mimic term's Lagrangian dual bound over
    /// the ellipsoid alone (box and unit sphere relaxed, the intent term
    /// bounded below by 0): `g(λ) = min_x Σ_a w_a (x_a - h_a)² + λ (e_b(x) -
    /// t)` for the `λ` a bisection finds. `g(λ)` is below the true minimum
    /// for every `λ >= 0` (weak duality), so a region whose bound is above
    /// the best objective found cannot hold a better point.
    ///
    /// The bisection stops as soon as the bound reaches `enough` (the best
    /// objective found: the region is pruned whatever the rest would add).
    fn lower_bound(&self, b: usize, enough: f64) -> f64 {
        let (Some(t), Some((w, h))) = (self.threshold, self.obj.mimic.as_ref()) else {
            return 0.0;
        };
        let model = self.obj.model;
        if model.mahalanobis(b, h).0 <= t {
            return 0.0;
        }
        let mu = &model.means()[b];
        let p = &model.precisions()[b];
        // x(λ) = (W + λ P)⁻¹ (W h + λ P μ).
        let solve = |lam: f64| -> Option<Attr> {
            let mut m = [[0.0; DIM]; DIM];
            let mut r = [0.0; DIM];
            for i in 0..DIM {
                let mut pm = 0.0;
                for j in 0..DIM {
                    m[i][j] = lam * p[i][j];
                    pm += p[i][j] * mu[j];
                }
                m[i][i] += w[i];
                r[i] = w[i] * h[i] + lam * pm;
            }
            cholesky_solve(&mut m, &mut r).then_some(r)
        };
        let dual = |lam: f64| -> Option<(f64, f64)> {
            let x = solve(lam)?;
            let e = model.mahalanobis(b, &x).0;
            let f: f64 = (0..DIM).map(|i| w[i] * (x[i] - h[i]).powi(2)).sum();
            Some((f + lam * (e - t), e))
        };
        let (mut lo, mut hi) = (0.0, 1.0);
        let mut best = 0.0_f64;
        for _ in 0..60 {
            match dual(hi) {
                Some((g, e)) => {
                    best = best.max(g);
                    if best >= enough {
                        return best;
                    }
                    if e <= t {
                        break;
                    }
                    lo = hi;
                    hi *= 4.0;
                }
                None => return best,
            }
        }
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            match dual(mid) {
                Some((g, e)) => {
                    best = best.max(g);
                    if best >= enough {
                        return best;
                    }
                    if e > t {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                None => break,
            }
        }
        best
    }

    /// Runs the search.
    pub fn run(self) -> Result<(Attr, SolveReport)> {
        let t0 = Instant::now();
        let fixed = self.fixed_candidates();
        let mut cands = self.candidates(&fixed);
        if cands.is_empty() {
            return Err(ControlError::InvalidSetting {
                field: "support_quantile",
                reason: "no start could be brought into the support region: the \
                         task ellipsoids do not meet the bounds"
                    .into(),
            });
        }
        let mut runner = Runner::new(self.obj, self.bounds, self.settings);
        let stage_settings = SqpSettings {
            max_iterations: self.settings.max_iterations.min(8),
            kkt_tolerance: self.settings.kkt_tolerance.max(1e-3),
            ..*self.settings
        };
        let regions = cands.iter().map(|c| c.region).max().map_or(0, |m| m + 1);
        // Runs the stages of a chain from `x` in region `b`.
        let chain_from = |runner: &mut Runner<'_>, chain: &Chain<'_>, b: usize, mut x: Attr| {
            let region = self.region(b);
            for stage in &chain.stages {
                let mut staged = Runner::new(stage, self.bounds, &stage_settings);
                x = staged.run(x, region.as_ref(), None)?.x;
                runner.iterations += staged.iterations;
                runner.extra_qp_solves += staged.qp_solves();
            }
            Ok::<Attr, ControlError>(x)
        };
        // With a run budget and a warm start the continuation is skipped:
        // the previous cycle's answer is the start a chain would lead to.
        let chains: &[Chain<'_>] = if self.settings.max_runs.is_some() && self.warm.is_some() {
            &[]
        } else {
            &self.chains
        };
        // Chains from the intent end: from the candidate best for their
        // first stage, in that candidate's region.
        for chain in chains.iter().filter(|c| c.from_human.is_none()) {
            let Some(first) = chain.stages.first() else {
                continue;
            };
            let Some((b, x0)) = cands
                .iter()
                .map(|c| (first.value(&c.x), c))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, c)| (c.region, c.x))
            else {
                continue;
            };
            let x = chain_from(&mut runner, chain, b, x0)?;
            cands.push(Candidate {
                region: b,
                f: self.obj.value(&x),
                x,
                priority: true,
            });
        }
        // Regions in order of their best candidate.
        let mut order: Vec<(usize, f64)> = (0..regions)
            .filter_map(|b| {
                cands
                    .iter()
                    .filter(|c| c.region == b)
                    .map(|c| c.f)
                    .min_by(f64::total_cmp)
                    .map(|f| (b, f))
            })
            .collect();
        order.sort_by(|a, b| a.1.total_cmp(&b.1));
        let mut best: Option<(usize, Run)> = None;
        let mut searched = 0;
        let budget = self.settings.max_runs.unwrap_or(usize::MAX);
        let mut runs = 0usize;
        // Each region's best run (by the region it ended in), for step 5.
        let mut region_best: Vec<Option<(Attr, f64)>> = vec![None; self.obj.model.task_count()];
        for &(b, _) in &order {
            let best_f = best.as_ref().map_or(f64::INFINITY, |r| r.1.f);
            if runs >= budget || best_f <= ZERO || self.lower_bound(b, best_f) >= best_f {
                continue;
            }
            searched += 1;
            let region = self.region(b);
            // Chains from the mimic end, in this region, from `H` brought in
            // along the mimic metric.
            for chain in chains {
                let Some(metric) = &chain.from_human else {
                    continue;
                };
                let h = project(&self.human, self.bounds);
                let x0 = match &region {
                    None => Some(h),
                    Some(r) => r.restore_in(&h, self.bounds, metric),
                };
                if let Some(x0) = x0 {
                    let x = chain_from(&mut runner, chain, b, x0)?;
                    cands.push(Candidate {
                        region: b,
                        f: self.obj.value(&x),
                        x,
                        priority: true,
                    });
                }
            }
            let mut mine: Vec<&Candidate> = cands.iter().filter(|c| c.region == b).collect();
            mine.sort_by(|a, c| c.priority.cmp(&a.priority).then(a.f.total_cmp(&c.f)));
            let mut started: Vec<Attr> = Vec::new();
            let mut others = 0;
            for c in mine {
                if runs >= budget || (!c.priority && others >= self.settings.max_starts) {
                    break;
                }
                if started.iter().any(|s| close(s, &c.x)) {
                    continue;
                }
                if !c.priority {
                    others += 1;
                }
                started.push(c.x);
                let (at, run) = self.run_on(&mut runner, &mut runs, budget, b, c.x)?;
                if region_best[at].is_none_or(|(_, f)| run.f < f) {
                    region_best[at] = Some((run.x, run.f));
                }
                if best.as_ref().is_none_or(|r| run.f < r.1.f) {
                    best = Some((at, run));
                }
                if best.as_ref().is_some_and(|r| r.1.f <= ZERO) {
                    break;
                }
            }
        }
        // Issue 33: with a mimic term, a region whose best run ends where
        // the intent term is at least GATE but no longer pulls
        // (`Objective::intent_stalled`: the posterior is saturated there)
        // may have given up a boundary optimum. In every such region, the
        // start of the trade-off curve toward each other task
        // ([`Search::best_on_curve`]) is run too, when it starts within
        // CURVE_SLACK of the best answer. Every region, not only the
        // answer's: the answer may be a point that pays the mimic term to
        // reach the intended task while the better one splits the
        // posterior between two other tasks near `H`.
        let mut curve_runs = 0;
        let mut stalled: Vec<(usize, f64)> = region_best
            .iter()
            .enumerate()
            .filter_map(|(b, r)| r.map(|(x, f)| (b, x, f)))
            .filter(|(_, x, f)| {
                *f > ZERO
                    && self
                        .obj
                        .intent_stalled(x, self.obj.model.attribute_scale(), GATE)
            })
            .map(|(b, _, f)| (b, f))
            .collect();
        stalled.sort_by(|a, b| a.1.total_cmp(&b.1));
        if self.threshold.is_some()
            && self.obj.mimic.is_some()
            && regions > 1
            && runs < budget
            && !stalled.is_empty()
        {
            // The curve's optimum lies where the intent residual is large
            // (the Gauss-Newton model of the intent term is poor there):
            // its runs get CURVE_ITERATIONS times the iterations.
            let curve_settings = SqpSettings {
                max_iterations: self
                    .settings
                    .max_iterations
                    .saturating_mul(CURVE_ITERATIONS),
                ..*self.settings
            };
            let mut curve_runner = Runner::new(self.obj, self.bounds, &curve_settings);
            // Toward every other task, intended or not: sharing the
            // posterior with a task the operator does not intend either can
            // lower `½ Σ (P - T)²` too (from `P = e_b`, 1, to `P = (e_b +
            // e_c)/2`, 0.75, for an intent on a third task).
            'regions: for &(b, _) in &stalled {
                for c in (0..self.obj.model.task_count()).filter(|&c| c != b) {
                    if runs >= budget {
                        break 'regions;
                    }
                    let Some(z) = self.best_on_curve(&fixed, b, c) else {
                        continue;
                    };
                    let now = best.as_ref().map_or(f64::INFINITY, |r| r.1.f);
                    if self.obj.value(&z) > now * (1.0 + CURVE_SLACK) {
                        continue;
                    }
                    // A probe of CURVE_PROBE iterations first: the objective
                    // settles within a few (the KKT certificate takes
                    // longer), so a run still above the best answer after
                    // them is not continued.
                    let probe_settings = SqpSettings {
                        max_iterations: CURVE_PROBE,
                        ..curve_settings
                    };
                    let probe =
                        curve_runner.run(z, self.region(b).as_ref(), Some(&probe_settings))?;
                    runs += 1;
                    curve_runs += 1;
                    if probe.f >= now {
                        continue;
                    }
                    let (at, run) = if runs < budget {
                        let (at, run) =
                            self.run_on(&mut curve_runner, &mut runs, budget, b, probe.x)?;
                        if run.f <= probe.f {
                            (at, run)
                        } else {
                            (b, probe)
                        }
                    } else {
                        (b, probe)
                    };
                    if best.as_ref().is_none_or(|r| run.f < r.1.f) {
                        best = Some((at, run));
                    }
                }
            }
            runner.iterations += curve_runner.iterations;
            runner.extra_qp_solves += curve_runner.qp_solves();
            runner.runs += curve_runner.runs;
            runner.flat_runs += curve_runner.flat_runs;
        }
        let (task, mut best) = best.ok_or_else(|| ControlError::InvalidSetting {
            field: "max_starts",
            reason: "no start was run".into(),
        })?;
        // The best run did not certify its point (it reached its iteration
        // limit, or stalled with a collapsed trust region while crawling
        // along a curved boundary): it goes on from its end, with fresh
        // damping and trust radius, while that lowers the objective.
        for _ in 0..RESTARTS {
            if runs >= budget
                || !matches!(
                    best.status,
                    SolveStatus::MaxIterations | SolveStatus::Stalled
                )
            {
                break;
            }
            let region = self.region(task);
            let more = runner.run(best.x, region.as_ref(), None)?;
            runs += 1;
            if more.f >= best.f {
                break;
            }
            best = more;
        }
        let report = SolveReport {
            status: best.status,
            iterations: runner.iterations,
            qp_solves: runner.qp_solves() + runner.extra_qp_solves,
            starts: cands.len(),
            starts_optimised: runner.runs,
            objective: best.f,
            kkt_residual: best.kkt,
            max_violation: violation(&best.x, self.bounds),
            regions: if self.threshold.is_some() {
                searched
            } else {
                0
            },
            flat_runs: runner.flat_runs,
            support_task: self.threshold.map(|_| task),
            curve_runs,
            elapsed: t0.elapsed(),
        };
        Ok((best.x, report))
    }
}

/// Solves `m x = r` for a symmetric positive definite `m` in place
/// (Cholesky); `false` if it is not positive definite.
fn cholesky_solve(m: &mut [[f64; DIM]; DIM], r: &mut Attr) -> bool {
    for j in 0..DIM {
        let mut d = m[j][j];
        for k in 0..j {
            d -= m[j][k] * m[j][k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        m[j][j] = d;
        for i in j + 1..DIM {
            let mut v = m[i][j];
            for k in 0..j {
                v -= m[i][k] * m[j][k];
            }
            m[i][j] = v / d;
        }
    }
    for i in 0..DIM {
        let mut v = r[i];
        for k in 0..i {
            v -= m[i][k] * r[k];
        }
        r[i] = v / m[i][i];
    }
    for i in (0..DIM).rev() {
        let mut v = r[i];
        for k in i + 1..DIM {
            v -= m[k][i] * r[k];
        }
        r[i] = v / m[i][i];
    }
    true
}
