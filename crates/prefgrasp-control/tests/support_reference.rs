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
                if best < before && std::env::var("REFDEBUG").is_ok() {
                    let p = model.posterior(&x).unwrap();
                    let e = model.mahalanobis_squared(&x).unwrap();
                    eprintln!(
                        "  ref improved: region {b} start#{si} f {best:.6} P {p:.3?} e {e:.2?} x {x:.3?}"
                    );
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

fn run(per_task: usize, seed: u64, starts_per_region: usize) -> Vec<(String, Gaps)> {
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
        let mut g1 = Vec::new();
        let mut g3 = Vec::new();
        let mut coincide = Coincidence::new();
        for cmd in &commands {
            let t = models.intent.infer(&cmd.attributes).unwrap();
            let input =
                StrategyInput::new(&cmd.attributes, &t, hand, &bounds).forward_hint(cmd.forward);
            let h = *cmd.attributes.as_array();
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
            for (strategy, mimic, gaps) in [
                (&c1 as &dyn Strategy, None, &mut g1),
                (&c3 as &dyn Strategy, Some((w, h)), &mut g3),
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
                    &t,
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
        for ((task, habit), [n, c2, c1]) in &coincide {
            println!(
                "{name} task {task} habit {habit}: {n} commands, C3 = C2 on {c2}, C3 = C1 on {c1}"
            );
        }
        out.push((format!("{name} intent"), Gaps { gaps: g1 }));
        out.push((format!("{name} hybrid"), Gaps { gaps: g3 }));
    }
    out
}

fn assert_close(results: &[(String, Gaps)]) {
    for (name, g) in results {
        let mut v = g.gaps.clone();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let within = v.iter().filter(|&&x| x <= 1e-6).count();
        let p99 = v[((n as f64 * 0.99).ceil() as usize).min(n) - 1];
        println!(
            "{name}: {n} commands, gap median {:.2e}, p99 {:.2e}, max {:.2e}, within 1e-6: {within}",
            v[n / 2],
            p99,
            v[n - 1]
        );
        assert!(
            within as f64 >= 0.99 * n as f64,
            "{name}: only {within} of {n} within 1e-6 of the reference"
        );
        assert!(v[n - 1] <= 1e-3, "{name}: gap {} above 1e-3", v[n - 1]);
    }
}

#[test]
fn strategies_reach_the_reference_small() {
    let per_task = std::env::var("REF_PER_TASK").map_or(4, |v| v.parse().unwrap());
    let starts = std::env::var("REF_STARTS").map_or(32, |v| v.parse().unwrap());
    assert_close(&run(per_task, 0x0c0ffee, starts));
}

#[test]
#[ignore = "full reference (≥ 200 commands per hand); .ci/run runs it"]
fn strategies_reach_the_reference_full() {
    assert_close(&run(67, 0x1d1e_5eed, 256));
}
