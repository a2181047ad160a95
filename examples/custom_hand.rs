//! Bring your own robot hand: load it from URDF + description, transfer the shipped 3-finger model to it, refine on simulated trials.
//!
//! `cargo run --release --example custom_hand [HAND.urdf HAND.toml]` — by
//! default the 4-finger hand in `examples/hands/` (written for this
//! example). A real hand's `package://` meshes are found through
//! `PREFGRASP_PACKAGE_PATH` (`:`-separated directories), e.g. the Robotiq
//! 3F of `../shared/hands`:
//! `PREFGRASP_PACKAGE_PATH=../shared/hands/robotiq/packages cargo run --release
//! --example custom_hand -- ../shared/hands/robotiq/robotiq_3f_articulated.urdf
//! examples/hands/robotiq_3f.toml`. It writes pictures of the operator's
//! command and the new hand's executed proposals to
//! `target/custom_hand/grasps.png` and `grasps.glb`. The trials of the new hand come from the SIMULATED evaluators of
//! `prefgrasp-study`; a lab would use its own trial file instead.

use std::error::Error;
use std::path::PathBuf;

use prefgrasp::assistant::{Calibration, shipped_model};
use prefgrasp::kinematics::{Hand, builtin};
use prefgrasp::study::scenario::Scenario;
use prefgrasp::study::simulate::SimulationConfig;
use prefgrasp::transfer::{RefineConfig, Transfer, TransferMethod, transfer_and_refine};
use prefgrasp::features::PreparedHand;
use prefgrasp::geometry::{Cup, CupGeometry};
use prefgrasp::{Assistant, AssistantModel, Command};

#[path = "common/pictures.rs"]
mod pictures;

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/hands");
    let (urdf, desc) = match args.as_slice() {
        [] => (dir.join("four_finger.urdf"), dir.join("four_finger.toml")),
        [u, d] => (PathBuf::from(u), PathBuf::from(d)),
        _ => return Err("usage: custom_hand [HAND.urdf HAND.toml]".into()),
    };
    let hand = Hand::from_files(&urdf, &desc)?;
    println!(
        "loaded `{}` from {}: {} fingers, {} joints ({} independent)",
        hand.name(),
        urdf.display(),
        hand.fingers.len(),
        hand.model.joints().len(),
        hand.model.dof()
    );

    // Simulated trials on the new hand: the study's commands, strategies and
    // features, ranked by the simulated evaluators.
    let config = SimulationConfig::default();
    let scenario = Scenario::generate(
        config.commands_per_task,
        config.command_seed,
        config.image_side,
        vec![("custom".into(), hand.clone())],
        |_, _| {},
    )?;
    let trials = config.rank(scenario)?.trials;
    let data = trials.to_dataset(|_| true)?;
    println!(
        "{} SIMULATED trials on the new hand ({})",
        data.len(),
        config.describe()
    );

    // Start from the model shipped for the 3-finger hand.
    let source = shipped_model(builtin::three_finger()?.name())?;
    let refine = RefineConfig::default();
    let split = refine.target_split(data.len())?;
    let test = data.subset(&split.refine.test)?;
    println!(
        "\n{:<14} {:>16} {:>15}",
        "start", "after transfer", "after refining"
    );
    let mut best: Option<(f64, prefgrasp::model::PreferenceModel, String)> = None;
    for method in TransferMethod::paper() {
        let report = transfer_and_refine(&method, &source.model, &data, &refine)?;
        let last = report
            .epochs
            .last()
            .map_or(report.after_transfer.accuracy, |m| m.accuracy);
        println!(
            "{:<14} {:>16.3} {:>15.3}",
            method.name(),
            report.after_transfer.accuracy,
            last
        );
        if best.as_ref().is_none_or(|b| last > b.0) {
            best = Some((last, report.outcome.model, method.name()));
        }
    }
    let Some((accuracy, refined, method)) = best else {
        return Err("no transfer method ran".into());
    };
    println!(
        "(exact-order accuracy on {} held-out trials; refining used {} trials, half of the data)",
        test.len(),
        split.refine.train.len() + split.refine.validation.len()
    );

    // The refined model drives an assistant for the new hand. It keeps the
    // 3-finger model's feature normaliser: refining trained the network on
    // inputs scaled that way.
    let calibration = Calibration::fit(&refined, &data.subset(&split.refine.validation)?)?;
    let model = AssistantModel {
        hand: hand.name().to_owned(),
        model: refined,
        calibration,
        provenance: format!(
            "{method} from the shipped 3-finger model, refined by SMUWT on simulated trials of `{}`",
            hand.name()
        ),
        ..source
    };
    let mut assistant = Assistant::builder(hand.clone()).model(model).build()?;
    let human = builtin::human()?;
    let command = prefgrasp::control::prelude::CupTaskData::default().sample_command(
        &human,
        prefgrasp::control::prelude::HAND_OVER_TASK,
        &mut <prefgrasp::control::rand::rngs::StdRng as prefgrasp::control::prelude::SeedableRng>::seed_from_u64(3),
    )?;
    let out = assistant.assist(&Command::new(command.configuration.clone()))?;
    println!(
        "\nassistant for the new hand ({method}, test accuracy {accuracy:.3}): a HandOver command -> {} (confidence {:.2})",
        out.grasp().strategy,
        out.confidence
    );
    for r in &out.ranking {
        println!("  {:<8} rank {}  score {:.3}", r.strategy, r.rank, r.score);
    }
    for e in &out.executed {
        println!(
            "  {:<8} executed: {} of {} fingers touching, force closure {}",
            e.strategy(),
            e.settle.fingers_in_contact(),
            e.settle.fingers.len(),
            if e.quality.force_closure { "yes" } else { "no" }
        );
    }

    // Pictures: the operator's command and the new hand's executed proposals.
    let out_dir = PathBuf::from("target/custom_hand");
    std::fs::create_dir_all(&out_dir)?;
    let cup = CupGeometry::new(&Cup::default())?;
    let mut panels = vec![pictures::operator_panel(
        &PreparedHand::new(human)?,
        &command.configuration,
        format!("task Hand Over, habit {}", command.habit),
    )];
    panels.extend(pictures::proposal_panels(&out, &PreparedHand::new(hand)?));
    let png = out_dir.join("grasps.png");
    pictures::grasps_picture(&panels, &cup)?.write_png(&png)?;
    let glb = out_dir.join("grasps.glb");
    pictures::write_scene_glb(&panels, &cup, &glb)?;
    println!(
        "\npictures of the command and the executed proposals: {} (3-D: {})",
        png.display(),
        glb.display()
    );
    Ok(())
}
