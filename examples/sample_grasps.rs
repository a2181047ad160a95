//! The grasp sampler on the built-in hands and objects: how many candidate
//! palm poses, executed to contact, hold the object (the analytic
//! six-direction wrench resistance), and how long it takes.
//!
//! ```text
//! cargo run --release --example sample_grasps -- [--target N] [--candidates N]
//!     [--seed S] [--threads N] [--object FILE] [--density KG_PER_M3]
//!     [--hand URDF --description TOML [--packages DIR[:DIR...]]]
//!     [--patch-points N] [--contact-force N]
//! ```
//!
//! Without `--object` it samples the built-in mug (porcelain, 2400 kg/m³)
//! and the built-in bottle mesh (`examples/objects/bottle.obj`, filled with
//! water: 1000 kg/m³) with the 3-finger, 2-finger and human hands, or with
//! the hand of `--hand` and `--description` (its `package://` meshes found
//! in the `--packages` directories, then `PREFGRASP_PACKAGE_PATH`). The
//! object stands on a table at its lowest point: a grasp with a hand shape
//! under it is rejected.

use std::error::Error;
use std::path::{Path, PathBuf};
use std::time::Instant;

use prefgrasp::geometry::{
    CupGeometry, GraspObject, HandShapes, MeshObject, MeshSettings, ShapeSettings,
};
use prefgrasp::grasp::{CERAMIC_DENSITY, ObjectMass, SamplerSettings, sample_grasps};
use prefgrasp::kinematics::{Hand, builtin};

#[path = "common/args.rs"]
mod cli;

const USAGE: &str = "usage: sample_grasps [--target N] [--candidates N] [--seed S] \
                     [--threads N] [--object FILE] [--density KG_PER_M3] [--hands 3-finger,2-finger,human] \
                     [--tilt RAD] [--lateral SHARE] [--standoff MIN,MAX] [--preshape MIN,MAX] \
                     [--hand URDF --description TOML] [--packages DIR[:DIR...]] [--patch-points N] [--contact-force N]";

/// Water, the bottle's fill (kg/m³).
const WATER_DENSITY: f64 = 1000.0;

struct Args {
    settings: SamplerSettings,
    object: Option<PathBuf>,
    density: Option<f64>,
    hands: Vec<String>,
    /// A hand of the user's: URDF, description, package directories.
    custom: Option<(PathBuf, PathBuf, Vec<PathBuf>)>,
}

fn number(cl: &mut cli::CommandLine, name: &str) -> Result<f64, String> {
    let v = cl.value(name)?;
    v.parse()
        .map_err(|_| format!("{name}: `{v}` is not a number\n{USAGE}"))
}

fn pair(cl: &mut cli::CommandLine, name: &str) -> Result<[f64; 2], String> {
    let v = cl.value(name)?;
    let parts: Vec<f64> = v.split(',').filter_map(|p| p.parse().ok()).collect();
    match parts[..] {
        [a, b] => Ok([a, b]),
        _ => Err(format!("{name}: `{v}` is not MIN,MAX\n{USAGE}")),
    }
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        settings: SamplerSettings::default(),
        object: None,
        density: None,
        hands: vec!["3-finger".into(), "2-finger".into(), "human".into()],
        custom: None,
    };
    let (mut urdf, mut description, mut packages) = (None, None, Vec::new());
    let mut cl = cli::CommandLine::new(USAGE);
    while let Some(a) = cl.next_flag() {
        match a.as_str() {
            "--target" => args.settings.target = cl.whole("--target")?,
            "--candidates" => args.settings.candidates = cl.whole("--candidates")?,
            "--seed" => args.settings.seed = cl.whole("--seed")?,
            "--threads" => args.settings.threads = cl.whole("--threads")?,
            "--tilt" => args.settings.tilt = number(&mut cl, "--tilt")?,
            "--lateral" => args.settings.lateral = number(&mut cl, "--lateral")?,
            "--standoff" => args.settings.standoff = pair(&mut cl, "--standoff")?,
            "--preshape" => args.settings.preshape = pair(&mut cl, "--preshape")?,
            "--hands" => args.hands = cl.value("--hands")?.split(',').map(str::to_owned).collect(),
            "--object" => args.object = Some(PathBuf::from(cl.value("--object")?)),
            "--density" => args.density = Some(number(&mut cl, "--density")?),
            "--patch-points" => {
                args.settings.grasp.patch_points = cl.whole::<usize>("--patch-points")?.max(1)
            }
            "--contact-force" => {
                args.settings.resistance.max_normal_force = number(&mut cl, "--contact-force")?
            }
            "--hand" => urdf = Some(PathBuf::from(cl.value("--hand")?)),
            "--description" => description = Some(PathBuf::from(cl.value("--description")?)),
            "--packages" => packages.extend(std::env::split_paths(&cl.value("--packages")?)),
            "-h" | "--help" => return Err(USAGE.to_owned()),
            other => return Err(cl.unknown("argument", other)),
        }
    }
    match (urdf, description) {
        (Some(u), Some(d)) => args.custom = Some((u, d, packages)),
        (None, None) => {}
        _ => {
            return Err(format!(
                "--hand and --description go together (a URDF and its description)\n{USAGE}"
            ));
        }
    }
    Ok(args)
}

fn main() -> Result<(), Box<dyn Error>> {
    let args = cli::or_exit(parse_args());
    let mut objects: Vec<(String, GraspObject, f64)> = Vec::new();
    if let Some(path) = &args.object {
        let mesh = MeshObject::load(path, &MeshSettings::default())?;
        objects.push((
            path.display().to_string(),
            GraspObject::mesh(mesh)?,
            args.density.unwrap_or(WATER_DENSITY),
        ));
    } else {
        objects.push((
            "mug".into(),
            GraspObject::Cup(CupGeometry::new(&Default::default())?),
            args.density.unwrap_or(CERAMIC_DENSITY),
        ));
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/objects");
        let mesh = MeshObject::load(dir.join("bottle.obj"), &MeshSettings::default())?;
        objects.push((
            "bottle".into(),
            GraspObject::mesh(mesh)?,
            args.density.unwrap_or(WATER_DENSITY),
        ));
    }
    let hands: Vec<(String, Hand)> = match &args.custom {
        Some((urdf, description, packages)) => {
            let hand = Hand::from_files(urdf, description)?.with_package_dirs(packages.clone());
            vec![(hand.name().to_owned(), hand)]
        }
        None => vec![
            ("3-finger".into(), builtin::three_finger()?),
            ("2-finger".into(), builtin::two_finger()?),
            ("human".into(), builtin::human()?),
        ],
    };
    println!(
        "grasp sampler, seed {}, target {}, budget {} candidates",
        args.settings.seed, args.settings.target, args.settings.candidates
    );
    println!();
    println!(
        "| object | hand | mass (kg) | candidates | missed | failed | under the table | < 2 contacts | dropped | held | hold share | held kept | seconds |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, object, density) in &objects {
        let mass = ObjectMass::of_object(object, *density)?;
        // the object stands on a table at its lowest point
        let floor = match object {
            GraspObject::Cup(_) => 0.0,
            GraspObject::Mesh(m) => m.mesh().aabb().0.z,
        };
        let settings = SamplerSettings {
            floor: Some(floor),
            ..args.settings
        };
        for (hand_name, hand) in hands
            .iter()
            .filter(|(n, _)| args.custom.is_some() || args.hands.iter().any(|h| h == n))
        {
            let shapes = HandShapes::new(hand, &ShapeSettings::default())?;
            let t0 = Instant::now();
            let s = sample_grasps(hand, &shapes, object, &mass, &settings)?;
            let secs = t0.elapsed().as_secs_f64();
            println!(
                "| {name} | {hand_name} | {:.3} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {} | {secs:.2} |",
                mass.mass,
                s.candidates,
                s.missed,
                s.failed,
                s.under_floor,
                s.loose,
                s.dropped,
                s.held,
                s.hold_share(),
                s.grasps.len(),
            );
            if let Some(e) = &s.first_failure {
                eprintln!("{name} / {hand_name}: first failed execution: {e}");
            }
        }
    }
    Ok(())
}
