//! Writes a training set for the peer benchmark (`benches/peers/peer_bench.py`) and times our full-batch training on it.
//!
//! `cargo run --release -p prefgrasp-model --example export_peer_data -- [dir] [iterations] [examples] [hidden...]`
//! (defaults: `target/peer_data`, 4000, 756, 10 20). Writes `dir/x.csv`
//! (one example per line, 3 x 5 features), `dir/y.csv` (the ranks, the
//! squared-error targets) and prints one JSON line per hidden width:
//! microseconds per iteration (forward, squared-error loss, backward, Adam
//! with learning rate 0.01) over the whole budget (wall and, on Linux, CPU
//! time of the thread), and the final loss.
//! `KERNEL=blocked` or `KERNEL=faer` forces an [`IterationKernel`]
//! (default: `Auto`); `STRATEGIES=8` trains on 8 strategies x 5 features
//! (40 inputs, 8 outputs) instead of 3.

use std::fmt::Write as _;
use std::time::Instant;

use prefgrasp_model::prelude::*;
use prefgrasp_model::synthetic::LinearUtilityProblem;
use prefgrasp_model::{IterationKernel, Loss, Trainer};

/// CPU time of this thread in nanoseconds (Linux: `/proc/thread-self/schedstat`),
/// which other processes' load distorts less than wall time.
fn cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args.next().unwrap_or_else(|| "target/peer_data".into());
    let iterations: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(4000);
    let examples: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(756);
    let mut hidden: Vec<usize> = args.map(|s| s.parse()).collect::<Result<_, _>>()?;
    if hidden.is_empty() {
        hidden = vec![10, 20];
    }
    let strategies: usize = std::env::var("STRATEGIES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let data = LinearUtilityProblem::default()
        .examples(examples)
        .strategies(strategies)
        .noise(0.3)
        .random_rank(0.1)
        .generate(1)?;
    std::fs::create_dir_all(&dir)?;
    let (d, k) = (data.input_len(), data.strategies());
    let mut x = String::new();
    for row in data.feature_rows().chunks_exact(d) {
        let line: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
        writeln!(x, "{}", line.join(","))?;
    }
    let mut y = String::new();
    for row in data.rank_rows().chunks_exact(k) {
        let line: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        writeln!(y, "{}", line.join(","))?;
    }
    std::fs::write(format!("{dir}/x.csv"), x)?;
    std::fs::write(format!("{dir}/y.csv"), y)?;
    for h in hidden {
        let model = PreferenceModel::new(k, d / k, &[h], 1)?;
        let config = TrainConfig::default()
            .loss(Loss::SquaredError)
            .optimizer(Optimizer::adam(0.01));
        let kernel = match std::env::var("KERNEL").as_deref() {
            Ok("blocked") => IterationKernel::Blocked,
            Ok("faer") => IterationKernel::Faer,
            _ => IterationKernel::Auto,
        };
        let mut t = Trainer::new(model, &data, config)?.with_kernel(kernel);
        t.run(20)?; // warm up
        let (start, cpu0) = (Instant::now(), cpu_ns());
        let loss = t.run(iterations)?;
        let us = start.elapsed().as_secs_f64() * 1e6 / iterations as f64;
        let cpu = match (cpu0, cpu_ns()) {
            (Some(a), Some(b)) => format!("{:.2}", (b - a) as f64 / 1e3 / iterations as f64),
            _ => "null".into(),
        };
        println!(
            "{{\"hidden\": {h}, \"examples\": {examples}, \"iterations\": {iterations}, \
             \"kernel\": \"{:?}\", \"us_per_iteration\": {us:.2}, \
             \"cpu_us_per_iteration\": {cpu}, \"final_loss\": {loss:.6}}}",
            t.kernel()
        );
    }
    Ok(())
}
