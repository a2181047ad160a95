//! The shaded renderer: one 640 x 480 picture of the 3-finger hand settled
//! on the cup, per camera preset; and the glb export of the same scene.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use prefgrasp_geometry::*;
use prefgrasp_grasp::{SettleSettings, settle};
use prefgrasp_kinematics::{GraspAttributes, LimitMode, Vector, builtin};
use prefgrasp_viz::*;

fn bench(c: &mut Criterion) {
    let hand = builtin::three_finger().expect("hand");
    let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    let out = Vector::new(f64::cos(-1.2), f64::sin(-1.2), 0.0);
    let a = GraspAttributes::new(-out, out * 0.05 + Vector::Z * 0.05, [0.75; 3]).expect("attrs");
    let planned = hand
        .configuration_from_attributes(&a, Vector::new(-out.y, out.x, 0.0), LimitMode::Clamp)
        .expect("plan");
    let settled =
        settle(&hand, &shapes, &cup, &planned, &SettleSettings::default()).expect("settle");
    let poses = hand
        .link_poses(&settled.configuration, LimitMode::Clamp)
        .expect("poses");
    let posed = PosedHand::new(&hand, &shapes, &poses).expect("posed");
    let mut scene = FigureScene::new();
    scene
        .add_hand(
            &posed,
            &LinkColours::by_finger(&hand, Rgb::new(120, 120, 130)),
        )
        .expect("hand");
    scene.add_cup(&cup, Rgb::new(235, 235, 225));
    let points: Vec<Vector> = settled.report.contacts.iter().map(|c| c.point).collect();
    scene.add_contacts(&points).expect("contacts");
    let mut group = c.benchmark_group("shaded");
    for (w, h) in [(320, 240), (640, 480)] {
        let r = ShadedRenderer::new(ShadedSettings::with_size(w, h)).expect("renderer");
        for preset in CameraPreset::ALL {
            let cam = r.frame(preset, &scene).expect("camera");
            group.bench_with_input(
                BenchmarkId::new(format!("{preset:?}"), format!("{w}x{h}")),
                &cam,
                |b, cam| b.iter(|| r.render(&scene, cam).expect("render")),
            );
        }
    }
    let r = ShadedRenderer::new(ShadedSettings::default()).expect("renderer");
    let cam = r.frame(CameraPreset::ThreeQuarter, &scene).expect("camera");
    let img = r.render(&scene, &cam).expect("render");
    group.bench_function("png_encode_640x480", |b| {
        b.iter(|| img.picture.to_png().expect("png"))
    });
    group.bench_function("glb_hand_and_cup", |b| {
        b.iter(|| {
            let mut e = SceneExport::new(ExportSettings::default()).expect("export");
            e.add_hand(
                "mimic",
                &hand,
                &shapes,
                &poses,
                ExportMaterial::from_rgb("mimic", Rgb::new(200, 90, 80)),
            )
            .expect("hand");
            e.add_cup(
                &cup,
                ExportMaterial::from_rgb("cup", Rgb::new(230, 230, 220)),
            )
            .expect("cup");
            e.to_glb().expect("glb")
        })
    });
    group.finish();
    // Wall time above is what criterion sees; on a machine shared with
    // other builds it includes waiting for a core. The process's own CPU
    // time per image (Linux: /proc/self/stat, 10 ms ticks, over 200
    // images) says what one core spends.
    if let Some(t0) = cpu_seconds() {
        let n = 200;
        let cam = r.frame(CameraPreset::ThreeQuarter, &scene).expect("camera");
        for _ in 0..n {
            std::hint::black_box(r.render(&scene, &cam).expect("render"));
        }
        if let Some(t1) = cpu_seconds() {
            println!(
                "shaded/ThreeQuarter/640x480: {:.1} ms CPU time per image ({n} images)",
                (t1 - t0) * 1e3 / n as f64
            );
        }
    }
}

/// User + system CPU time of this process (s), from /proc/self/stat.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // fields after the command name's closing parenthesis
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

criterion_group!(benches, bench);
criterion_main!(benches);
