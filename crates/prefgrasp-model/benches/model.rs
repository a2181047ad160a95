//! Hot paths of the preference model: one training iteration on the
//! paper's data size, inference on one command, and the whole protocol.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use prefgrasp_model::prelude::*;
use prefgrasp_model::synthetic::LinearUtilityProblem;
use prefgrasp_model::{Loss, Trainer};
use std::hint::black_box;

fn data(n: usize) -> RankingDataset {
    LinearUtilityProblem::default()
        .examples(n)
        .noise(0.3)
        .random_rank(0.1)
        .generate(1)
        .expect("generated data")
}

/// One iteration (forward, loss, backpropagation, Adam step) on 756
/// examples of 3 x 5 features, both losses; and a sweep of batch sizes.
fn iteration(c: &mut Criterion) {
    let mut g = c.benchmark_group("iteration");
    for loss in [Loss::SquaredError, Loss::PlackettLuce] {
        let d = data(756);
        let m = PreferenceModel::new(3, 5, &[10], 1).expect("model");
        let mut t = Trainer::new(m, &d, TrainConfig::default().loss(loss)).expect("trainer");
        g.bench_function(BenchmarkId::new(format!("{loss:?}"), 756), |b| {
            b.iter(|| black_box(t.step().expect("step")))
        });
    }
    for n in [100, 529, 2000] {
        let d = data(n);
        let m = PreferenceModel::new(3, 5, &[10], 1).expect("model");
        let mut t = Trainer::new(m, &d, TrainConfig::default()).expect("trainer");
        g.bench_function(BenchmarkId::new("SquaredError", n), |b| {
            b.iter(|| black_box(t.step().expect("step")))
        });
    }
    g.finish();
}

/// Inference on one command: outputs and predicted rank.
fn inference(c: &mut Criterion) {
    let m = PreferenceModel::new(3, 5, &[10], 1).expect("model");
    let x: Vec<f64> = (0..15).map(|i| (i as f64 * 0.7).sin()).collect();
    c.bench_function("inference/rank_one_command", |b| {
        b.iter(|| black_box(m.rank(black_box(&x)).expect("rank")))
    });
}

/// The paper's protocol for one task: 20 stages x 200 iterations, a
/// snapshot every 10, on 756 examples split 70 / 15 / 15; and the baseline.
fn protocol(c: &mut Criterion) {
    let d = data(756);
    let split = d.split(SplitFractions::default(), 1);
    let initial = PreferenceModel::new(3, 5, &[10], 1).expect("model");
    let mut g = c.benchmark_group("protocol_20x200");
    g.sample_size(10);
    for metric in SmuMetric::ALL {
        let cfg = SmuConfig::default().metric(metric).seed(1);
        g.bench_function(metric.name(), |b| {
            b.iter(|| black_box(cfg.fit(&initial, &d, &split).expect("smu")))
        });
    }
    let cfg = BaselineConfig::default().seed(1);
    g.bench_function("Baseline", |b| {
        b.iter(|| black_box(cfg.fit(&initial, &d).expect("baseline")))
    });
    g.finish();
}

criterion_group!(benches, iteration, inference, protocol);
criterion_main!(benches);
