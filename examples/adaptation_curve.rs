//! Per-operator adaptation measured: held-out accuracy of the shipped 3-finger model adapted with 0-20 of a simulated evaluator's rankings.
//!
//! ```text
//! cargo run --release --example adaptation_curve -- [--seeds N] [--first-seed S] [--evaluators E] [--spread X]
//!     [--prior SD] [--context-prior SD] [--noise SD] [--out DIR] [--quick] [--selected]
//! ```
//!
//! Runs `prefgrasp::study::adaptation::adaptation_curve` with the shipped
//! 3-finger model as the population model: for each of `N` seeds (default
//! 5) a study of `E` (default 20) SIMULATED individual evaluators whose
//! personal weights and attitudes deviate `X` times (default 4) as much
//! from the population as the study's, on 54 commands of their own; 24 of
//! each evaluator's commands form the pool they may be asked about, 30 are
//! held out. Prints the table (mean ± std over every evaluator and seed,
//! and the std of the per-seed means) and writes `DIR/adaptation.svg` and
//! `DIR/adaptation.json` (default `docs/results`). `--quick`: 2 seeds, 8
//! evaluators, 6 commands per task (a smoke run, not a measurement).
//! `--first-seed S` runs seeds `S..S+N` (the adapter's defaults were tuned
//! on seeds 101-102, not on the reported 1-5); `--prior`, `--context-prior`
//! and `--noise` set the adapter's `AdaptConfig`. `--selected`: the
//! population model is trained here, chosen by inner folds of whole
//! commands (`prefgrasp::assistant::train_simulated_selected`, issue 34),
//! instead of the shipped one (the `from_scratch` row then takes the
//! selected model's architecture: none hidden for the linear utility).

#[path = "common/args.rs"]
mod cli;

use std::error::Error;
use std::path::PathBuf;

use prefgrasp::assistant::{shipped_model, train_simulated_selected};
use prefgrasp::features::FeatureGrasp;
use prefgrasp::kinematics::builtin;
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::model::SelectConfig;
use prefgrasp::study::adaptation::{AdaptationSettings, adaptation_curve};
use prefgrasp::study::plot::write_adaptation_plot;

const USAGE: &str = "usage: adaptation_curve [--seeds N] [--first-seed S] [--evaluators E] [--spread X] \
     [--prior SD] [--context-prior SD] [--noise SD] [--out DIR] [--quick] [--selected]";

fn main() -> Result<(), Box<dyn Error>> {
    let mut settings = AdaptationSettings::default();
    let mut out = PathBuf::from("docs/results");
    let mut first_seed = 1;
    let mut selected = false;
    let mut cl = cli::CommandLine::new(USAGE);
    while let Some(a) = cl.next_flag() {
        match a.as_str() {
            "--seeds" => {
                let n: u64 = cl.value("--seeds")?.parse()?;
                settings.seeds = (first_seed..first_seed + n).collect();
            }
            "--first-seed" => {
                first_seed = cl.value("--first-seed")?.parse()?;
                let n = settings.seeds.len() as u64;
                settings.seeds = (first_seed..first_seed + n).collect();
            }
            "--prior" => settings.adapt.prior_sd = cl.value("--prior")?.parse()?,
            "--context-prior" => {
                settings.adapt.context_prior_sd = cl.value("--context-prior")?.parse()?;
            }
            "--noise" => settings.adapt.noise_sd = cl.value("--noise")?.parse()?,
            "--evaluators" => settings.evaluators = cl.value("--evaluators")?.parse()?,
            "--spread" => settings.spread_scale = cl.value("--spread")?.parse()?,
            "--out" => out = PathBuf::from(cl.value("--out")?),
            "--selected" => selected = true,
            "--quick" => {
                settings.seeds = vec![1, 2];
                settings.evaluators = 8;
                settings.commands_per_task = 6;
                settings.pool = 10;
                settings.budgets = vec![0, 3, 5, 10];
            }
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(());
            }
            other => return Err(cl.unknown("argument", other).into()),
        }
    }
    let population = if selected {
        let (model, test, selection) = train_simulated_selected(
            BuiltinHand::ThreeFinger,
            FeatureGrasp::Executed,
            &SelectConfig::default(),
        )?;
        println!(
            "population model: selected {} ({}); exact-order accuracy {:.3} on held-out commands\n",
            selection.family().describe(),
            selection.reason(),
            test.accuracy
        );
        model
    } else {
        shipped_model(builtin::three_finger()?.name())?
    };
    let start = std::time::Instant::now();
    let curve = adaptation_curve(&population.model, &settings, |seed| {
        eprintln!("seed {seed} ...");
    })?;
    println!(
        "Held-out exact-order accuracy (eq. 1) after n of the evaluator's rankings; SIMULATED individual evaluators \
         (spread x{}), {} evaluators x {} seeds, pool {}, {} held-out commands each; mean ± std over the {} runs [std of the seed means]\n",
        settings.spread_scale,
        settings.evaluators,
        settings.seeds.len(),
        settings.pool,
        curve.held_out,
        settings.evaluators * settings.seeds.len()
    );
    let mut header = String::from("| method |");
    let mut rule = String::from("|---|");
    for n in &settings.budgets {
        header.push_str(&format!(" n = {n} |"));
        rule.push_str("---|");
    }
    println!("{header}\n{rule}");
    for method in curve.methods() {
        let mut row = format!("| {method} |");
        for &n in &settings.budgets {
            if let Some(p) = curve.point(&method, n) {
                row.push_str(&format!(
                    " {:.3} ± {:.3} [{:.3}] |",
                    p.accuracy, p.accuracy_std, p.seed_std
                ));
            }
        }
        println!("{row}");
    }
    println!("\ntop-1 accuracy (mean):\n\n{header}\n{rule}");
    for method in curve.methods() {
        let mut row = format!("| {method} |");
        for &n in &settings.budgets {
            if let Some(p) = curve.point(&method, n) {
                row.push_str(&format!(" {:.3} |", p.top1));
            }
        }
        println!("{row}");
    }
    std::fs::create_dir_all(&out)?;
    let svg = out.join("adaptation.svg");
    write_adaptation_plot(&curve, &svg)?;
    let json = out.join("adaptation.json");
    std::fs::write(&json, serde_json::to_string_pretty(&curve)?)?;
    println!(
        "\nwrote {} and {} ({:.1} s)",
        svg.display(),
        json.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
