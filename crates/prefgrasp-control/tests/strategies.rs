//! Acceptance tests of the strategies (issue 4): C2 is the projection of
//! `H`, C1 and C3 are never worse than their starts and stop at a KKT
//! point, C3 moves between C1 and C2 with the mimic weight, every strategy
//! returns a feasible grasp for any command.

#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use std::sync::OnceLock;

use prefgrasp_control::ControlError;
use prefgrasp_control::cup::{CupModels, CupTaskData, HumanCommand};
use prefgrasp_control::feasible::project;
use prefgrasp_control::intent::IntentModel;
use prefgrasp_control::solver::{QpBackend, SolveStatus, SqpSettings};
use prefgrasp_control::strategy::{
    HybridStrategy, IntentStrategy, MimicStrategy, Strategy as AssistStrategy, StrategyInput,
    objective_and_kkt, objective_and_kkt_in,
};
use prefgrasp_control::support::chi_squared_quantile;
use prefgrasp_control::task::TaskDistribution;
use prefgrasp_kinematics::{AttributeBounds, GraspAttributes, Hand, Vector, WorkspaceBox, builtin};
use proptest::prelude::*;

/// The KKT tolerance the solver is run with and tested against.
const KKT_TOL: f64 = 1e-6;

struct Fixture {
    models: CupModels,
    hands: Vec<Hand>,
    commands: Vec<HumanCommand>,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let human = builtin::human().unwrap();
        Fixture {
            models: CupModels::builtin().unwrap(),
            hands: vec![
                builtin::three_finger().unwrap(),
                builtin::two_finger().unwrap(),
            ],
            commands: CupTaskData::default().commands(&human, 4, 17).unwrap(),
        }
    })
}

/// The support threshold `χ²_9(0.99)`.
fn threshold() -> f64 {
    chi_squared_quantile(0.99, 9).unwrap()
}

/// Whether `x` is in the default support region of the robot model.
fn in_support(m: &CupModels, x: &[f64]) -> bool {
    m.robot
        .mahalanobis_squared(x)
        .unwrap()
        .into_iter()
        .fold(f64::INFINITY, f64::min)
        <= threshold()
}

fn bounds(hand: &Hand) -> AttributeBounds {
    hand.attribute_bounds(&WorkspaceBox::default()).unwrap()
}

fn feasible(a: &GraspAttributes, b: &AttributeBounds) {
    assert!(b.contains(a, 1e-12), "{a:?} outside {b:?}");
    assert!((a.palm_direction().length() - 1.0).abs() <= 1e-9);
}

#[test]
fn mimic_is_the_projection_of_h() {
    let f = fixture();
    let hand = &f.hands[0];
    let t = TaskDistribution::uniform(3).unwrap();
    let mut b = bounds(hand);
    // Inside the bounds: R = H exactly.
    let h = GraspAttributes::new(
        Vector::new(0.0, -1.0, 0.0),
        Vector::new(0.01, 0.06, 0.05),
        [0.3, 0.5, 0.7],
    )
    .unwrap();
    let p = MimicStrategy::new()
        .propose(&StrategyInput::new(&h, &t, hand, &b))
        .unwrap();
    assert_eq!(p.attributes, h);
    assert_eq!(p.report.status, SolveStatus::ClosedForm);
    // Out of reach: palm centre and closures clamp, direction onto the
    // part of the sphere the box allows.
    b.upper[3] = 0.0; // x <= 0
    b.upper[7] = 0.4; // index closure <= 0.4
    b.lower[2] = 0.0; // palm direction z >= 0
    let h = GraspAttributes::new(
        Vector::new(0.6, 0.0, -0.8),
        Vector::new(0.1, 0.3, 0.05),
        [0.3, 0.5, 0.7],
    )
    .unwrap();
    let p = MimicStrategy::new()
        .propose(&StrategyInput::new(&h, &t, hand, &b))
        .unwrap();
    let r = p.attributes.as_array();
    let expect = [1.0, 0.0, 0.0, 0.0, 0.25, 0.05, 0.3, 0.4, 0.7];
    for i in 0..9 {
        assert!(
            (r[i] - expect[i]).abs() < 1e-12,
            "{i}: {} vs {}",
            r[i],
            expect[i]
        );
    }
    assert!(
        (p.report.objective
            - 0.5 * (0.4f64.powi(2) + 0.8f64.powi(2) + 0.01 + 0.05f64.powi(2) + 0.01))
            .abs()
            < 1e-12
    );
    // The configuration realises the attributes.
    let back = hand.attributes(&p.configuration).unwrap();
    for i in 0..9 {
        assert!((back.as_array()[i] - r[i]).abs() < 1e-9);
    }
}

fn settings(backend: QpBackend) -> SqpSettings {
    SqpSettings::default()
        .backend(backend)
        .kkt_tolerance(KKT_TOL)
}

#[test]
fn intent_and_hybrid_beat_every_start_and_stop_at_kkt_points() {
    let f = fixture();
    let m = &f.models;
    for backend in [QpBackend::Clarabel, QpBackend::ActiveSet] {
        let c1 = IntentStrategy::new(m.robot.clone()).settings(settings(backend));
        let c3 = HybridStrategy::new(m.robot.clone(), m.weights).settings(settings(backend));
        let mut converged = 0;
        let mut total = 0;
        for hand in &f.hands {
            let b = bounds(hand);
            for cmd in &f.commands {
                let t = m.intent.infer(&cmd.attributes).unwrap();
                let input =
                    StrategyInput::new(&cmd.attributes, &t, hand, &b).forward_hint(cmd.forward);
                let mut starts = vec![*cmd.attributes.as_array()];
                starts.extend(m.robot.means().iter().copied());
                for (mimic, p) in [
                    (None, c1.propose(&input).unwrap()),
                    (
                        Some((c3.coefficients(), *cmd.attributes.as_array())),
                        c3.propose(&input).unwrap(),
                    ),
                ] {
                    feasible(&p.attributes, &b);
                    assert!(in_support(m, p.attributes.as_slice()));
                    let region = p.report.support_task.map(|k| (k, threshold()));
                    assert!(region.is_some());
                    let (obj, kkt) = objective_and_kkt_in(
                        &m.robot,
                        &t,
                        mimic,
                        &b,
                        region,
                        p.attributes.as_slice(),
                    )
                    .unwrap();
                    assert!((obj - p.report.objective).abs() <= 1e-12 * (1.0 + obj));
                    // Never worse than any start that lies in the support.
                    for s in &starts {
                        let x = project(s, &b);
                        if !in_support(m, &x) {
                            continue;
                        }
                        let (fs, _) = objective_and_kkt(&m.robot, &t, mimic, &b, &x).unwrap();
                        assert!(obj <= fs + 1e-12, "{}: {obj} above start {fs}", p.strategy);
                    }
                    total += 1;
                    if p.report.status == SolveStatus::Converged {
                        converged += 1;
                        assert!(kkt <= KKT_TOL, "{kkt}");
                        assert!(p.report.kkt_residual <= KKT_TOL);
                    }
                }
            }
        }
        // Almost every run reaches the KKT test within the iteration limit
        // (clarabel's interior-point QP answers are accurate to about 1e-8,
        // so more of its runs end as `Stalled` just above the tolerance; the
        // objectives are checked against the exhaustive reference in
        // tests/support_reference.rs).
        let share = if backend == QpBackend::Clarabel { 8 } else { 9 };
        assert!(
            converged * 10 >= total * share,
            "{backend:?}: {converged}/{total} converged"
        );
    }
}

#[test]
fn backends_agree() {
    let f = fixture();
    let m = &f.models;
    let hand = &f.hands[0];
    let b = bounds(hand);
    for cmd in f.commands.iter().take(6) {
        let t = m.intent.infer(&cmd.attributes).unwrap();
        let input = StrategyInput::new(&cmd.attributes, &t, hand, &b);
        let a = IntentStrategy::new(m.robot.clone())
            .settings(settings(QpBackend::Clarabel))
            .propose(&input)
            .unwrap();
        let c = IntentStrategy::new(m.robot.clone())
            .settings(settings(QpBackend::ActiveSet))
            .propose(&input)
            .unwrap();
        assert!(
            (a.report.objective - c.report.objective).abs() < 1e-6,
            "{} vs {}",
            a.report.objective,
            c.report.objective
        );
    }
}

#[test]
fn hybrid_moves_from_intent_to_mimic_with_the_mimic_weight() {
    let f = fixture();
    let m = &f.models;
    let hand = &f.hands[0];
    let b = bounds(hand);
    let kappas = [0.0, 0.01, 0.1, 1.0, 10.0, 1e3, 1e6];
    // The literal programs (no support constraint): κ → ∞ is C2 there.
    let s = settings(QpBackend::ActiveSet).max_iterations(100);
    let c1 = IntentStrategy::new(m.robot.clone())
        .settings(s)
        .support(None);
    let mut sums = vec![0.0; kappas.len()];
    for cmd in &f.commands {
        let t = m.intent.infer(&cmd.attributes).unwrap();
        let input = StrategyInput::new(&cmd.attributes, &t, hand, &b);
        let r1 = c1.propose(&input).unwrap();
        let r2 = MimicStrategy::new().propose(&input).unwrap();
        let w = m.weights.coefficients();
        let dist = |a: &GraspAttributes| -> f64 {
            (0..9)
                .map(|i| w[i] * (a.as_array()[i] - r2.attributes.as_array()[i]).powi(2))
                .sum::<f64>()
        };
        let mut prev_intent = -1.0;
        for (k, &kappa) in kappas.iter().enumerate() {
            let c3 = HybridStrategy::new(m.robot.clone(), m.weights)
                .mimic_weight(kappa)
                .settings(s)
                .support(None);
            let r3 = c3.propose(&input).unwrap();
            if kappa == 0.0 {
                // No mimic term: C3 is C1 (up to round-off: C3 has one
                // more start, the end of its continuation).
                assert!(r3.report.objective <= r1.report.objective + 1e-12);
                let gap = (0..9)
                    .map(|i| (r3.attributes.as_array()[i] - r1.attributes.as_array()[i]).abs())
                    .fold(0.0, f64::max);
                assert!(gap < 1e-6 || r3.report.objective < r1.report.objective - 1e-12);
            }
            let (intent_obj, _) =
                objective_and_kkt(&m.robot, &t, None, &b, r3.attributes.as_slice()).unwrap();
            // The intent part can only get worse as the mimic weight grows.
            assert!(
                intent_obj >= prev_intent - 1e-6,
                "κ {kappa}: {intent_obj} < {prev_intent}"
            );
            prev_intent = intent_obj;
            sums[k] += dist(&r3.attributes);
        }
        // Very large weight: C3 is C2.
        let c3 = HybridStrategy::new(m.robot.clone(), m.weights)
            .mimic_weight(1e6)
            .settings(s)
            .support(None);
        assert!(dist(&c3.propose(&input).unwrap().attributes) < 1e-6);
    }
    for k in 1..kappas.len() {
        assert!(sums[k] <= sums[k - 1] + 1e-9, "{sums:?}");
    }
    assert!(sums[0] > 10.0 * sums[kappas.len() - 1] + 1e-3, "{sums:?}");
}

#[test]
fn warm_start_reuses_the_previous_cycle() {
    let f = fixture();
    let m = &f.models;
    let hand = &f.hands[1];
    let b = bounds(hand);
    let cmd = &f.commands[0];
    let t = m.intent.infer(&cmd.attributes).unwrap();
    let c3 = HybridStrategy::new(m.robot.clone(), m.weights);
    let first = c3
        .propose(&StrategyInput::new(&cmd.attributes, &t, hand, &b))
        .unwrap();
    let second = c3
        .propose(&StrategyInput::new(&cmd.attributes, &t, hand, &b).warm_start(&first.attributes))
        .unwrap();
    assert!(second.report.objective <= first.report.objective + 1e-15);
    assert!(second.report.iterations <= first.report.iterations);
}

/// A strategy keeps its command-independent candidates between calls: a
/// used strategy proposes exactly what a fresh one does, also after its
/// model or its bounds change (the kept candidates are then remade).
#[test]
fn kept_candidates_give_what_a_fresh_search_gives() {
    let f = fixture();
    let m = &f.models;
    let other = CupModels::fit(
        &CupTaskData::default(),
        60,
        99,
        &prefgrasp_control::gaussian::GaussianParams::default(),
    )
    .unwrap();
    let mut used_c1 = IntentStrategy::new(m.robot.clone());
    let mut used_c3 = HybridStrategy::new(m.robot.clone(), m.weights);
    // Rounds: a model and a hand each; within a round the kept candidates
    // are reused, between rounds the model or the bounds change.
    let rounds = [
        (&m.robot, 0),
        (&other.robot, 0),
        (&m.robot, 0),
        (&m.robot, 1),
    ];
    for (round, (model, which)) in rounds.into_iter().enumerate() {
        used_c1.model = model.clone();
        used_c3.model = model.clone();
        for (k, cmd) in f.commands.iter().enumerate() {
            let hand = &f.hands[which];
            let b = bounds(hand);
            let t = m.intent.infer(&cmd.attributes).unwrap();
            let input = StrategyInput::new(&cmd.attributes, &t, hand, &b);
            let fresh_c1 = IntentStrategy::new(model.clone());
            let fresh_c3 = HybridStrategy::new(model.clone(), m.weights);
            for (used, fresh) in [
                (
                    &used_c1 as &dyn AssistStrategy,
                    &fresh_c1 as &dyn AssistStrategy,
                ),
                (&used_c3, &fresh_c3),
            ] {
                let a = used.propose(&input).unwrap();
                let c = fresh.propose(&input).unwrap();
                assert_eq!(a.attributes, c.attributes, "round {round} command {k}");
                assert_eq!(a.report.iterations, c.report.iterations);
            }
        }
    }
}

/// A run budget bounds the runs of every search, and the full search (which
/// runs the budgeted search's runs first, then more) is never worse; a
/// zero budget is refused.
#[test]
fn run_budget_bounds_the_search() {
    let f = fixture();
    let m = &f.models;
    let mut capped = 0;
    for hand in &f.hands {
        let b = bounds(hand);
        for cmd in &f.commands {
            let t = m.intent.infer(&cmd.attributes).unwrap();
            let input = StrategyInput::new(&cmd.attributes, &t, hand, &b);
            for budget in [1, 2, 3] {
                let s = SqpSettings::default().max_runs(Some(budget));
                let pairs: [(Box<dyn AssistStrategy>, Box<dyn AssistStrategy>); 2] = [
                    (
                        Box::new(IntentStrategy::new(m.robot.clone()).settings(s)),
                        Box::new(IntentStrategy::new(m.robot.clone())),
                    ),
                    (
                        Box::new(HybridStrategy::new(m.robot.clone(), m.weights).settings(s)),
                        Box::new(HybridStrategy::new(m.robot.clone(), m.weights)),
                    ),
                ];
                for (budgeted, full) in &pairs {
                    let p = budgeted.propose(&input).unwrap();
                    let q = full.propose(&input).unwrap();
                    assert!(p.report.starts_optimised <= budget, "{:?}", p.report);
                    assert!(b.contains(&p.attributes, 1e-12));
                    assert!(p.report.max_violation <= 1e-12);
                    assert!(
                        q.report.objective <= p.report.objective + 1e-12,
                        "full {} budgeted {}",
                        q.report.objective,
                        p.report.objective
                    );
                    capped += usize::from(q.report.starts_optimised > budget);
                }
            }
        }
    }
    // The budget did cut some searches short (else this tests nothing).
    assert!(capped > 0);
    let zero =
        IntentStrategy::new(m.robot.clone()).settings(SqpSettings::default().max_runs(Some(0)));
    let hand = &f.hands[0];
    let b = bounds(hand);
    let cmd = &f.commands[0];
    let t = m.intent.infer(&cmd.attributes).unwrap();
    let err = zero
        .propose(&StrategyInput::new(&cmd.attributes, &t, hand, &b))
        .unwrap_err();
    assert!(
        matches!(
            err,
            ControlError::InvalidSetting {
                field: "max_runs",
                ..
            }
        ),
        "{err}"
    );
}

/// A control loop's search (a run budget and a warm start: the scan toward
/// the means is skipped) from the full search's answer keeps it or finds
/// better, within the budget; from another command's answer (a jump) it
/// stays feasible and within the budget.
#[test]
fn warm_budgeted_search_keeps_the_full_searchs_answer() {
    let f = fixture();
    let m = &f.models;
    for hand in &f.hands {
        let b = bounds(hand);
        for (k, cmd) in f.commands.iter().enumerate() {
            let t = m.intent.infer(&cmd.attributes).unwrap();
            let input = StrategyInput::new(&cmd.attributes, &t, hand, &b);
            let s = SqpSettings::default().max_runs(Some(2));
            let pairs: [(Box<dyn AssistStrategy>, Box<dyn AssistStrategy>); 2] = [
                (
                    Box::new(IntentStrategy::new(m.robot.clone()).settings(s)),
                    Box::new(IntentStrategy::new(m.robot.clone())),
                ),
                (
                    Box::new(HybridStrategy::new(m.robot.clone(), m.weights).settings(s)),
                    Box::new(HybridStrategy::new(m.robot.clone(), m.weights)),
                ),
            ];
            let other = &f.commands[(k + 1) % f.commands.len()];
            let t_other = m.intent.infer(&other.attributes).unwrap();
            for (budgeted, full) in &pairs {
                let q = full.propose(&input).unwrap();
                let p = budgeted.propose(&input.warm_start(&q.attributes)).unwrap();
                assert!(p.report.starts_optimised <= 2, "{:?}", p.report);
                assert!(b.contains(&p.attributes, 1e-12));
                assert!(
                    p.report.objective <= q.report.objective + 1e-9 * (1.0 + q.report.objective),
                    "warm {} full {}",
                    p.report.objective,
                    q.report.objective
                );
                let jump = full
                    .propose(&StrategyInput::new(&other.attributes, &t_other, hand, &b))
                    .unwrap();
                let p = budgeted
                    .propose(&input.warm_start(&jump.attributes))
                    .unwrap();
                assert!(p.report.starts_optimised <= 2, "{:?}", p.report);
                assert!(b.contains(&p.attributes, 1e-12));
                assert!(p.report.max_violation <= 1e-12);
            }
        }
    }
}

#[test]
fn invalid_inputs_are_errors() {
    let f = fixture();
    let m = &f.models;
    let hand = &f.hands[0];
    let cmd = &f.commands[0];
    let t = m.intent.infer(&cmd.attributes).unwrap();
    let c1 = IntentStrategy::new(m.robot.clone());
    let mut b = bounds(hand);
    b.lower[4] = 1.0;
    let err = c1
        .propose(&StrategyInput::new(&cmd.attributes, &t, hand, &b))
        .unwrap_err();
    assert!(
        matches!(
            err,
            ControlError::InvertedBounds {
                attribute: "palm_centre_y",
                ..
            }
        ),
        "{err}"
    );
    let mut b = bounds(hand);
    b.upper[6] = f64::NAN;
    assert!(matches!(
        MimicStrategy::new().propose(&StrategyInput::new(&cmd.attributes, &t, hand, &b)),
        Err(ControlError::NonFinite { .. })
    ));
    let b = bounds(hand);
    let t2 = TaskDistribution::uniform(2).unwrap();
    assert!(matches!(
        c1.propose(&StrategyInput::new(&cmd.attributes, &t2, hand, &b)),
        Err(ControlError::InvalidDistribution { .. })
    ));
    let nan_hint = StrategyInput::new(&cmd.attributes, &t, hand, &b).forward_hint(Vector::new(
        0.0,
        f64::NAN,
        1.0,
    ));
    assert!(matches!(
        MimicStrategy::new().propose(&nan_hint),
        Err(ControlError::NonFinite {
            what: "forward_hint",
            index: 1,
            ..
        })
    ));
    let bad = IntentStrategy::new(m.robot.clone()).settings(SqpSettings::default().max_starts(0));
    assert!(
        bad.propose(&StrategyInput::new(&cmd.attributes, &t, hand, &b))
            .is_err()
    );
    let bad = HybridStrategy::new(m.robot.clone(), m.weights).mimic_weight(-1.0);
    assert!(
        bad.propose(&StrategyInput::new(&cmd.attributes, &t, hand, &b))
            .is_err()
    );
    assert!(matches!(
        m.robot.posterior(&[0.0; 8]),
        Err(ControlError::WrongLength { got: 8, .. })
    ));
}

fn arb_command() -> impl Strategy<Value = (GraspAttributes, Vec<f64>)> {
    (
        prop::array::uniform3(-1.0f64..1.0),
        prop::array::uniform3(-0.4f64..0.4),
        prop::array::uniform3(-0.2f64..1.2),
        prop::array::uniform3(0.0f64..1.0),
    )
        .prop_filter_map("zero direction", |(d, c, k, t)| {
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if n < 1e-3 {
                return None;
            }
            let a = GraspAttributes::from_array_normalised([
                d[0], d[1], d[2], c[0], c[1], c[2], k[0], k[1], k[2],
            ])
            .ok()?;
            let s: f64 = t.iter().sum::<f64>() + 1e-3;
            let t = t.iter().map(|v| (v + 1e-3 / 3.0) / s).collect();
            Some((a, t))
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn every_strategy_returns_a_feasible_grasp((h, t) in arb_command(), which in 0usize..2, backend in 0usize..2) {
        let f = fixture();
        let m = &f.models;
        let hand = &f.hands[which];
        let b = bounds(hand);
        let t = TaskDistribution::new(t).unwrap();
        let s = settings(if backend == 0 { QpBackend::Clarabel } else { QpBackend::ActiveSet });
        let strategies: Vec<Box<dyn AssistStrategy>> = vec![
            Box::new(IntentStrategy::new(m.robot.clone()).settings(s)),
            Box::new(MimicStrategy::new()),
            Box::new(HybridStrategy::new(m.robot.clone(), m.weights).settings(s)),
        ];
        for st in &strategies {
            let p = st.propose(&StrategyInput::new(&h, &t, hand, &b)).unwrap();
            prop_assert!(b.contains(&p.attributes, 1e-12));
            prop_assert!((p.attributes.palm_direction().length() - 1.0).abs() <= 1e-9);
            prop_assert!(p.report.max_violation <= 1e-12);
            prop_assert!(p.report.objective.is_finite());
            prop_assert_eq!(p.configuration.joints.len(), hand.model.dof());
        }
    }
}

#[test]
fn converged_points_are_first_order_stationary() {
    // Independent of the solver's own KKT measure: no small feasible move
    // from a converged point decreases the objective by more than the
    // second-order amount.
    let f = fixture();
    let m = &f.models;
    let hand = &f.hands[0];
    let b = bounds(hand);
    let scale = *m.robot.attribute_scale();
    let c1 = IntentStrategy::new(m.robot.clone());
    let c3 = HybridStrategy::new(m.robot.clone(), m.weights);
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let mut checked = 0;
    for cmd in f.commands.iter().step_by(2) {
        let t = m.intent.infer(&cmd.attributes).unwrap();
        let input = StrategyInput::new(&cmd.attributes, &t, hand, &b);
        for (mimic, p) in [
            (None, c1.propose(&input).unwrap()),
            (
                Some((c3.coefficients(), *cmd.attributes.as_array())),
                c3.propose(&input).unwrap(),
            ),
        ] {
            if p.report.status != SolveStatus::Converged {
                continue;
            }
            checked += 1;
            let x = *p.attributes.as_array();
            let (f0, _) = objective_and_kkt(&m.robot, &t, mimic, &b, &x).unwrap();
            for _ in 0..100 {
                let eps = 1e-4;
                let mut y = x;
                for i in 0..9 {
                    y[i] += eps * scale[i].max(1e-6) * rnd();
                }
                let y = project(&y, &b);
                if !in_support(m, &y) {
                    continue;
                }
                let (fy, _) = objective_and_kkt(&m.robot, &t, mimic, &b, &y).unwrap();
                assert!(fy >= f0 - 1e-6, "{}: {fy} < {f0}", p.strategy);
            }
        }
    }
    assert!(checked >= 10, "{checked}");
}

#[test]
fn non_convergence_is_reported_with_a_feasible_best_point() {
    let f = fixture();
    let m = &f.models;
    let hand = &f.hands[1];
    let b = bounds(hand);
    let s = SqpSettings::default()
        .max_iterations(1)
        .kkt_tolerance(1e-14);
    let c3 = HybridStrategy::new(m.robot.clone(), m.weights).settings(s);
    let mut reported = 0;
    for cmd in &f.commands {
        let t = m.intent.infer(&cmd.attributes).unwrap();
        let p = c3
            .propose(&StrategyInput::new(&cmd.attributes, &t, hand, &b))
            .unwrap();
        feasible(&p.attributes, &b);
        let (fh, _) = objective_and_kkt(
            &m.robot,
            &t,
            Some((c3.coefficients(), *cmd.attributes.as_array())),
            &b,
            &project(cmd.attributes.as_array(), &b),
        )
        .unwrap();
        if in_support(m, &project(cmd.attributes.as_array(), &b)) {
            assert!(p.report.objective <= fh + 1e-12);
        }
        if matches!(
            p.report.status,
            SolveStatus::MaxIterations | SolveStatus::Stalled
        ) {
            assert!(!p.report.status.is_optimal());
            assert!(p.report.kkt_residual > 1e-14);
            reported += 1;
        }
    }
    assert!(reported > 0);
}

#[test]
fn diagonal_models_and_given_intents_work_too() {
    use prefgrasp_control::gaussian::{CovarianceKind, GaussianParams};
    use prefgrasp_control::intent::FixedIntent;
    use prefgrasp_control::task::{HAND_OVER, TaskSet};
    let f = fixture();
    let data = CupTaskData::default();
    let naive = GaussianParams::default()
        .covariance(CovarianceKind::Diagonal)
        .fit(&data.robot_samples(100, 5).unwrap())
        .unwrap();
    let given = FixedIntent::task(TaskSet::cup(), HAND_OVER).unwrap();
    let hand = &f.hands[0];
    let b = bounds(hand);
    let c1 = IntentStrategy::new(naive.clone());
    for cmd in f.commands.iter().take(6) {
        let t = given.infer(&cmd.attributes).unwrap();
        assert_eq!(t.probabilities(), [0.0, 0.0, 1.0]);
        let p = c1
            .propose(&StrategyInput::new(&cmd.attributes, &t, hand, &b))
            .unwrap();
        feasible(&p.attributes, &b);
        assert!(naive.posterior(p.attributes.as_slice()).unwrap()[2] > 0.99);
    }
}

#[test]
fn robot_model_jacobian_matches_finite_differences() {
    let f = fixture();
    let m = &f.models.robot;
    let mut largest = 0.0_f64;
    for cmd in f.commands.iter().step_by(3) {
        // Between the task means, where the posterior is not saturated.
        let mut x = *cmd.attributes.as_array();
        for i in 0..9 {
            x[i] = 0.5 * x[i] + 0.25 * (m.means()[0][i] + m.means()[2][i]);
        }
        let (p, j) = m.posterior_jacobian(&x).unwrap();
        let scale = m.attribute_scale();
        for (a, s) in scale.iter().enumerate() {
            largest = largest.max(j.iter().map(|r| (r[a] * s).abs()).fold(0.0, f64::max));
        }
        for a in 0..9 {
            let h = 1e-5 * scale[a];
            let (mut xp, mut xm) = (x, x);
            xp[a] += h;
            xm[a] -= h;
            let (pp, pm) = (m.posterior(&xp).unwrap(), m.posterior(&xm).unwrap());
            for bb in 0..p.len() {
                let fd = (pp[bb] - pm[bb]) / (2.0 * h);
                let tol = 1e-6 * (1.0 + j[bb][a].abs()) / scale[a].min(1.0);
                assert!(
                    (fd - j[bb][a]).abs() <= tol,
                    "task {bb} attr {a}: {fd} vs {}",
                    j[bb][a]
                );
            }
        }
    }
}

#[test]
fn continuation_never_makes_the_hybrid_worse_and_is_checked() {
    // The continuation's ends join the starts of their regions, so the
    // hybrid with them is never worse than without (the global search is
    // otherwise the same); how much they matter is measured against the
    // exhaustive reference (tests/support_reference.rs, docs/benchmarks.md).
    let f = fixture();
    let m = &f.models;
    let hand = &f.hands[0];
    let b = bounds(hand);
    let with = HybridStrategy::new(m.robot.clone(), m.weights);
    let without = HybridStrategy::new(m.robot.clone(), m.weights)
        .continuation(vec![])
        .continuation_from_mimic(vec![]);
    for cmd in &f.commands {
        let t = m.intent.infer(&cmd.attributes).unwrap();
        let input = StrategyInput::new(&cmd.attributes, &t, hand, &b);
        let a = with.propose(&input).unwrap();
        let c = without.propose(&input).unwrap();
        assert!(a.report.objective <= c.report.objective + 1e-9);
    }
    let uniform = TaskDistribution::uniform(3).unwrap();
    let input = StrategyInput::new(&f.commands[0].attributes, &uniform, hand, &b);
    for bad in [
        HybridStrategy::new(m.robot.clone(), m.weights).continuation(vec![1.5]),
        HybridStrategy::new(m.robot.clone(), m.weights).continuation_from_mimic(vec![0.5]),
        HybridStrategy::new(m.robot.clone(), m.weights).continuation_from_mimic(vec![f64::NAN]),
    ] {
        assert!(matches!(
            bad.propose(&input),
            Err(ControlError::InvalidSetting { .. })
        ));
    }
    for q in [0.0, 1.0, -0.5, f64::NAN] {
        for r in [
            IntentStrategy::new(m.robot.clone())
                .support(Some(q))
                .propose(&input),
            HybridStrategy::new(m.robot.clone(), m.weights)
                .support(Some(q))
                .propose(&input),
        ] {
            assert!(matches!(
                r,
                Err(ControlError::InvalidSetting {
                    field: "support_quantile",
                    ..
                })
            ));
        }
    }
}

#[test]
fn saturated_flat_points_are_not_reported_as_converged() {
    // A local run of C1 from the mean of Move for an ambiguous intent: the
    // posterior there is saturated ([0, 1, 0] to round-off), its gradient
    // vanishes and the KKT test passes in a flat region. The run says so
    // (`Flat`); the global search finds a point with P(R) = T instead.
    use prefgrasp_control::strategy::local_solve;
    let f = fixture();
    let m = &f.models;
    let hand = &f.hands[0];
    let b = bounds(hand);
    let t = TaskDistribution::new(vec![0.435, 0.565, 0.0]).unwrap();
    let mv = m.robot.means()[1];
    let p = m.robot.posterior(&project(&mv, &b)).unwrap();
    assert!(p[1] > 1.0 - 1e-9, "{p:?}");
    let (_, local) = local_solve(
        &m.robot,
        &t,
        None,
        &b,
        Some((1, threshold())),
        &mv,
        &SqpSettings::default(),
    )
    .unwrap();
    assert_eq!(local.status, SolveStatus::Flat);
    assert!(!local.status.is_optimal());
    assert!(local.objective > 0.1);
    assert_eq!(local.flat_runs, 1);
    let cmd = f.commands.iter().find(|c| c.task == 1).unwrap();
    let global = IntentStrategy::new(m.robot.clone())
        .propose(&StrategyInput::new(&cmd.attributes, &t, hand, &b))
        .unwrap();
    assert_eq!(global.report.status, SolveStatus::Converged);
    assert!(
        global.report.objective < 1e-9,
        "{}",
        global.report.objective
    );
    let pr = m.robot.posterior(global.attributes.as_slice()).unwrap();
    for k in 0..3 {
        assert!((pr[k] - t.probabilities()[k]).abs() < 1e-4, "{pr:?}");
    }
    assert!(in_support(m, global.attributes.as_slice()));
}
