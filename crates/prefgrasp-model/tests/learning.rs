//! Learning behaviour on generated problems: accuracy on a known linear
//! utility, SMUWT vs baseline stability under label noise, determinism.

use prefgrasp_model::prelude::*;
use prefgrasp_model::synthetic::LinearUtilityProblem;
use prefgrasp_model::{Choice, Rollback, Trainer};

/// The model learns a known linear utility: >= 0.95 exact-order accuracy on
/// held-out examples, with the paper's squared-error loss and with the
/// Plackett-Luce loss.
#[test]
fn linear_utility_is_learned_to_95_percent() {
    let data = LinearUtilityProblem::default()
        .examples(1500)
        .generate(42)
        .unwrap();
    let split = data.split(SplitFractions::new(0.8, 0.0, 0.2).unwrap(), 42);
    let test = data.subset(&split.test).unwrap();
    for (loss, iterations) in [(Loss::SquaredError, 3000), (Loss::PlackettLuce, 1500)] {
        let model = PreferenceModel::new(3, 5, &[10], 1).unwrap();
        let cfg = TrainConfig::default()
            .loss(loss)
            .optimizer(Optimizer::adam(0.02));
        let mut t = Trainer::on_subset(model, &data, &split.train, cfg).unwrap();
        let before = t.model().evaluate(&test).unwrap().accuracy;
        t.run(iterations).unwrap();
        let m = t.model().evaluate(&test).unwrap();
        println!(
            "{loss:?}: held-out exact-order accuracy {before:.3} -> {:.3} (least-preferred {:.3}, tau {:.3})",
            m.accuracy, m.least_preferred_accuracy, m.kendall_tau
        );
        assert!(m.accuracy >= 0.95, "{loss:?}: {}", m.accuracy);
        assert!(before < 0.5);
    }
}

fn noisy(seed: u64) -> RankingDataset {
    LinearUtilityProblem::default()
        .examples(400)
        .noise(0.3)
        .random_rank(0.15)
        .generate(seed)
        .expect("a valid generated problem")
}

/// A shortened protocol (20 stages of 100 iterations) keeps the test quick.
fn smu(metric: SmuMetric, seed: u64) -> SmuConfig {
    SmuConfig::default()
        .metric(metric)
        .iterations_per_stage(100)
        .seed(seed)
}

fn baseline(seed: u64) -> BaselineConfig {
    BaselineConfig::default()
        .iterations_per_epoch(100)
        .seed(seed)
}

/// Fig. 4 on label-noise data: over 10 seeds, SMUWT's cumulative
/// degradation of test accuracy is no larger than the baseline's.
#[test]
fn smuwt_degrades_no_more_than_the_baseline_under_label_noise() {
    let (mut d_smu, mut d_base, mut v_smu, mut v_base) = (0.0, 0.0, 0.0, 0.0);
    let mut seeds_not_worse = 0;
    for seed in 0..10 {
        let data = noisy(seed);
        let split = data.split(SplitFractions::default(), seed);
        let initial = PreferenceModel::new(3, 5, &[10], seed).unwrap();
        let s = smu(SmuMetric::WeightTendency, seed)
            .fit(&initial, &data, &split)
            .unwrap();
        let b = baseline(seed).fit(&initial, &data).unwrap();
        let ss = s.history.stability(Curve::Test).unwrap();
        let bs = b.history.stability(Curve::Test).unwrap();
        println!(
            "seed {seed}: SMUWT D {:.3} var {:.5} final {:.3} rollbacks {:2} | baseline D {:.3} var {:.5} final {:.3}",
            ss.degradation,
            ss.variance,
            s.history.last().unwrap().test.unwrap().accuracy,
            s.history.rollbacks(),
            bs.degradation,
            bs.variance,
            b.history.last().unwrap().test.unwrap().accuracy,
        );
        d_smu += ss.degradation;
        d_base += bs.degradation;
        v_smu += ss.variance;
        v_base += bs.variance;
        seeds_not_worse += usize::from(ss.degradation <= bs.degradation);
    }
    println!(
        "mean over 10 seeds: SMUWT D {:.4} var {:.6}; baseline D {:.4} var {:.6}; SMUWT not worse in {seeds_not_worse}/10 seeds",
        d_smu / 10.0,
        v_smu / 10.0,
        d_base / 10.0,
        v_base / 10.0
    );
    assert!(d_smu <= d_base, "SMUWT {d_smu} vs baseline {d_base}");
}

/// The validation step never lets SMUWT's validation accuracy drop, and
/// every rollback is recorded with its reason.
#[test]
fn smuwt_validation_accuracy_never_drops() {
    let data = noisy(3);
    let split = data.split(SplitFractions::default(), 3);
    let initial = PreferenceModel::new(3, 5, &[10], 3).unwrap();
    let out = smu(SmuMetric::WeightTendency, 3)
        .fit(&initial, &data, &split)
        .unwrap();
    let val = out.history.accuracy(Curve::Validation).unwrap();
    let mut prev = out.history.initial_validation.unwrap().accuracy;
    for (e, &a) in out.history.epochs.iter().zip(&val) {
        assert!(a >= prev, "stage {}: {a} < {prev}", e.epoch);
        let u = e.update.as_ref().unwrap();
        match u.rollback {
            Some(Rollback::AccuracyDrop { candidate, current }) => {
                assert!(candidate < current);
                assert_eq!(a, prev, "a rollback keeps M_c");
            }
            Some(Rollback::NoSafeSnapshot) => assert_eq!(u.candidate, None),
            _ => assert!(u.candidate.is_some()),
        }
        prev = a;
    }
    // a threshold so small that no snapshot is safe: M_c never changes
    // after the first stage (where the test does not run)
    let strict = smu(SmuMetric::WeightTendency, 3)
        .kl_threshold(1e-12)
        .fit(&initial, &data, &split)
        .unwrap();
    let first = strict.history.epochs[0].clone();
    for e in &strict.history.epochs[1..] {
        let u = e.update.as_ref().unwrap();
        assert_eq!(u.kl_breach, Some(0));
        assert_eq!(u.rollback, Some(Rollback::NoSafeSnapshot));
        assert_eq!(e.iterations, 10, "the stage stops at the breach");
        assert_eq!(e.test, first.test);
    }
    // with the test also in the first stage, the initial model is kept
    let from_start = smu(SmuMetric::WeightTendency, 3)
        .kl_threshold(1e-12)
        .kl_in_first_stage(true)
        .fit(&initial, &data, &split)
        .unwrap();
    assert_eq!(from_start.model, initial);
}

/// SMUPA takes the most accurate snapshot and SMUPE the one with the
/// lowest rank error; ε = 1 always explores, ε = 0 never.
#[test]
fn pool_selection_follows_the_metric_and_epsilon() {
    let data = noisy(5);
    let split = data.split(SplitFractions::default(), 5);
    let initial = PreferenceModel::new(3, 5, &[6], 5).unwrap();
    for metric in [SmuMetric::Accuracy, SmuMetric::RankError] {
        let out = smu(metric, 5)
            .stages(5)
            .epsilon(0.0)
            .fit(&initial, &data, &split)
            .unwrap();
        for e in &out.history.epochs {
            let u = e.update.as_ref().unwrap();
            assert_eq!(u.choice, Choice::Best);
            assert_eq!(u.pool.len(), 10);
            let c = &u.pool[u.candidate.unwrap()];
            for s in &u.pool {
                match metric {
                    SmuMetric::Accuracy => assert!(c.validation_accuracy >= s.validation_accuracy),
                    _ => assert!(c.validation_rms_error <= s.validation_rms_error),
                }
            }
            assert!(u.rollback.is_none(), "no validation step for {metric:?}");
            // the record's validation metrics are those of the chosen snapshot
            approx::assert_abs_diff_eq!(e.validation.unwrap().accuracy, c.validation_accuracy);
        }
        let out = smu(metric, 5)
            .stages(4)
            .epsilon(1.0)
            .fit(&initial, &data, &split)
            .unwrap();
        assert!(
            out.history
                .epochs
                .iter()
                .all(|e| e.update.as_ref().unwrap().choice == Choice::Explore)
        );
    }
}

/// The same seed gives bit-identical weights and histories; another seed
/// does not. The progress callback sees every stage.
#[test]
fn training_is_deterministic_and_reports_progress() {
    let data = noisy(7);
    let split = data.split(SplitFractions::default(), 7);
    let initial = PreferenceModel::new(3, 5, &[8, 4], 7).unwrap();
    for metric in SmuMetric::ALL {
        let cfg = smu(metric, 11).stages(4).epsilon(0.5);
        let mut seen = Vec::new();
        let a = cfg
            .fit_with_progress(&initial, &data, &split, |p| {
                seen.push((p.epoch, p.epochs, p.record.epoch))
            })
            .unwrap();
        let b = cfg.fit(&initial, &data, &split).unwrap();
        assert_eq!(seen, vec![(1, 4, 1), (2, 4, 2), (3, 4, 3), (4, 4, 4)]);
        let bits = |m: &PreferenceModel| {
            m.network()
                .parameters()
                .iter()
                .map(|p| p.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&a.model), bits(&b.model));
        assert_eq!(a.history, b.history);
        assert_eq!(a.history.method.name(), metric.name());
    }
    let a = baseline(1).epochs(3).fit(&initial, &data).unwrap();
    let b = baseline(1).epochs(3).fit(&initial, &data).unwrap();
    let c = baseline(2).epochs(3).fit(&initial, &data).unwrap();
    assert_eq!(a.model, b.model);
    assert_eq!(a.history, b.history);
    assert_ne!(a.model, c.model);
    let mut n = 0;
    baseline(1)
        .epochs(3)
        .fit_with_progress(&initial, &data, |_| n += 1)
        .unwrap();
    assert_eq!(n, 3);
}

/// Both readings of the KL reference and the optimiser reset run the
/// protocol and keep the network's shape; bad inputs are errors.
#[test]
fn settings_and_errors() {
    let data = noisy(9);
    let split = data.split(SplitFractions::default(), 9);
    let initial = PreferenceModel::new(3, 5, &[6], 9).unwrap();
    for reference in [
        prefgrasp_model::KlReference::CurrentModel,
        prefgrasp_model::KlReference::PreviousSnapshot,
    ] {
        for reset in [false, true] {
            let out = smu(SmuMetric::WeightTendency, 9)
                .stages(3)
                .kl_reference(reference)
                .reset_optimizer(reset)
                .fit(&initial, &data, &split)
                .unwrap();
            assert_eq!(
                out.model.network().architecture(),
                initial.network().architecture()
            );
            assert_eq!(out.history.epochs.len(), 3);
        }
    }
    let sgd = smu(SmuMetric::Accuracy, 9)
        .stages(2)
        .optimizer(Optimizer::sgd(0.05, 0.9))
        .loss(Loss::PlackettLuce);
    assert!(sgd.fit(&initial, &data, &split).is_ok());
    let no_val = Split {
        validation: vec![],
        ..split.clone()
    };
    assert!(matches!(
        smu(SmuMetric::Accuracy, 0).fit(&initial, &data, &no_val),
        Err(ModelError::EmptySet { .. })
    ));
    let wrong = PreferenceModel::new(3, 4, &[6], 9).unwrap();
    assert!(matches!(
        smu(SmuMetric::Accuracy, 0).fit(&wrong, &data, &split),
        Err(ModelError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        SmuConfig::default()
            .epsilon(-0.1)
            .fit(&initial, &data, &split),
        Err(ModelError::InvalidConfig {
            field: "epsilon",
            ..
        })
    ));
    assert!(baseline(0).epochs(0).fit(&initial, &data).is_err());
    let bad = Split {
        train: vec![10_000],
        ..split
    };
    assert!(matches!(
        smu(SmuMetric::Accuracy, 0).fit(&initial, &data, &bad),
        Err(ModelError::IndexOutOfRange { .. })
    ));
}
