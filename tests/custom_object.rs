//! The custom object of `examples/custom_object.rs` (issue 19): the
//! shipped bottle against its generator, the shipped grasp samples, and
//! the assistant built for them.

use std::f64::consts::PI;

use prefgrasp::geometry::tessellate::{BOTTLE_SEGMENTS, bottle, bottle_profile};
use prefgrasp::geometry::{MeshObject, MeshSettings};

fn bottle_file() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/objects/bottle.obj");
    if std::env::var_os("PREFGRASP_WRITE_BOTTLE").is_some() {
        let text = bottle().expect("valid").to_obj();
        std::fs::write(path, text).expect("write the bottle");
    }
    std::fs::read_to_string(path).expect("examples/objects/bottle.obj is shipped")
}

/// The shipped file is exactly what its generator writes (regenerate with
/// `PREFGRASP_WRITE_BOTTLE=1 cargo test --test custom_object
/// shipped_bottle`).
#[test]
fn shipped_bottle_is_its_generator() {
    let text = bottle_file();
    let made = bottle().expect("valid");
    assert!(text.len() < 100_000, "{} bytes", text.len());
    assert_eq!(text, made.to_obj());
    let loaded = MeshObject::from_obj(text.as_bytes(), &MeshSettings::default()).expect("loads");
    assert!(loaded.is_closed());
    assert!(!loaded.flipped());
    assert_eq!(loaded.component_count(), 1);
    assert_eq!(loaded.vertices(), made.vertices());
    assert_eq!(loaded.triangles(), made.triangles());
    assert_eq!(loaded.volume(), made.volume());
    let profile = bottle_profile();
    let rings = profile.len() - 2;
    assert_eq!(loaded.vertices().len(), rings * BOTTLE_SEGMENTS + 2);
    assert_eq!(loaded.triangles().len(), 2 * rings * BOTTLE_SEGMENTS);
    // 7 cm wide, 22 cm tall, standing on z = 0.
    let (lo, hi) = loaded.aabb();
    assert!((hi.x - 0.035).abs() < 1e-12 && (lo.z, hi.z) == (0.0, 0.22));
    // Inside the true solid of revolution (a convex-in-r section): volume
    // below the profile's Pappus volume, within the polygon factor.
    let mut pappus = 0.0;
    for w in profile.windows(2) {
        let ([r0, z0], [r1, z1]) = (w[0], w[1]);
        pappus += PI / 3.0 * (z1 - z0) * (r0 * r0 + r0 * r1 + r1 * r1);
    }
    let nf = BOTTLE_SEGMENTS as f64;
    let factor = nf * (2.0 * PI / nf).sin() / (2.0 * PI);
    let v = loaded.volume().expect("closed");
    assert!(
        (v - factor * pappus).abs() <= 1e-12 * pappus,
        "{v} vs {}",
        factor * pappus
    );
    // About half a litre.
    assert!((0.5e-3..0.8e-3).contains(&v), "{v}");
}

use prefgrasp::assistant::TrainSettings;
use prefgrasp::control::prelude::GaussianParams;
use prefgrasp::control::samples::GraspSamples;
use prefgrasp::features::{Environment, ExecutionSettings, InterpretationLayer, PreparedHand};
use prefgrasp::geometry::{GraspObject, hand_cup_contacts};
use prefgrasp::kinematics::{LimitMode, Vector, builtin};
use prefgrasp::study::scenario::Scenario;
use prefgrasp::study::simulate::SimulationConfig;
use prefgrasp::{AssistError, Assistant, AssistantModel, Command};

fn objects_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/objects")
}

/// The signed distance to the true solid of revolution of the bottle's
/// profile (not the mesh): the distance in the `(r, z)` half-plane to the
/// profile's edges, negative inside the polygon the profile closes with the
/// axis.
fn profile_sdf(p: Vector) -> f64 {
    let q = [p.x.hypot(p.y), p.z];
    let profile = bottle_profile();
    let mut d2 = f64::INFINITY;
    for w in profile.windows(2) {
        let (a, b) = (w[0], w[1]);
        let ab = [b[0] - a[0], b[1] - a[1]];
        let t = (((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1]))
            .clamp(0.0, 1.0);
        let c = [a[0] + t * ab[0], a[1] + t * ab[1]];
        d2 = d2.min((q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2));
    }
    // even-odd test against the closed polygon
    let mut inside = false;
    let n = profile.len();
    for i in 0..n {
        let (a, b) = (profile[i], profile[(i + 1) % n]);
        if (a[1] > q[1]) != (b[1] > q[1]) {
            let x = a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if q[0] < x {
                inside = !inside;
            }
        }
    }
    if inside { -d2.sqrt() } else { d2.sqrt() }
}

#[test]
fn the_assistant_grasps_the_bottle_on_its_surface() {
    let mesh =
        MeshObject::load(objects_dir().join("bottle.obj"), &MeshSettings::default()).unwrap();
    let object = GraspObject::mesh(mesh).unwrap();
    let samples = GraspSamples::load(&objects_dir().join("bottle_grasps.csv"), None).unwrap();
    assert_eq!(samples.tasks().names(), ["pour", "hand_over"]);
    let models = samples.fit(&GaussianParams::default()).unwrap();
    let human = PreparedHand::new(builtin::human().unwrap()).unwrap();
    let commands = samples.operator_commands(&human.hand).unwrap();
    assert_eq!(commands.len(), 48);
    let robot = builtin::three_finger().unwrap();
    // a small simulated study: 8 commands, 4 evaluators
    let train: Vec<_> = commands.iter().step_by(6).cloned().collect();
    let scenario = Scenario::generate_on(
        &models,
        Environment::new(&models, object.clone()),
        &human,
        &train,
        &models.strategies(),
        &ExecutionSettings::default(),
        16,
        vec![("three_finger".to_owned(), robot.clone())],
        |_, _| {},
    )
    .unwrap();
    assert_eq!(scenario.tasks, ["pour", "hand_over"]);
    let cup_study = SimulationConfig::default();
    let mut config = SimulationConfig {
        evaluators: 4,
        tasks: vec![cup_study.tasks[0].clone(), cup_study.tasks[2].clone()],
        ..cup_study
    };
    // the cup's populations are refused until named as these tasks
    assert!(config.rank(scenario.clone()).is_err());
    for (p, name) in config.tasks.iter_mut().zip(["pour", "hand_over"]) {
        p.task = name.to_owned();
        p.habits.clear();
    }
    let trials = config.rank(scenario).unwrap().trials;
    assert_eq!(trials.trials.len(), 8 * 4);
    assert!(
        trials
            .trials
            .iter()
            .all(|t| t.task == "pour" || t.task == "hand_over")
    );
    let (model, _) = AssistantModel::train(
        &trials,
        robot.name(),
        |_| true,
        &TrainSettings::default(),
        "test",
    )
    .unwrap();

    // a custom object needs its own model, and the default layer
    let no_model = Assistant::builder(robot.clone())
        .object(object.clone())
        .task_models(models.clone())
        .build();
    assert!(matches!(no_model, Err(AssistError::Setup { .. })));
    let layer =
        InterpretationLayer::standard(Environment::new(&models, object.clone()), 16).unwrap();
    let both = Assistant::builder(robot.clone())
        .object(object.clone())
        .layer(layer)
        .model(model.clone())
        .build();
    assert!(matches!(both, Err(AssistError::Setup { .. })));

    let mut assistant = Assistant::builder(robot.clone())
        .object(object.clone())
        .task_models(models)
        .model(model)
        .build()
        .unwrap();
    let prepared = PreparedHand::new(robot).unwrap();
    // the lathe's vertices lie on the true circles: the mesh is inside the
    // true solid by at most r (1 - cos(pi / n))
    let lathe = 0.035 * (1.0 - (PI / BOTTLE_SEGMENTS as f64).cos());
    let mut contacts = 0;
    for c in commands.iter().skip(1).step_by(12) {
        let out = assistant
            .assist(&Command::new(c.configuration.clone()))
            .unwrap();
        assert_eq!(out.intent.len(), 2);
        assert_eq!(out.executed.len(), 3);
        for e in &out.executed {
            // against the mesh: no penetration beyond the settle tolerance
            let posed = prefgrasp::geometry::PosedHand::from_configuration(
                &prepared.hand,
                &prepared.shapes,
                &e.configuration,
                LimitMode::Clamp,
            )
            .unwrap();
            let report = hand_cup_contacts(&object, &posed, 0.0).unwrap();
            assert!(
                report.max_penetration <= 1e-4 + 1e-9,
                "{}",
                report.max_penetration
            );
            // against the true solid: every contact on its surface
            for k in &e.settle.contacts {
                let d = profile_sdf(k.point);
                assert!(d.abs() <= lathe + 1e-9, "contact {} m off the bottle", d);
                contacts += 1;
            }
        }
    }
    assert!(contacts > 0);
}
