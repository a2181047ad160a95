//! `prefgrasp.render_grasps`: the operator's hand and every executed
//! proposal on the cup, as `examples/quickstart.rs` draws them, returned
//! as an `(h, w, 3)` uint8 array and written as PNG or glTF (`.glb`).

use std::path::PathBuf;

use numpy::PyArray3;
use numpy::ndarray::Array3;
use prefgrasp::control::strategy::strategy_colour;
use prefgrasp::features::PreparedHand;
use prefgrasp::geometry::{Cup, CupGeometry, PosedHand};
use prefgrasp::kinematics::{HandConfiguration, LimitMode, Vector};
use prefgrasp::viz::{
    CameraPreset, ExportMaterial, ExportSettings, FigureScene, LabelledScene, Picture, Rgb,
    SceneExport, ShadedRenderer, ShadedSettings,
};
use pyo3::prelude::*;

use crate::assist::PyAssistance;
use crate::errors::{Result, detached, value_error};

const CUP_COLOUR: Rgb = Rgb::new(236, 234, 224);

struct Panel {
    title: String,
    subtitle: String,
    strategy: String,
    hand: PreparedHand,
    configuration: HandConfiguration,
    contacts: Vec<Vector>,
}

fn panels(a: &PyAssistance) -> Result<Vec<Panel>> {
    let human = PreparedHand::new(a.human.as_ref().clone())?;
    let robot = PreparedHand::new(a.robot.as_ref().clone())?;
    let mut out = vec![Panel {
        title: "operator".into(),
        subtitle: "the command".into(),
        strategy: "operator".into(),
        hand: human,
        configuration: a.command.configuration.clone(),
        contacts: Vec::new(),
    }];
    let executed = &a.inner.executed;
    for (k, p) in a.inner.proposals.iter().enumerate() {
        let r = &a.inner.ranking[k];
        let (configuration, contacts) = match executed.get(k) {
            Some(e) => (
                e.configuration.clone(),
                e.settle.contacts.iter().map(|c| c.point).collect(),
            ),
            None => (p.configuration.clone(), Vec::new()),
        };
        out.push(Panel {
            title: format!("{}  rank {}", p.strategy, r.rank),
            subtitle: format!("task success {:.2}", r.task_success),
            strategy: p.strategy.clone(),
            hand: robot.clone(),
            configuration,
            contacts,
        });
    }
    Ok(out)
}

fn picture(panels: &[Panel], cup: &CupGeometry, width: usize, height: usize) -> Result<Picture> {
    let renderer = ShadedRenderer::new(ShadedSettings::with_size(width, height))?;
    let mut scenes = Vec::new();
    for p in panels {
        let posed = PosedHand::from_configuration(
            &p.hand.hand,
            &p.hand.shapes,
            &p.configuration,
            LimitMode::Clamp,
        )?;
        scenes.push(FigureScene::of_grasp(
            &posed,
            &p.hand.hand,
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
            title: &p.title,
            subtitle: &p.subtitle,
        })
        .collect();
    Ok(renderer.panel_grid(
        &labelled,
        &[CameraPreset::ThreeQuarter, CameraPreset::Top],
        "Top row: three-quarter view; bottom row: from above. Proposals as executed; magenta: their contacts.",
    )?)
}

fn write_glb(panels: &[Panel], cup: &CupGeometry, path: &std::path::Path) -> Result<()> {
    let mut scene = SceneExport::new(ExportSettings::default())?;
    for p in panels {
        let poses = p.hand.hand.link_poses(&p.configuration, LimitMode::Clamp)?;
        let colour = Rgb::from(strategy_colour(&p.strategy));
        scene.add_hand(
            &p.strategy,
            &p.hand.hand,
            &p.hand.shapes,
            &poses,
            ExportMaterial::from_rgb(p.strategy.clone(), colour),
        )?;
    }
    scene.add_cup(cup, ExportMaterial::from_rgb("cup", CUP_COLOUR))?;
    scene.write_glb(path)?;
    Ok(())
}

/// Pictures of one `Assistance`: the operator's hand and every proposal as
/// executed on the cup (contacts marked), each panel `width` x `height`
/// pixels from the three-quarter view and from above. Returns the picture
/// as an `(h, w, 3)` uint8 array; with `path` also writes it, as PNG for
/// `.png` or as a 3-D glTF scene for `.glb`. Releases the GIL.
#[pyfunction]
#[pyo3(signature = (result, path=None, *, width=480, height=360))]
pub fn render_grasps<'py>(
    py: Python<'py>,
    result: &PyAssistance,
    path: Option<PathBuf>,
    width: usize,
    height: usize,
) -> Result<Bound<'py, PyArray3<u8>>> {
    if !(16..=4096).contains(&width) || !(16..=4096).contains(&height) {
        return Err(value_error(format!(
            "width, height: each in 16..=4096 pixels, got {width} x {height}"
        )));
    }
    let ext = path.as_ref().map(|p| {
        p.extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase()
    });
    if let Some(e) = &ext
        && e != "png"
        && e != "glb"
    {
        return Err(value_error(format!(
            "path: `.{e}` is neither .png nor .glb"
        )));
    }
    let (w, h, pixels) = detached(py, move || -> Result<(usize, usize, Vec<u8>)> {
        let cup = CupGeometry::new(&Cup::default())?;
        let panels = panels(result)?;
        let pic = picture(&panels, &cup, width, height)?;
        if let (Some(p), Some(e)) = (&path, &ext) {
            if e == "png" {
                pic.write_png(p)?;
            } else {
                write_glb(&panels, &cup, p)?;
            }
        }
        let pixels: Vec<u8> = pic.pixels().iter().flat_map(|c| c.0).collect();
        Ok((pic.width(), pic.height(), pixels))
    })?;
    let a = Array3::from_shape_vec((h, w, 3), pixels)
        .map_err(|e| value_error(format!("picture: {e}")))?;
    Ok(PyArray3::from_owned_array(py, a))
}
