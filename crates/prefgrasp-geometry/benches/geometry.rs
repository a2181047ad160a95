//! Hand-cup queries for one grasp and depth renders of a built-in hand
//! with the cup (the work of features O4/O5 per strategy and cycle).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use prefgrasp_geometry::{
    Camera, Cup, CupGeometry, HandShapes, PosedHand, QuerySettings, RenderSettings, Renderer,
    Scene, ShapeSettings, analyse_grasp, fingertip_distances, hand_cup_contacts, handle_relation,
    opening_coverage,
};
use prefgrasp_kinematics::builtin::BuiltinHand;
use prefgrasp_kinematics::{GraspAttributes, Hand, LimitMode, Vector};

/// A side grasp of the body opposite the handle, fingers half closed (the
/// robot hands' distal links press 9 mm into the wall).
fn side_grasp(hand: &Hand, shapes: &HandShapes) -> PosedHand {
    grasp_at(hand, shapes, -0.13, 0.4)
}

/// The palm facing the body from `x` (opposite the handle), closures `c`.
fn grasp_at(hand: &Hand, shapes: &HandShapes, x: f64, c: f64) -> PosedHand {
    let a = GraspAttributes::new(Vector::X, Vector::new(x, 0.0, 0.05), [c; 3]).expect("attributes");
    let cfg = hand
        .configuration_from_attributes(&a, Vector::Z, LimitMode::Clamp)
        .expect("configuration");
    PosedHand::from_configuration(hand, shapes, &cfg, LimitMode::Clamp).expect("posed hand")
}

fn queries(c: &mut Criterion) {
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    let settings = QuerySettings::default();
    let mut g = c.benchmark_group("grasp_queries");
    for which in BuiltinHand::ALL {
        let hand = which.load().expect("built-in hand");
        let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
        let posed = side_grasp(&hand, &shapes);
        g.bench_function(BenchmarkId::new("all", which.id()), |b| {
            b.iter(|| black_box(analyse_grasp(&cup, black_box(&posed), &settings).expect("q")))
        });
        g.bench_function(BenchmarkId::new("fingertips", which.id()), |b| {
            b.iter(|| black_box(fingertip_distances(&cup, black_box(&posed)).expect("f")))
        });
        g.bench_function(BenchmarkId::new("contacts", which.id()), |b| {
            b.iter(|| black_box(hand_cup_contacts(&cup, black_box(&posed), 0.005).expect("c")))
        });
        // the open hand 5-50 mm from the body: no penetration, clearance search
        let apart = grasp_at(&hand, &shapes, -0.18, 0.0);
        g.bench_function(BenchmarkId::new("contacts_apart", which.id()), |b| {
            b.iter(|| black_box(hand_cup_contacts(&cup, black_box(&apart), 0.005).expect("c")))
        });
        g.bench_function(BenchmarkId::new("all_apart", which.id()), |b| {
            b.iter(|| black_box(analyse_grasp(&cup, black_box(&apart), &settings).expect("q")))
        });
        g.bench_function(BenchmarkId::new("opening", which.id()), |b| {
            b.iter(|| {
                black_box(opening_coverage(&cup, black_box(&posed), &settings.opening).expect("o"))
            })
        });
        g.bench_function(BenchmarkId::new("handle", which.id()), |b| {
            b.iter(|| black_box(handle_relation(&cup, black_box(&posed), 0.01).expect("h")))
        });
        g.bench_function(BenchmarkId::new("pose_hand", which.id()), |b| {
            b.iter(|| black_box(side_grasp(&hand, &shapes)))
        });
    }
    g.finish();
}

fn renders(c: &mut Criterion) {
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    let camera = Camera::look_at(
        Vector::new(-0.25, -0.35, 0.25),
        Vector::new(-0.05, 0.0, 0.05),
        Vector::Z,
    )
    .expect("camera");
    let mut g = c.benchmark_group("depth_render");
    for which in BuiltinHand::ALL {
        let hand = which.load().expect("built-in hand");
        let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
        let posed = side_grasp(&hand, &shapes);
        let mut scene = Scene::new();
        scene.add_hand(&posed).expect("hand").add_cup(&cup);
        for size in [32usize, 64] {
            let renderer =
                Renderer::new(RenderSettings::with_fov(size, size, 0.9).expect("settings"))
                    .expect("renderer");
            let id = format!("{}/{size}x{size}", which.id());
            g.bench_function(BenchmarkId::new("hand_and_cup", id), |b| {
                b.iter(|| black_box(renderer.render(black_box(&scene), &camera).expect("render")))
            });
        }
    }
    // scene building and render together, as a caller does per grasp
    let hand = BuiltinHand::ThreeFinger.load().expect("hand");
    let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
    let renderer =
        Renderer::new(RenderSettings::with_fov(64, 64, 0.9).expect("settings")).expect("r");
    g.bench_function("pose_scene_render/three_finger/64x64", |b| {
        b.iter(|| {
            let posed = side_grasp(&hand, &shapes);
            let mut scene = Scene::new();
            scene.add_hand(&posed).expect("hand").add_cup(&cup);
            black_box(renderer.render(&scene, &camera).expect("render"))
        })
    });
    g.finish();
}

criterion_group!(benches, queries, renders);
criterion_main!(benches);
