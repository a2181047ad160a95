//! The pictures the examples share (`#[path = "common/pictures.rs"] mod
//! pictures;`): the operator's grasp and an assistant's executed proposals
//! on the cup, as a shaded PNG (three-quarter view above, from above below)
//! and as one glTF scene.

// Each example uses the part it needs.
#![allow(dead_code)]

use std::error::Error;
use std::path::Path;

use prefgrasp::Assistance;
use prefgrasp::control::strategy::strategy_colour;
use prefgrasp::features::PreparedHand;
use prefgrasp::geometry::{CupGeometry, HandShapes, PosedHand};
use prefgrasp::kinematics::{Hand, HandConfiguration, LimitMode, Vector};
use prefgrasp::viz::{
    CameraPreset, ExportMaterial, ExportSettings, FigureScene, LabelledScene, Picture, Rgb,
    SceneExport, ShadedRenderer, ShadedSettings,
};

/// The cup's colour in every picture.
pub const CUP_COLOUR: Rgb = Rgb::new(236, 234, 224);

/// One panel: a hand in one configuration, its title and subtitle, its
/// contacts (marked in magenta).
pub struct Panel {
    pub lines: [String; 2],
    pub strategy: String,
    pub hand: Hand,
    pub shapes: HandShapes,
    pub configuration: HandConfiguration,
    pub contacts: Vec<Vector>,
}

/// The operator's panel: the human hand in the command's configuration.
pub fn operator_panel(
    human: &PreparedHand,
    configuration: &HandConfiguration,
    subtitle: String,
) -> Panel {
    Panel {
        lines: ["operator".to_string(), subtitle],
        strategy: "operator".to_string(),
        hand: human.hand.clone(),
        shapes: human.shapes.clone(),
        configuration: configuration.clone(),
        contacts: Vec::new(),
    }
}

/// One panel per executed proposal of `out`, on the robot hand, with its
/// rank, task success and contacts.
pub fn proposal_panels(out: &Assistance, robot: &PreparedHand) -> Vec<Panel> {
    out.executed
        .iter()
        .map(|e| {
            let r = out.ranking.iter().find(|r| r.strategy == e.strategy());
            let contacts: Vec<Vector> = e.settle.contacts.iter().map(|c| c.point).collect();
            Panel {
                lines: [
                    format!("{}  rank {}", e.strategy(), r.map_or(0, |r| r.rank)),
                    format!(
                        "task success {:.2}, {} contacts",
                        r.map_or(f64::NAN, |r| r.task_success),
                        contacts.len()
                    ),
                ],
                strategy: e.strategy().to_owned(),
                hand: robot.hand.clone(),
                shapes: robot.shapes.clone(),
                configuration: e.configuration.clone(),
                contacts,
            }
        })
        .collect()
}

/// The panels side by side, each seen from the paper's three-quarter view
/// and from above, with one camera for all (so sizes compare).
pub fn grasps_picture(panels: &[Panel], cup: &CupGeometry) -> Result<Picture, Box<dyn Error>> {
    let renderer = ShadedRenderer::new(ShadedSettings::with_size(480, 360))?;
    let mut scenes = Vec::new();
    for p in panels {
        let posed =
            PosedHand::from_configuration(&p.hand, &p.shapes, &p.configuration, LimitMode::Clamp)?;
        scenes.push(FigureScene::of_grasp(
            &posed,
            &p.hand,
            Rgb::from(strategy_colour(&p.strategy)),
            cup,
            CUP_COLOUR,
            &p.contacts,
        )?);
    }
    let labelled: Vec<LabelledScene<'_>> = panels
        .iter()
        .zip(&scenes)
        .map(|(p, scene)| LabelledScene {
            scene,
            colour: Rgb::from(strategy_colour(&p.strategy)),
            title: &p.lines[0],
            subtitle: &p.lines[1],
        })
        .collect();
    Ok(renderer.panel_grid(
        &labelled,
        &[CameraPreset::ThreeQuarter, CameraPreset::Top],
        "Top row: the paper's three-quarter view; bottom row: from above. Proposals as executed \
         (approached and closed to contact on the cup); magenta: their contacts (a ring where hidden).",
    )?)
}

/// The panels' hands and the cup as one binary glTF file.
pub fn write_scene_glb(
    panels: &[Panel],
    cup: &CupGeometry,
    path: &Path,
) -> Result<(), Box<dyn Error>> {
    let mut scene = SceneExport::new(ExportSettings::default())?;
    for p in panels {
        let poses = p.hand.link_poses(&p.configuration, LimitMode::Clamp)?;
        let colour = Rgb::from(strategy_colour(&p.strategy));
        scene.add_hand(
            &p.strategy,
            &p.hand,
            &p.shapes,
            &poses,
            ExportMaterial::from_rgb(p.strategy.clone(), colour),
        )?;
    }
    scene.add_cup(cup, ExportMaterial::from_rgb("cup", CUP_COLOUR))?;
    scene.write_glb(path)?;
    Ok(())
}
