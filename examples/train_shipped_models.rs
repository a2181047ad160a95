//! Trains the preference models shipped in `models/` for the built-in robot hands, on the SIMULATED study.
//!
//! `cargo run --release --example train_shipped_models [-- DIR] [--paper]`
//! regenerates `models/three_finger.json` and `models/two_finger.json` (or
//! writes them to the folder `DIR`). Each model is trained on all tasks of
//! that hand's simulated trials (features on the executed grasps), its
//! family and regularisation chosen by inner folds of whole commands
//! ([`prefgrasp::model::select()`] with its default candidates, issue 34),
//! the split 70/15/15 by whole commands; the normaliser is fitted on the
//! training commands and the confidence calibrated on the validation
//! commands ([`prefgrasp::assistant::train_simulated_selected`]). Prints
//! what was chosen and why. `--paper`: the paper's protocol instead (SMUWT
//! on a random 70/15/15 split of trials,
//! [`prefgrasp::assistant::train_simulated`]).

use std::error::Error;
use std::path::PathBuf;

use prefgrasp::assistant::{train_simulated, train_simulated_selected};
use prefgrasp::features::FeatureGrasp;
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::model::SelectConfig;
use prefgrasp::study::simulate::SimulationConfig;

fn main() -> Result<(), Box<dyn Error>> {
    let mut out = PathBuf::from("models");
    let mut paper = false;
    for a in std::env::args().skip(1) {
        match a.as_str() {
            "--paper" => paper = true,
            "-h" | "--help" => {
                println!("usage: train_shipped_models [DIR] [--paper]");
                return Ok(());
            }
            other if other.starts_with("--") => {
                return Err(format!(
                    "unknown argument `{other}`\nusage: train_shipped_models [DIR] [--paper]"
                )
                .into());
            }
            dir => out = PathBuf::from(dir),
        }
    }
    std::fs::create_dir_all(&out)?;
    println!(
        "simulating the study ({})",
        SimulationConfig::default().describe()
    );
    for which in BuiltinHand::ROBOTS {
        let (model, test) = if paper {
            train_simulated(which, FeatureGrasp::Executed)?
        } else {
            let (model, test, selection) =
                train_simulated_selected(which, FeatureGrasp::Executed, &SelectConfig::default())?;
            println!(
                "{}: selected {} ({})",
                which.id(),
                selection.family().describe(),
                selection.reason()
            );
            (model, test)
        };
        let path = out.join(format!("{}.json", which.id()));
        std::fs::write(&path, model.to_json()?)?;
        println!(
            "{}: held-out exact-order accuracy {:.3} (least preferred {:.3}), confidence map a = {:.2}, b = {:.2} -> {}",
            which.id(),
            test.accuracy,
            test.least_preferred_accuracy,
            model.calibration.a,
            model.calibration.b,
            path.display()
        );
    }
    Ok(())
}
