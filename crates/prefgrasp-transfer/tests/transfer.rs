//! Transfer methods on hand-worked layers, shapes, and refining on a
//! generated source/target pair.

use approx::assert_abs_diff_eq;
use prefgrasp_model::synthetic::LinearUtilityProblem;
use prefgrasp_model::{Curve, PreferenceModel, SmuConfig};
use prefgrasp_transfer::{
    Direct, EnhanceVariant, EnhancedWeights, LayerSelection, NegativeWeights, PositiveWeights,
    RefineConfig, Transfer, TransferError, TransferMethod, TransferSettings, refine, transfer_onto,
};

fn model(seed: u64) -> PreferenceModel {
    PreferenceModel::new(3, 5, &[10, 6], seed).expect("model")
}

fn layer_values(m: &PreferenceModel, l: usize) -> (Vec<f64>, Vec<f64>) {
    let layer = m.network().layer(l).expect("layer");
    let w = layer.weights;
    let mut out = Vec::new();
    for r in 0..w.nrows() {
        for c in 0..w.ncols() {
            out.push(w[(r, c)]);
        }
    }
    (out, layer.bias.to_vec())
}

#[test]
fn every_method_preserves_the_shape() {
    let source = model(1);
    let methods: Vec<Box<dyn Transfer>> = vec![
        Box::new(Direct),
        Box::new(PositiveWeights::default()),
        Box::new(NegativeWeights::default()),
        Box::new(EnhancedWeights::new(0.2)),
        Box::new(EnhancedWeights::new(0.2).variant(EnhanceVariant::DistanceToMean)),
    ];
    for m in methods {
        let t = m.transfer(&source).expect("transfer");
        assert_eq!(
            t.network().architecture(),
            source.network().architecture(),
            "{}",
            m.name()
        );
        assert_eq!((t.strategies(), t.features()), (3, 5));
    }
}

#[test]
fn direct_transfer_is_exact() {
    let source = model(2);
    let t = Direct.transfer(&source).expect("transfer");
    assert_eq!(t.network().parameters(), source.network().parameters());
    let x: Vec<f64> = (0..15).map(|i| i as f64 * 0.1 - 0.7).collect();
    assert_eq!(
        t.outputs(&x).expect("outputs"),
        source.outputs(&x).expect("outputs")
    );
}

#[test]
fn rectifiers_keep_only_one_sign_of_weights() {
    let source = model(3);
    let pos = PositiveWeights::default().transfer(&source).expect("TrPW");
    let neg = NegativeWeights::default().transfer(&source).expect("TrNW");
    for l in 0..source.network().layer_count() {
        let (w0, b0) = layer_values(&source, l);
        let (wp, bp) = layer_values(&pos, l);
        let (wn, bn) = layer_values(&neg, l);
        assert!(wp.iter().all(|&v| v >= 0.0), "TrPW layer {l}");
        assert!(wn.iter().all(|&v| v <= 0.0), "TrNW layer {l}");
        // each weight survives in exactly one of the two, and they add back up
        for ((a, p), n) in w0.iter().zip(&wp).zip(&wn) {
            assert_eq!(p + n, *a);
        }
        assert!(
            w0.iter().any(|&v| v < 0.0) && w0.iter().any(|&v| v > 0.0),
            "a Glorot layer has both signs"
        );
        // biases are copied by default
        assert_eq!(bp, b0);
        assert_eq!(bn, b0);
    }
}

#[test]
fn trew_matches_a_hand_worked_layer() {
    // One hidden layer of 2 neurons on 3 x 1 inputs: layer 0 is 2 x 3.
    let mut m = PreferenceModel::new(3, 1, &[2], 0).expect("model");
    {
        let mut layer = m.network_mut().layer_mut(0).expect("layer 0");
        let values = [[1.0, 2.0, 3.0], [4.0, 5.0, 9.0]]; // mean 4
        for (r, row) in values.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                layer.weights[(r, c)] = *v;
            }
        }
        layer.bias.copy_from_slice(&[10.0, -10.0]);
    }
    let only0 = TransferSettings::default().layers(LayerSelection::Only(vec![0]));
    let printed = EnhancedWeights::new(0.5)
        .settings(only0.clone())
        .transfer(&m)
        .expect("TrEW");
    // (1 - 0.5) theta - 0.5 * 4
    let (w, b) = layer_values(&printed, 0);
    let expect = [-1.5, -1.0, -0.5, 0.0, 0.5, 2.5];
    for (a, e) in w.iter().zip(expect) {
        assert_abs_diff_eq!(*a, e, epsilon = 1e-15);
    }
    assert_eq!(b, vec![10.0, -10.0]);
    // the output layer was not selected: unchanged
    assert_eq!(layer_values(&printed, 1), layer_values(&m, 1));
    // theta + 0.5 (theta - 4)
    let variant = EnhancedWeights::new(0.5)
        .variant(EnhanceVariant::DistanceToMean)
        .settings(only0.biases(true))
        .transfer(&m)
        .expect("TrEW variant");
    let (w, b) = layer_values(&variant, 0);
    let expect = [-0.5, 1.0, 2.5, 4.0, 5.5, 11.5];
    for (a, e) in w.iter().zip(expect) {
        assert_abs_diff_eq!(*a, e, epsilon = 1e-15);
    }
    // biases [10, -10], mean 0: enhanced by 1.5
    assert_eq!(b, vec![15.0, -15.0]);
}

#[test]
fn hidden_selection_copies_the_output_layer() {
    let source = model(4);
    let t = PositiveWeights {
        settings: TransferSettings::default().layers(LayerSelection::Hidden),
    }
    .transfer(&source)
    .expect("transfer");
    let last = source.network().layer_count() - 1;
    assert_eq!(layer_values(&t, last), layer_values(&source, last));
    assert_ne!(layer_values(&t, 0), layer_values(&source, 0));
}

#[test]
fn bad_settings_and_shape_mismatches_are_errors() {
    let source = model(5);
    let err = PositiveWeights {
        settings: TransferSettings::default().layers(LayerSelection::Only(vec![7])),
    }
    .transfer(&source)
    .unwrap_err();
    assert!(
        matches!(
            err,
            TransferError::LayerOutOfRange {
                layer: 7,
                layers: 3
            }
        ),
        "{err}"
    );
    let err = EnhancedWeights::new(f64::NAN)
        .transfer(&source)
        .unwrap_err();
    assert!(
        matches!(err, TransferError::InvalidConfig { field: "alpha", .. }),
        "{err}"
    );
    // a target whose first hidden layer is 8 wide
    let target = PreferenceModel::new(3, 5, &[8, 6], 0).expect("target");
    let err = transfer_onto(&Direct, &source, &target).unwrap_err();
    assert!(
        matches!(
            err,
            TransferError::ShapeMismatch {
                layer: 0,
                source_shape: (10, 15),
                target_shape: (8, 15)
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("layer 0"));
    let shallow = PreferenceModel::new(3, 5, &[10], 0).expect("target");
    assert!(matches!(
        transfer_onto(&Direct, &source, &shallow),
        Err(TransferError::LayerCountMismatch { .. })
    ));
    let same = model(9);
    let t = transfer_onto(&TransferMethod::NegativeWeights, &source, &same).expect("same shape");
    assert_eq!(t.network().architecture(), same.network().architecture());
}

#[test]
fn target_split_shares_the_test_set_and_uses_the_fraction() {
    let cfg = RefineConfig::default();
    let s = cfg.target_split(1080).expect("split");
    assert_eq!(s.refine.test, s.full.test);
    assert_eq!(s.refine.test.len(), 162);
    assert_eq!(s.refine.train.len() + s.refine.validation.len(), 540);
    assert_eq!(s.full.len(), 1080);
    for i in &s.refine.test {
        assert!(!s.refine.train.contains(i) && !s.refine.validation.contains(i));
    }
    assert!(
        RefineConfig::default()
            .fraction(0.0)
            .target_split(100)
            .is_err()
    );
    assert!(
        RefineConfig::default()
            .fraction(0.5)
            .target_split(2)
            .is_err()
    );
}

/// Source utility and a shifted target utility (the 2-finger hand's
/// evaluators weigh the features differently).
const SOURCE_W: [f64; 5] = [1.0, -0.8, 0.6, -0.4, 0.3];
const SHIFT: [f64; 5] = [-0.3, 0.25, 0.2, -0.2, 0.1];

#[test]
fn refining_a_transferred_model_matches_scratch_with_half_the_data_in_fewer_epochs() {
    let target_w: Vec<f64> = SOURCE_W.iter().zip(SHIFT).map(|(a, b)| a + b).collect();
    let mut rows = Vec::new();
    for seed in 0..3u64 {
        let source_data = LinearUtilityProblem::default()
            .examples(1080)
            .noise(0.2)
            .weights(SOURCE_W.to_vec())
            .generate(100 + seed)
            .expect("source");
        let target_data = LinearUtilityProblem::default()
            .examples(1080)
            .noise(0.2)
            .weights(target_w.clone())
            .generate(200 + seed)
            .expect("target");
        // Short epochs (25 iterations) resolve how fast each model learns.
        let smu = SmuConfig::default()
            .seed(seed)
            .iterations_per_stage(25)
            .snapshot_every(5);
        let cfg = RefineConfig::default().seed(seed).smu(smu.stages(10));
        let split = cfg.target_split(target_data.len()).expect("split");

        // source model: the paper's protocol on the source hand
        let src_split = RefineConfig::default()
            .fraction(1.0)
            .seed(seed)
            .target_split(source_data.len())
            .expect("split")
            .full;
        let source = SmuConfig::default()
            .seed(seed)
            .fit(
                &PreferenceModel::new(3, 5, &[10], seed).expect("model"),
                &source_data,
                &src_split,
            )
            .expect("source training")
            .model;

        // from scratch on all of the target's (non-test) data
        let scratch = smu
            .stages(20)
            .fit(
                &PreferenceModel::new(3, 5, &[10], 50 + seed).expect("model"),
                &target_data,
                &split.full,
            )
            .expect("scratch");
        let scratch_curve = scratch.history.accuracy(Curve::Test).expect("test curve");
        let scratch_final = *scratch_curve.last().expect("epochs");

        // transferred (TrEW) and refined on half the data
        let refined = prefgrasp_transfer::transfer_and_refine(
            &EnhancedWeights::new(0.1),
            &source,
            &target_data,
            &cfg,
        )
        .expect("refine");
        let refined_best = refined
            .epochs
            .iter()
            .map(|m| m.accuracy)
            .fold(0.0, f64::max);
        let goal = scratch_final - 0.03;
        let refined_epochs = refined.epochs_to_reach(goal);
        let scratch_epochs = scratch_curve.iter().position(|&a| a >= goal).map(|i| i + 1);
        println!(
            "seed {seed}: scratch final {scratch_final:.3} (reaches {goal:.3} at epoch {scratch_epochs:?} of 20, {} training examples); \
             TrEW after transfer {:.3}, refined best {refined_best:.3} (reaches it at epoch {refined_epochs:?} of 10, {} training examples)",
            split.full.train.len(),
            refined.after_transfer.accuracy,
            split.refine.train.len(),
        );
        rows.push((scratch_final, refined_best, scratch_epochs, refined_epochs));
    }
    let mut totals = (0, 0);
    for (scratch_final, refined_best, scratch_epochs, refined_epochs) in rows {
        assert!(
            refined_best >= scratch_final - 0.03,
            "refined {refined_best} vs scratch {scratch_final}"
        );
        let (Some(r), Some(s)) = (refined_epochs, scratch_epochs) else {
            panic!(
                "both must reach the goal: refined {refined_epochs:?}, scratch {scratch_epochs:?}"
            );
        };
        assert!(r <= s, "refined took {r} epochs, scratch {s}");
        totals.0 += r;
        totals.1 += s;
    }
    assert!(
        totals.0 < totals.1,
        "over the seeds refining took {} epochs, scratch {}",
        totals.0,
        totals.1
    );
}

#[test]
fn refine_reports_accuracy_before_and_after_each_epoch() {
    let data = LinearUtilityProblem::default()
        .examples(300)
        .noise(0.2)
        .generate(9)
        .expect("data");
    let m = model(6);
    let r = refine(
        &m,
        &data,
        &RefineConfig::default().smu(SmuConfig::default().stages(3).iterations_per_stage(50)),
    )
    .expect("refine");
    assert_eq!(r.epochs.len(), 3);
    assert_eq!(r.accuracy_curve().len(), 4);
    assert_eq!(r.after_transfer.examples, r.split.refine.test.len());
    let again = refine(
        &m,
        &data,
        &RefineConfig::default().smu(SmuConfig::default().stages(3).iterations_per_stage(50)),
    )
    .expect("refine");
    assert_eq!(
        again.outcome.model.network().parameters(),
        r.outcome.model.network().parameters(),
        "deterministic"
    );
}

/// `refine_on` (what the study's command hold-out calls with its own
/// division, issue 29) is `refine` on the division `refine` draws: the
/// same model to the bit and the same metrics; on another division it
/// trains and tests on that one.
#[test]
fn refine_on_the_drawn_split_is_refine() {
    let data = LinearUtilityProblem::default()
        .examples(200)
        .noise(0.2)
        .generate(4)
        .expect("data");
    let m = model(2);
    let cfg = RefineConfig::default().smu(SmuConfig::default().stages(2).iterations_per_stage(40));
    let r = refine(&m, &data, &cfg).expect("refine");
    let split = cfg.target_split(data.len()).expect("split");
    let on = prefgrasp_transfer::refine_on(&m, &data, split, &cfg).expect("refine_on");
    assert_eq!(
        on.outcome.model.network().parameters(),
        r.outcome.model.network().parameters()
    );
    assert_eq!(on.after_transfer, r.after_transfer);
    assert_eq!(on.epochs, r.epochs);
    assert_eq!(on.split, r.split);
    let other = cfg
        .clone()
        .seed(11)
        .target_split(data.len())
        .expect("split");
    assert_ne!(other, r.split);
    let on = prefgrasp_transfer::refine_on(&m, &data, other.clone(), &cfg).expect("refine_on");
    assert_eq!(on.split, other);
    assert_eq!(on.after_transfer.examples, other.refine.test.len());
    assert_ne!(
        on.outcome.model.network().parameters(),
        r.outcome.model.network().parameters()
    );
}
