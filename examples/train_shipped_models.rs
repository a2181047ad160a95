//! Trains the preference models shipped in `models/` for the built-in robot hands, on the SIMULATED study.
//!
//! `cargo run --release --example train_shipped_models` regenerates
//! `models/three_finger.json` and `models/two_finger.json` (or writes them to
//! the folder given as the first argument). Each model is a preference
//! network trained by SMUWT on all tasks of that hand's simulated trials,
//! with a feature normaliser fitted on its training split and a confidence
//! calibrated on its validation split.

use std::error::Error;
use std::path::PathBuf;

use prefgrasp::AssistantModel;
use prefgrasp::assistant::{ASSISTANT_MODEL_VERSION, Calibration};
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::model::{Normaliser, PreferenceModel, SmuConfig, SmuMetric, SplitFractions};
use prefgrasp::study::simulate::SimulationConfig;

/// The seed of the shipped models' split and initialisation.
const SEED: u64 = 1;

fn main() -> Result<(), Box<dyn Error>> {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("models"));
    std::fs::create_dir_all(&out)?;
    let config = SimulationConfig::default();
    println!("simulating the study ({})", config.describe());
    let sim = config.simulate()?;
    let trials = &sim.trials;
    for which in BuiltinHand::ROBOTS {
        let hand = which.load()?;
        let data = trials.to_dataset(|t| t.hand == which.id())?;
        let split = data.split(SplitFractions::new(0.7, 0.15, 0.15)?, SEED);
        let train = data.subset(&split.train)?;
        let normaliser = Normaliser::fit(&train)?;
        let initial = PreferenceModel::new(data.strategies(), data.features(), &[10], SEED)?
            .with_normaliser(Some(normaliser))?;
        let outcome = SmuConfig::default()
            .metric(SmuMetric::WeightTendency)
            .seed(SEED)
            .fit(&initial, &data, &split)?;
        let validation = data.subset(&split.validation)?;
        let calibration = Calibration::fit(&outcome.model, &validation)?;
        let test = outcome.model.evaluate(&data.subset(&split.test)?)?;
        let model = AssistantModel {
            format_version: ASSISTANT_MODEL_VERSION,
            hand: hand.name().to_owned(),
            strategies: trials.strategies.clone(),
            features: trials.features.clone(),
            model: outcome.model,
            calibration,
            provenance: format!(
                "SMUWT (20 stages x 200 iterations) on {} SIMULATED trials of all tasks, split seed {SEED}; {}; \
                 held-out test: exact-order accuracy {:.3}, least-preferred accuracy {:.3}. \
                 Regenerate: cargo run --release --example train_shipped_models",
                split.train.len(),
                config.describe(),
                test.accuracy,
                test.least_preferred_accuracy
            ),
        };
        let path = out.join(format!("{}.json", which.id()));
        std::fs::write(&path, model.to_json()?)?;
        println!(
            "{}: {} trials, test accuracy {:.3} (least preferred {:.3}), confidence map a = {:.2}, b = {:.2} -> {}",
            which.id(),
            data.len(),
            test.accuracy,
            test.least_preferred_accuracy,
            calibration.a,
            calibration.b,
            path.display()
        );
    }
    Ok(())
}
