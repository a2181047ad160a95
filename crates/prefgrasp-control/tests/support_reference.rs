//! C1 and C3 against an exhaustive reference of the same constrained
//! programs (issue 12): eq. 9 / eq. 14 with the bounds, the unit palm
//! direction and the support constraint `min_b e_b(R) <= χ²_9(0.99)`.
//!
//! The reference, per command and strategy: in every task's ellipsoid,
//! seeded random feasible starts (uniform in the ellipsoid, projected onto
//! the feasible set) each polished by a tight local SQP run, plus a dense
//! scan along the segments between the operator's grasp and each task mean
//! and between the means, whose points are kept as they are (no solver
//! involved: an upper bound that does not rely on the local solver) and the
//! best of which are polished too. The reference value is the best of all.
//!
//! `cargo test` runs a small set (12 commands per hand, 32 starts per
//! region); `.ci/run` runs the full one (`--ignored`: 201 commands per hand
//! from a seed used nowhere else, 256 starts per region).

#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use prefgrasp_control::cup::{CupModels, CupTaskData, HumanCommand};
use prefgrasp_control::feasible::project;
use prefgrasp_control::gaussian::{Attr, GaussianTaskModel};
use prefgrasp_control::intent::IntentModel;
use prefgrasp_control::solver::{QpBackend, SqpSettings};
use prefgrasp_control::strategy::{
    HybridStrategy, IntentStrategy, MimicStrategy, Proposal, Strategy, StrategyInput, local_solve,
};
use prefgrasp_control::support::chi_squared_quantile;
use prefgrasp_control::task::TaskDistribution;
use prefgrasp_kinematics::{AttributeBounds, Hand, WorkspaceBox, builtin};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

const DIM: usize = 9;

/// Lower Cholesky factor of a symmetric positive definite matrix.
fn cholesky(m: &[[f64; DIM]; DIM]) -> [[f64; DIM]; DIM] {
    let mut l = [[0.0; DIM]; DIM];
    for i in 0..DIM {
        for j in 0..=i {
            let mut s = m[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                assert!(s > 0.0);
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    l
}

/// A point uniform in the ellipsoid `(x - μ)ᵀ Σ⁻¹ (x - μ) <= t`.
fn in_ellipsoid(rng: &mut StdRng, mu: &Attr, l: &[[f64; DIM]; DIM], t: f64) -> Attr {
    let mut z = [0.0; DIM];
    for v in &mut z {
        *v = StandardNormal.sample(rng);
    }
    let n = z.iter().map(|v| v * v).sum::<f64>().sqrt();
    let r = rng.random::<f64>().powf(1.0 / DIM as f64) * t.sqrt();
    let mut x = *mu;
    for i in 0..DIM {
        for k in 0..=i {
            x[i] += l[i][k] * z[k] / n * r;
        }
    }
    x
}

/// A point on the boundary `e = t` of the ellipsoid, in the direction `u`
/// of whitened coordinates (`x = μ + L u / |u| √t`).
fn on_boundary(mu: &Attr, l: &[[f64; DIM]; DIM], u: &[f64; DIM], t: f64) -> Attr {
    let n = u.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
    let mut x = *mu;
    for i in 0..DIM {
        for k in 0..=i {
            x[i] += l[i][k] * u[k] / n * t.sqrt();
        }
    }
    x
}

/// The inverse of a symmetric positive definite matrix, column by column
/// through its Cholesky factor (the reference's own, not the model's
/// precision).
fn inverse(m: &[[f64; DIM]; DIM]) -> [[f64; DIM]; DIM] {
    let l = cholesky(m);
    let zero = [0.0; DIM];
    let mut out = [[0.0; DIM]; DIM];
    for c in 0..DIM {
        let mut e = [0.0; DIM];
        e[c] = 1.0;
        let z = whiten(&zero, &l, &e);
        // Lᵀ y = z
        let mut y = [0.0; DIM];
        for i in (0..DIM).rev() {
            let mut v = z[i];
            for k in i + 1..DIM {
                v -= l[k][i] * y[k];
            }
            y[i] = v / l[i][i];
        }
        for r in 0..DIM {
            out[r][c] = y[r];
        }
    }
    out
}

/// Whitened coordinates of `x` in an ellipsoid: `L⁻¹ (x - μ)`.
fn whiten(mu: &Attr, l: &[[f64; DIM]; DIM], x: &Attr) -> [f64; DIM] {
    let mut z = [0.0; DIM];
    for i in 0..DIM {
        let mut v = x[i] - mu[i];
        for k in 0..i {
            v -= l[i][k] * z[k];
        }
        z[i] = v / l[i][i];
    }
    z
}

/// Starts on region `b`'s boundary, made without the search's candidates:
/// the boundary points toward the operator's grasp and toward every other
/// task's mean (straight rays in whitened coordinates), the same directions
/// turned by noise of three sizes, and points uniform on the boundary.
fn boundary_starts(
    rng: &mut StdRng,
    model: &GaussianTaskModel,
    b: usize,
    human: &Attr,
    t: f64,
    random: usize,
) -> Vec<Attr> {
    let mu = &model.means()[b];
    let l = cholesky(&model.covariances()[b]);
    let mut toward: Vec<[f64; DIM]> = vec![whiten(mu, &l, human)];
    for (c, m) in model.means().iter().enumerate() {
        if c != b {
            toward.push(whiten(mu, &l, m));
        }
    }
    let mut out = Vec::new();
    for u in &toward {
        let n = u.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
        out.push(on_boundary(mu, &l, u, t));
        for spread in [0.1, 0.3, 0.6] {
            for _ in 0..4 {
                let mut v = [0.0; DIM];
                for i in 0..DIM {
                    let z: f64 = StandardNormal.sample(rng);
                    v[i] = u[i] / n + spread * z;
                }
                out.push(on_boundary(mu, &l, &v, t));
            }
        }
    }
    for _ in 0..random {
        let mut v = [0.0; DIM];
        for x in &mut v {
            *x = StandardNormal.sample(rng);
        }
        out.push(on_boundary(mu, &l, &v, t));
    }
    out
}

/// The reference's own local method, independent of the crate's SQP: an
/// augmented Lagrangian of the program in region `b`,
/// `min f(x) s.t. e_b(x) <= t, x ∈ F` (F: the box and the unit palm
/// direction), each subproblem solved by projected gradient descent with an
/// Armijo backtracking line search in the task model's attribute metric,
/// the projection onto F being the nearest-point map. Returns the last
/// iterate that satisfies `e_b <= t (1 + 1e-9)`, if any.
fn augmented_lagrangian(
    model: &GaussianTaskModel,
    target: &[f64],
    mimic: Option<&(Attr, Attr)>,
    bounds: &AttributeBounds,
    b: usize,
    t: f64,
    start: &Attr,
) -> Option<Attr> {
    let scale = model.attribute_scale();
    let d2: Attr = std::array::from_fn(|i| scale[i] * scale[i]);
    let mu = model.means()[b];
    let prec = &inverse(&model.covariances()[b]);
    // f and its gradient (the posterior's Jacobian), e_b and its gradient.
    let eval = |x: &Attr| -> (f64, Attr, f64, Attr) {
        let (p, jac) = model.posterior_jacobian(x).unwrap();
        let mut f = 0.0;
        let mut g = [0.0; DIM];
        for (k, row) in jac.iter().enumerate() {
            let r = p[k] - target[k];
            f += 0.5 * r * r;
            for i in 0..DIM {
                g[i] += r * row[i];
            }
        }
        if let Some((w, h)) = mimic {
            for i in 0..DIM {
                f += w[i] * (x[i] - h[i]).powi(2);
                g[i] += 2.0 * w[i] * (x[i] - h[i]);
            }
        }
        let mut e = 0.0;
        let mut ge = [0.0; DIM];
        for i in 0..DIM {
            for j in 0..DIM {
                let pij = prec[i][j] * (x[j] - mu[j]);
                e += (x[i] - mu[i]) * pij;
                ge[i] += 2.0 * pij;
            }
        }
        (f, g, e - t, ge)
    };
    let al = |x: &Attr, lam: f64, rho: f64| -> (f64, Attr) {
        let (f, g, c, gc) = eval(x);
        let s = (lam + rho * c).max(0.0);
        let v = f + (s * s - lam * lam) / (2.0 * rho);
        let mut grad = g;
        for i in 0..DIM {
            grad[i] += s * gc[i];
        }
        (v, grad)
    };
    let mut x = project(start, bounds);
    let (mut lam, mut rho) = (0.0_f64, 10.0_f64);
    let mut kept = None;
    let mut last_c = f64::INFINITY;
    for _outer in 0..30 {
        let mut step = 1.0;
        let (mut v, mut g) = al(&x, lam, rho);
        for _inner in 0..400 {
            let mut moved = false;
            for _ in 0..60 {
                let mut y = [0.0; DIM];
                for i in 0..DIM {
                    y[i] = x[i] - step * d2[i] * g[i];
                }
                let y = project(&y, bounds);
                let mut decrease = 0.0;
                for i in 0..DIM {
                    decrease += g[i] * (x[i] - y[i]);
                }
                let (vy, gy) = al(&y, lam, rho);
                if vy <= v - 1e-4 * decrease {
                    let dx = (0..DIM)
                        .map(|i| ((y[i] - x[i]) / scale[i]).abs())
                        .fold(0.0, f64::max);
                    x = y;
                    v = vy;
                    g = gy;
                    step *= 2.0;
                    moved = dx > 1e-13;
                    break;
                }
                step *= 0.5;
            }
            if !moved {
                break;
            }
        }
        let (_, _, c, _) = eval(&x);
        if c <= 1e-9 * t {
            kept = Some(x);
        }
        lam = (lam + rho * c).max(0.0);
        if c > 0.25 * last_c.max(0.0) && c > 1e-9 * t {
            rho *= 10.0;
        }
        last_c = c;
        if c.abs() <= 1e-12 * t && lam == 0.0 {
            break;
        }
    }
    kept
}

/// The objective of eq. 9 / 14 computed here from the posterior, not by
/// the solver.
fn objective(model: &GaussianTaskModel, t: &[f64], mimic: Option<&(Attr, Attr)>, x: &Attr) -> f64 {
    let p = model.posterior(x).unwrap();
    let mut f = 0.5 * p.iter().zip(t).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
    if let Some((w, h)) = mimic {
        for a in 0..DIM {
            f += w[a] * (x[a] - h[a]).powi(2);
        }
    }
    f
}

fn min_mahalanobis(model: &GaussianTaskModel, x: &Attr) -> f64 {
    model
        .mahalanobis_squared(x)
        .unwrap()
        .into_iter()
        .fold(f64::INFINITY, f64::min)
}

struct Reference {
    value: f64,
}

#[allow(clippy::too_many_arguments)]
fn reference(
    model: &GaussianTaskModel,
    intent: &TaskDistribution,
    mimic: Option<(Attr, Attr)>,
    human: &Attr,
    bounds: &AttributeBounds,
    threshold: f64,
    starts_per_region: usize,
    rng: &mut StdRng,
) -> Reference {
    let tight = SqpSettings::default()
        .kkt_tolerance(1e-10)
        .max_iterations(100)
        .backend(QpBackend::ActiveSet);
    let t = intent.probabilities();
    let mut best = f64::INFINITY;
    let consider = |x: &Attr, best: &mut f64| {
        if min_mahalanobis(model, x) <= threshold {
            *best = best.min(objective(model, t, mimic.as_ref(), x));
        }
    };
    let means = model.means();
    // The dense scan: 64 points per segment, kept as they are when they are
    // feasible, the best 4 per region polished.
    let mut anchors = vec![project(human, bounds)];
    anchors.extend(means.iter().map(|m| project(m, bounds)));
    let mut scan: Vec<(f64, usize, Attr)> = Vec::new();
    for i in 0..anchors.len() {
        for j in i + 1..anchors.len() {
            for k in 0..=64 {
                let s = k as f64 / 64.0;
                let mut x = [0.0; DIM];
                for a in 0..DIM {
                    x[a] = anchors[i][a] + s * (anchors[j][a] - anchors[i][a]);
                }
                let x = project(&x, bounds);
                consider(&x, &mut best);
                let d = model.mahalanobis_squared(&x).unwrap();
                let (b, _) = d
                    .iter()
                    .enumerate()
                    .min_by(|a, b| a.1.total_cmp(b.1))
                    .unwrap();
                scan.push((objective(model, t, mimic.as_ref(), &x), b, x));
            }
        }
    }
    scan.sort_by(|a, b| a.0.total_cmp(&b.0));
    for b in 0..model.task_count() {
        let l = cholesky(&model.covariances()[b]);
        let mut starts: Vec<Attr> = scan
            .iter()
            .filter(|s| s.1 == b)
            .take(4)
            .map(|s| s.2)
            .collect();
        starts.push(*human);
        starts.push(means[b]);
        for _ in 0..starts_per_region {
            starts.push(in_ellipsoid(rng, &means[b], &l, threshold));
        }
        // The boundary: rays toward H and the other means first (one per
        // 13 starts), then uniform points.
        let boundary = boundary_starts(rng, model, b, human, threshold, starts_per_region / 2);
        let rays = model.task_count();
        starts.extend(boundary.iter().copied());
        let mut region_best: Option<(f64, Attr)> = None;
        for (si, s) in starts.iter().enumerate() {
            if let Ok((x, _)) = local_solve(
                model,
                intent,
                mimic,
                bounds,
                Some((b, threshold)),
                s,
                &tight,
            ) {
                let before = best;
                consider(&x, &mut best);
                if min_mahalanobis(model, &x) <= threshold {
                    let f = objective(model, t, mimic.as_ref(), &x);
                    if region_best.is_none_or(|r| f < r.0) {
                        region_best = Some((f, x));
                    }
                }
                if best < before && std::env::var("REFDEBUG").is_ok() {
                    let p = model.posterior(&x).unwrap();
                    let e = model.mahalanobis_squared(&x).unwrap();
                    eprintln!(
                        "  ref improved (SQP): region {b} start#{si} f {best:.6} P {p:.3?} e {e:.2?} x {x:.3?}"
                    );
                }
            }
        }
        // The independent polish: the augmented Lagrangian from the rays'
        // boundary points, the 6 best boundary starts and the region's best
        // SQP answer.
        let mut raw: Vec<(f64, Attr)> = boundary
            .iter()
            .map(|x| {
                let y = project(x, bounds);
                (objective(model, t, mimic.as_ref(), &y), y)
            })
            .collect();
        let ray_points: Vec<Attr> = (0..rays).map(|r| boundary[r * 13]).collect();
        raw.sort_by(|a, c| a.0.total_cmp(&c.0));
        let al_starts = ray_points
            .into_iter()
            .chain(raw.iter().take(6).map(|r| r.1))
            .chain(region_best.map(|r| r.1));
        for s in al_starts {
            let Some(x) = augmented_lagrangian(model, t, mimic.as_ref(), bounds, b, threshold, &s)
            else {
                continue;
            };
            if min_mahalanobis(model, &x) <= threshold * (1.0 + 1e-9) {
                let f = objective(model, t, mimic.as_ref(), &x);
                if f < best {
                    if std::env::var("REFDEBUG").is_ok() {
                        let p = model.posterior(&x).unwrap();
                        let e = model.mahalanobis_squared(&x).unwrap();
                        eprintln!(
                            "  ref improved (AL): region {b} f {best:.6} -> {f:.6} P {p:.3?} e {e:.2?} x {x:.3?}"
                        );
                    }
                    best = f;
                }
            }
        }
    }
    Reference { value: best }
}

fn check_feasible(p: &Proposal, model: &GaussianTaskModel, bounds: &AttributeBounds, t: f64) {
    let x = p.attributes.as_array();
    for a in 0..DIM {
        assert!(
            x[a] >= bounds.lower[a] - 1e-12 && x[a] <= bounds.upper[a] + 1e-12,
            "{}: attribute {a} = {} outside [{}, {}]",
            p.strategy,
            x[a],
            bounds.lower[a],
            bounds.upper[a]
        );
    }
    let n = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
    assert!((n - 1.0).abs() <= 1e-9, "{}: |dir| = {n}", p.strategy);
    let e = min_mahalanobis(model, x);
    assert!(e <= t + 1e-9, "{}: support {e} > {t}", p.strategy);
}

struct Gaps {
    gaps: Vec<f64>,
}

/// Per (task, habit): commands, C3 = C2, C3 = C1 (within 1e-3 in every
/// attribute).
type Coincidence = std::collections::BTreeMap<(usize, String), [usize; 3]>;

fn same(a: &Proposal, b: &Proposal) -> bool {
    let (x, y) = (a.attributes.as_array(), b.attributes.as_array());
    (0..DIM).all(|i| (x[i] - y[i]).abs() <= 1e-3)
}

fn run(per_task: usize, seed: u64, starts_per_region: usize, pattern: bool) -> Vec<(String, Gaps)> {
    let models = CupModels::builtin().unwrap();
    let human = builtin::human().unwrap();
    let hands: Vec<(&str, Hand)> = vec![
        ("3-finger", builtin::three_finger().unwrap()),
        ("2-finger", builtin::two_finger().unwrap()),
    ];
    let commands: Vec<HumanCommand> = CupTaskData::default()
        .commands(&human, per_task, seed)
        .unwrap();
    let threshold = chi_squared_quantile(0.99, DIM).unwrap();
    let c1 = IntentStrategy::new(models.robot.clone());
    let c3 = HybridStrategy::new(models.robot.clone(), models.weights);
    let w = c3.coefficients();
    let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed);
    let mut out = Vec::new();
    for (name, hand) in &hands {
        let bounds = hand.attribute_bounds(&WorkspaceBox::default()).unwrap();
        let (mut g1, mut g3, mut g1p, mut g3p) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut coincide = Coincidence::new();
        for cmd in &commands {
            let t = models.intent.infer(&cmd.attributes).unwrap();
            let input =
                StrategyInput::new(&cmd.attributes, &t, hand, &bounds).forward_hint(cmd.forward);
            let (p1, p2, p3) = (
                c1.propose(&input).unwrap(),
                MimicStrategy::new().propose(&input).unwrap(),
                c3.propose(&input).unwrap(),
            );
            let row = coincide
                .entry((cmd.task, cmd.habit.to_string()))
                .or_insert([0; 3]);
            row[0] += 1;
            row[1] += usize::from(same(&p3, &p2));
            row[2] += usize::from(same(&p3, &p1));
            // The intents: the one inferred from the command and, for the
            // pattern of issue 33, every other task made certain (the mimic
            // optimum then lies in the command's own task's region, and the
            // better point may be on that region's boundary facing the
            // intended task's).
            let mut intents = vec![t];
            if pattern {
                for other in (0..models.robot.task_count()).filter(|&o| o != cmd.task) {
                    intents
                        .push(TaskDistribution::one_hot(models.robot.task_count(), other).unwrap());
                }
            }
            for (which, t) in intents.iter().enumerate() {
                let input =
                    StrategyInput::new(&cmd.attributes, t, hand, &bounds).forward_hint(cmd.forward);
                let h = *cmd.attributes.as_array();
                for (strategy, mimic, gaps) in [
                    (
                        &c1 as &dyn Strategy,
                        None,
                        if which == 0 { &mut g1 } else { &mut g1p },
                    ),
                    (
                        &c3 as &dyn Strategy,
                        Some((w, h)),
                        if which == 0 { &mut g3 } else { &mut g3p },
                    ),
                ] {
                    let p = strategy.propose(&input).unwrap();
                    check_feasible(&p, &models.robot, &bounds, threshold);
                    let ours = objective(
                        &models.robot,
                        t.probabilities(),
                        mimic.as_ref(),
                        p.attributes.as_array(),
                    );
                    assert!((ours - p.report.objective).abs() <= 1e-12 * (1.0 + ours));
                    let r = reference(
                        &models.robot,
                        t,
                        mimic,
                        &h,
                        &bounds,
                        threshold,
                        starts_per_region,
                        &mut rng,
                    );
                    if std::env::var("REFDEBUG").is_ok() && ours - r.value > 1e-6 {
                        let e = models
                            .robot
                            .mahalanobis_squared(p.attributes.as_array())
                            .unwrap();
                        let pp = models.robot.posterior(p.attributes.as_array()).unwrap();
                        eprintln!(
                            "MISS {} task {} habit {:?} T {:.3?} ours {ours:.6} ref {:.6} status {:?} regions {} P {pp:.3?} e {e:.2?} x {:.3?} h {h:.3?}",
                            p.strategy,
                            cmd.task,
                            cmd.habit,
                            t.probabilities(),
                            r.value,
                            p.report.status,
                            p.report.regions,
                            p.attributes.as_array()
                        );
                    }
                    gaps.push(ours - r.value);
                }
            }
        }
        for ((task, habit), [n, c2, c1]) in &coincide {
            println!(
                "{name} task {task} habit {habit}: {n} commands, C3 = C2 on {c2}, C3 = C1 on {c1}"
            );
        }
        out.push((format!("{name} intent"), Gaps { gaps: g1 }));
        out.push((format!("{name} hybrid"), Gaps { gaps: g3 }));
        if pattern {
            out.push((format!("{name} intent, {CERTAIN}"), Gaps { gaps: g1p }));
            out.push((format!("{name} hybrid, {CERTAIN}"), Gaps { gaps: g3p }));
        }
    }
    out
}

/// The name suffix of the answers whose intent makes another task certain.
const CERTAIN: &str = "another task certain";

/// Per hand and strategy, over all its answers (the inferred intents and
/// those that make another task certain, issue 33's pattern): at least
/// 99.5 % within 1e-6 of the reference; per set, at least 99.5 % of the
/// inferred intents' answers (none above 1e-3) and 99 % of the certain
/// intents' (whose largest gap is reported, not bounded: the misses left
/// are neighbouring local optima where the posterior splits between two
/// tasks the operator does not intend, docs/benchmarks.md).
fn assert_close(results: &[(String, Gaps)]) {
    let mut pooled: std::collections::BTreeMap<String, (usize, usize)> = Default::default();
    for (name, g) in results {
        let mut v = g.gaps.clone();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let within = v.iter().filter(|&&x| x <= 1e-6).count();
        let p99 = v[((n as f64 * 0.99).ceil() as usize).min(n) - 1];
        println!(
            "{name}: {n} answers, gap median {:.2e}, p99 {:.2e}, max {:.2e}, within 1e-6: {within}",
            v[n / 2],
            p99,
            v[n - 1]
        );
        let certain = name.ends_with(CERTAIN);
        let share = if certain { 0.99 } else { 0.995 };
        assert!(
            within as f64 >= share * n as f64,
            "{name}: only {within} of {n} within 1e-6 of the reference"
        );
        if !certain {
            assert!(v[n - 1] <= 1e-3, "{name}: gap {} above 1e-3", v[n - 1]);
        }
        let key = name
            .trim_end_matches(CERTAIN)
            .trim_end_matches(", ")
            .to_string();
        let e = pooled.entry(key).or_default();
        e.0 += n;
        e.1 += within;
    }
    for (name, (n, within)) in pooled {
        println!("{name}, all intents: {within} of {n} within 1e-6");
        assert!(
            within as f64 >= 0.995 * n as f64,
            "{name}: only {within} of {n} answers within 1e-6 of the reference"
        );
    }
}

#[test]
fn strategies_reach_the_reference_small() {
    let per_task = std::env::var("REF_PER_TASK").map_or(4, |v| v.parse().unwrap());
    let starts = std::env::var("REF_STARTS").map_or(32, |v| v.parse().unwrap());
    let pattern = std::env::var("REF_PATTERN").is_ok();
    assert_close(&run(per_task, 0x0c0ffee, starts, pattern));
}

/// Issue 33: the hybrid's boundary optima. The commands of the control
/// bench (`CupTaskData::commands(&human, 20, 4242)`) whose inferred intent
/// is certain (largest probability at least 0.999), on the 3-finger hand:
/// the mimic optimum of several lies in another task's region, and the
/// better point on that region's boundary facing the intended task (before
/// the trade-off curves the search answered about 1.000 where the
/// reference finds 0.917 to 0.990 on 6 of them).
#[test]
fn hybrid_finds_the_boundary_optima_of_certain_intents() {
    let models = CupModels::builtin().unwrap();
    let human = builtin::human().unwrap();
    let hand = builtin::three_finger().unwrap();
    let bounds = hand.attribute_bounds(&WorkspaceBox::default()).unwrap();
    let threshold = chi_squared_quantile(0.99, DIM).unwrap();
    let c3 = HybridStrategy::new(models.robot.clone(), models.weights);
    let w = c3.coefficients();
    let mut rng = StdRng::seed_from_u64(33);
    let mut checked = 0;
    let mut below_one = 0;
    for cmd in CupTaskData::default().commands(&human, 20, 4242).unwrap() {
        let t = models.intent.infer(&cmd.attributes).unwrap();
        if t.probabilities().iter().fold(0.0_f64, |a, &b| a.max(b)) < 0.999 {
            continue;
        }
        let input =
            StrategyInput::new(&cmd.attributes, &t, &hand, &bounds).forward_hint(cmd.forward);
        let h = *cmd.attributes.as_array();
        let p = c3.propose(&input).unwrap();
        check_feasible(&p, &models.robot, &bounds, threshold);
        let r = reference(
            &models.robot,
            &t,
            Some((w, h)),
            &h,
            &bounds,
            threshold,
            16,
            &mut rng,
        );
        let ours = p.report.objective;
        assert!(
            ours <= r.value + 1e-6,
            "task {} habit {}: ours {ours} above the reference's {} (curve runs {})",
            cmd.task,
            cmd.habit,
            r.value,
            p.report.curve_runs
        );
        checked += 1;
        below_one += usize::from(ours < 0.999);
    }
    assert!(checked >= 15, "{checked} certain intents");
    // The reference's improvements exist: the test would be empty without.
    assert!(below_one >= 3, "{below_one} answers below 0.999");
}

#[test]
#[ignore = "full reference (≥ 400 answers per hand and strategy); .ci/run runs it"]
fn strategies_reach_the_reference_full() {
    // 45 commands per task (135 per hand), each with its inferred intent
    // and with each other task made certain (issue 33's pattern): 405
    // answers per hand and strategy. `REF_SEED` draws other commands (a
    // fresh check of the same bar).
    let seed = std::env::var("REF_SEED").map_or(0x1d1e_5eed, |v| v.parse().unwrap());
    assert_close(&run(45, seed, 64, true));
}
