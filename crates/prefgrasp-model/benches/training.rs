//! One full-batch training iteration (forward, squared-error loss,
//! backpropagation, Adam) at the network sizes the method uses, and the
//! whole SMU protocol of one task (issue 17).
//!
//! `cargo bench -p prefgrasp-model --bench training`
//!
//! Times are the benchmark thread's CPU time where Linux reports it
//! (`/proc/thread-self/schedstat`): the project machine's two cores are
//! shared by several builds, and wall time then measures the scheduler.
//! `BENCH_CLOCK=wall` measures wall time instead. That clock advances in
//! scheduler ticks (a few ms), so the iteration benches take equal, long
//! samples: run them with `--measurement-time 8` or more. Throughput is in FLOP
//! ("elem/s" = FLOP/s; see [`flops`]).

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{
    BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main,
};
use prefgrasp_model::prelude::*;
use prefgrasp_model::synthetic::LinearUtilityProblem;
use prefgrasp_model::{IterationKernel, Loss, Trainer};
use std::hint::black_box;
use std::time::Instant;

/// Thread CPU time (or wall time, see the module docs), in nanoseconds.
struct CpuTime {
    wall: bool,
}

impl CpuTime {
    fn new() -> Self {
        let wall =
            std::env::var("BENCH_CLOCK").as_deref() == Ok("wall") || Self::cpu_ns().is_none();
        Self { wall }
    }

    fn cpu_ns() -> Option<u64> {
        let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
        s.split_whitespace().next()?.parse().ok()
    }

    fn now(&self) -> (Instant, u64) {
        let cpu = if self.wall { None } else { Self::cpu_ns() };
        (Instant::now(), cpu.unwrap_or(0))
    }
}

static WALL: WallTime = WallTime;

impl Measurement for CpuTime {
    type Intermediate = (Instant, u64);
    type Value = u64;

    fn start(&self) -> Self::Intermediate {
        self.now()
    }
    fn end(&self, (t0, c0): Self::Intermediate) -> u64 {
        let (t1, c1) = self.now();
        if self.wall {
            t1.duration_since(t0).as_nanos() as u64
        } else {
            c1.saturating_sub(c0)
        }
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        WALL.formatter()
    }
}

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

/// Iterations between restarts from the initial parameters.
const RESTART: usize = 1000;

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

fn iteration(c: &mut Criterion<CpuTime>) {
    let mut g = c.benchmark_group("iteration");
    // Equal samples: the CPU clock advances in scheduler ticks, so no sample
    // may be short (give `--measurement-time` of several seconds).
    g.sampling_mode(SamplingMode::Flat);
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
            // Restart from the initial parameters every RESTART iterations,
            // as the protocol does (200 per stage, 4000 per run): hundreds of
            // thousands of uninterrupted iterations drive the network into
            // saturation, where subnormal numbers slow every kernel down.
            let p0 = t.model().network().parameters().to_vec();
            let mut count = 0usize;
            g.bench_function(BenchmarkId::new(format!("{kernel:?}/{name}"), n), |b| {
                b.iter(|| {
                    count += 1;
                    if count.is_multiple_of(RESTART) {
                        t.set_parameters(&p0).expect("parameters");
                        t.reset_optimizer();
                    }
                    black_box(t.step().expect("step"))
                })
            });
        }
    }
    g.finish();
}

/// The paper's protocol for one task: 20 stages x 200 iterations, a
/// snapshot every 10, on 756 examples (3 x 5) split 70 / 15 / 15, 15-10-3.
fn protocol(c: &mut Criterion<CpuTime>) {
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

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(CpuTime::new());
    targets = iteration, protocol
}
criterion_main!(benches);
