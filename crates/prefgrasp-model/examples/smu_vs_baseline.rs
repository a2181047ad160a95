//! Trains SMUPA, SMUPE, SMUWT and the baseline on a generated noisy ranking problem and prints the Fig. 4 stability figures of each.
//!
//! `cargo run --release -p prefgrasp-model --example smu_vs_baseline -- [seeds] [gumbel noise] [random-rank share]`;
//! set `CURVE=1` to print the per-stage curves, `KL=1` for SMUWT's KL values.

use std::time::Instant;

use prefgrasp_model::prelude::*;
use prefgrasp_model::synthetic::LinearUtilityProblem;

fn main() -> Result<(), ModelError> {
    let seeds: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let noise: f64 = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.5);
    let random_rank: f64 = std::env::args()
        .nth(3)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.1);
    println!(
        "{:<9} {:>5} {:>9} {:>9} {:>9} {:>9} {:>6} {:>8}",
        "method", "seed", "final", "best", "var", "D", "rollb", "time"
    );
    for seed in 0..seeds {
        let problem = LinearUtilityProblem::default()
            .noise(noise)
            .random_rank(random_rank);
        let data = problem.generate(seed)?;
        let split = data.split(SplitFractions::default(), seed);
        let initial = PreferenceModel::new(3, 5, &[10], seed)?;
        let mut runs = Vec::new();
        let t = Instant::now();
        let base = BaselineConfig::default().seed(seed).fit(&initial, &data)?;
        runs.push((base, t.elapsed()));
        for metric in SmuMetric::ALL {
            let t = Instant::now();
            let out = SmuConfig::default()
                .metric(metric)
                .seed(seed)
                .fit(&initial, &data, &split)?;
            runs.push((out, t.elapsed()));
        }
        for (out, el) in &runs {
            let h = &out.history;
            let acc = h.accuracy(Curve::Test).unwrap_or_default();
            let s = h.stability(Curve::Test).unwrap_or(Stability {
                variance: 0.0,
                degradation: 0.0,
            });
            let best = acc.iter().cloned().fold(0.0, f64::max);
            println!(
                "{:<9} {:>5} {:>9.3} {:>9.3} {:>9.5} {:>9.3} {:>6} {:>7.0}ms",
                h.method.name(),
                seed,
                acc.last().unwrap_or(&0.0),
                best,
                s.variance,
                s.degradation,
                h.rollbacks(),
                el.as_secs_f64() * 1e3
            );
            if std::env::var("CURVE").is_ok() {
                let tr = h.accuracy(Curve::Train).unwrap_or_default();
                let va = h.accuracy(Curve::Validation).unwrap_or_default();
                let f = |v: &[f64]| {
                    v.iter()
                        .map(|a| format!("{a:.2}"))
                        .collect::<Vec<_>>()
                        .join(" ")
                };
                println!(
                    "   train {}\n   val   {}\n   test  {}",
                    f(&tr),
                    f(&va),
                    f(&acc)
                );
            }
            if std::env::var("KL").is_ok() {
                for e in &h.epochs {
                    if let Some(u) = &e.update {
                        let kls: Vec<String> = u
                            .pool
                            .iter()
                            .filter_map(|p| p.kl)
                            .map(|k| format!("{k:.4}"))
                            .collect();
                        println!(
                            "   stage {} val {:.3} kl [{}] breach {:?} rb {:?}",
                            e.epoch,
                            e.validation.map(|m| m.accuracy).unwrap_or(0.0),
                            kls.join(" "),
                            u.kl_breach,
                            u.rollback
                        );
                    }
                }
            }
        }
    }
    Ok(())
}
