//! One full-batch training iteration (forward, squared-error loss,
//! backpropagation, Adam) at the network sizes the method uses, and the
//! whole SMU protocol of one task (issue 17).
//!
//! `cargo bench -p prefgrasp-model --bench training`

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use prefgrasp_model::prelude::*;
use prefgrasp_model::synthetic::LinearUtilityProblem;
use prefgrasp_model::{IterationKernel, Loss, Trainer};
use std::hint::black_box;

/// `(examples, strategies K, features per strategy M, hidden widths)`:
/// inputs are `K * M`, outputs `K`.
const SHAPES: &[(usize, usize, usize, &[usize])] = &[
    (756, 3, 5, &[10]),
    (756, 3, 5, &[20]),
    (2000, 3, 5, &[20]),
    (100, 3, 5, &[10]),
    (5000, 8, 5, &[64]),
    (756, 3, 5, &[10, 10]),
];

fn data(n: usize, k: usize) -> RankingDataset {
    LinearUtilityProblem::default()
        .examples(n)
        .strategies(k)
        .noise(0.3)
        .random_rank(0.1)
        .generate(1)
        .expect("generated data")
}

/// Multiply-add FLOPs of one iteration: for every weight layer
/// `(in, out)`, `2 n in out` forward, `2 n in out` for its weight gradient,
/// and `2 n in out` for the delta of the layer below (not for the first
/// layer). Sigmoids, biases, the loss and Adam are not counted.
fn flops(n: usize, widths: &[usize]) -> u64 {
    widths
        .windows(2)
        .enumerate()
        .map(|(l, w)| {
            let mm = 2 * n * w[0] * w[1];
            (if l == 0 { 2 * mm } else { 3 * mm }) as u64
        })
        .sum()
}

fn iteration(c: &mut Criterion) {
    let mut g = c.benchmark_group("iteration");
    for &(n, k, m, hidden) in SHAPES {
        let d = data(n, k);
        let mut widths = vec![k * m];
        widths.extend_from_slice(hidden);
        widths.push(k);
        let name = widths
            .iter()
            .map(|w| w.to_string())
            .collect::<Vec<_>>()
            .join("-");
        g.throughput(Throughput::Elements(flops(n, &widths)));
        for kernel in [IterationKernel::Blocked, IterationKernel::Faer] {
            let model = PreferenceModel::new(k, m, hidden, 1).expect("model");
            let mut t = Trainer::new(model, &d, TrainConfig::default().loss(Loss::SquaredError))
                .expect("trainer")
                .with_kernel(kernel);
            g.bench_function(BenchmarkId::new(format!("{kernel:?}/{name}"), n), |b| {
                b.iter(|| black_box(t.step().expect("step")))
            });
        }
    }
    g.finish();
}

/// The paper's protocol for one task: 20 stages x 200 iterations, a
/// snapshot every 10, on 756 examples (3 x 5) split 70 / 15 / 15, 15-10-3.
fn protocol(c: &mut Criterion) {
    let d = data(756, 3);
    let split = d.split(SplitFractions::default(), 1);
    let initial = PreferenceModel::new(3, 5, &[10], 1).expect("model");
    let mut g = c.benchmark_group("smu_protocol_20x200");
    g.sample_size(10);
    for metric in SmuMetric::ALL {
        let cfg = SmuConfig::default().metric(metric).seed(1);
        g.bench_function(metric.name(), |b| {
            b.iter(|| black_box(cfg.fit(&initial, &d, &split).expect("smu")))
        });
    }
    g.finish();
}

criterion_group!(benches, iteration, protocol);
criterion_main!(benches);
