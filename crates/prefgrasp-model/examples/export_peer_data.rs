//! Writes a training set for the peer benchmark (`benches/peers/peer_bench.py`) and times our full-batch training on it.
//!
//! `cargo run --release -p prefgrasp-model --example export_peer_data -- [dir] [iterations] [examples] [hidden...]`
//! (defaults: `target/peer_data`, 4000, 756, 10 20). Writes `dir/x.csv`
//! (one example per line, 3 x 5 features), `dir/y.csv` (the three ranks,
//! the squared-error targets) and prints one JSON line per hidden width:
//! microseconds per iteration (forward, squared-error loss, backward, Adam
//! with learning rate 0.01) over the whole budget, and the final loss.

use std::fmt::Write as _;
use std::time::Instant;

use prefgrasp_model::prelude::*;
use prefgrasp_model::synthetic::LinearUtilityProblem;
use prefgrasp_model::{Loss, Trainer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args.next().unwrap_or_else(|| "target/peer_data".into());
    let iterations: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(4000);
    let examples: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(756);
    let mut hidden: Vec<usize> = args.map(|s| s.parse()).collect::<Result<_, _>>()?;
    if hidden.is_empty() {
        hidden = vec![10, 20];
    }
    let data = LinearUtilityProblem::default()
        .examples(examples)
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
        let mut t = Trainer::new(model, &data, config)?;
        t.run(20)?; // warm up
        let start = Instant::now();
        let loss = t.run(iterations)?;
        let us = start.elapsed().as_secs_f64() * 1e6 / iterations as f64;
        println!(
            "{{\"hidden\": {h}, \"examples\": {examples}, \"iterations\": {iterations}, \
             \"kernel\": \"{:?}\", \"us_per_iteration\": {us:.2}, \"final_loss\": {loss:.6}}}",
            t.kernel()
        );
    }
    Ok(())
}
