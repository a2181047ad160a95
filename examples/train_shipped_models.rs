//! Trains the preference models shipped in `models/` for the built-in robot hands, on the SIMULATED study.
//!
//! `cargo run --release --example train_shipped_models` regenerates
//! `models/three_finger.json` and `models/two_finger.json` (or writes them to
//! the folder given as the first argument). Each model is a preference
//! network trained by SMUWT on all tasks of that hand's simulated trials
//! (features on the executed grasps), with a feature normaliser fitted on
//! its training split and a confidence calibrated on its validation split
//! ([`prefgrasp::assistant::train_simulated`]).

use std::error::Error;
use std::path::PathBuf;

use prefgrasp::assistant::train_simulated;
use prefgrasp::features::FeatureGrasp;
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::study::simulate::SimulationConfig;

fn main() -> Result<(), Box<dyn Error>> {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("models"));
    std::fs::create_dir_all(&out)?;
    println!(
        "simulating the study ({})",
        SimulationConfig::default().describe()
    );
    for which in BuiltinHand::ROBOTS {
        let (model, test) = train_simulated(which, FeatureGrasp::Executed)?;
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
