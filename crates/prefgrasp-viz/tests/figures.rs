//! Shaded pictures and the glTF scene file of real hands on the cup (issue 18).

use prefgrasp_geometry::*;
use prefgrasp_grasp::{SettleSettings, settle};
use prefgrasp_kinematics::builtin;
use prefgrasp_kinematics::{GraspAttributes, Hand, HandConfiguration, LimitMode, Vector};
use prefgrasp_viz::*;

fn side_plan(hand: &Hand, closure: f64) -> HandConfiguration {
    // the palm 1 cm off the cup's side at azimuth -1.2 rad, facing it,
    // fingers horizontal, wrapping around the body
    let out = Vector::new(f64::cos(-1.2), f64::sin(-1.2), 0.0);
    let a = GraspAttributes::new(-out, out * 0.05 + Vector::Z * 0.05, [closure; 3])
        .expect("attributes");
    let forward = Vector::new(-out.y, out.x, 0.0);
    hand.configuration_from_attributes(&a, forward, LimitMode::Clamp)
        .expect("configuration")
}

fn out_dir() -> std::path::PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("figures");
    std::fs::create_dir_all(&d).expect("out dir");
    d
}

#[test]
fn a_settled_grasp_renders_with_its_contacts_and_every_preset() {
    let hand = builtin::three_finger().expect("hand");
    let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    let planned = side_plan(&hand, 0.75);
    let settled =
        settle(&hand, &shapes, &cup, &planned, &SettleSettings::default()).expect("settle");
    let posed =
        PosedHand::from_configuration(&hand, &shapes, &settled.configuration, LimitMode::Clamp)
            .expect("posed");
    let mut scene = FigureScene::new();
    scene
        .add_hand(
            &posed,
            &LinkColours::by_finger(&hand, Rgb::new(120, 120, 130)),
        )
        .expect("hand");
    scene.add_cup(&cup, Rgb::new(235, 235, 225));
    let contacts: Vec<Vector> = settled.report.contacts.iter().map(|c| c.point).collect();
    assert!(!contacts.is_empty(), "a closed side grasp touches the cup");
    scene.add_contacts(&contacts).expect("contacts");
    let r = ShadedRenderer::new(ShadedSettings::default()).expect("renderer");
    for preset in CameraPreset::ALL {
        let cam = r.frame(preset, &scene).expect("camera");
        let img = r.render(&scene, &cam).expect("render");
        let p = &img.picture;
        p.write_png(out_dir().join(format!("settled_{preset:?}.png")))
            .expect("png");
        assert_eq!((p.width(), p.height()), (640, 480));
        // the contacts are marked (discs or rings)
        let marked = p
            .pixels()
            .iter()
            .filter(|px| **px == r.settings().contact_colour)
            .count();
        assert!(marked > 10, "{preset:?}: {marked} contact pixels");
    }
    // seen from above, every finger shows: flat colours (no shading, no
    // edges) make each pixel its link's colour exactly
    let flat = ShadedRenderer::new(ShadedSettings {
        ambient: 1.0,
        edges: false,
        contact_radius: 0.0,
        ..ShadedSettings::default()
    })
    .expect("renderer");
    let img = flat
        .render(
            &scene,
            &flat.frame(CameraPreset::Top, &scene).expect("camera"),
        )
        .expect("render");
    let colours = LinkColours::by_finger(&hand, Rgb::new(120, 120, 130));
    for (f, finger) in hand.fingers.iter().enumerate() {
        let links: Vec<usize> = (0..hand.model.links().len())
            .filter(|&l| {
                let chain = hand.model.chain_to(l);
                finger.joints.iter().any(|j| chain.contains(&j.joint))
            })
            .collect();
        assert!(!links.is_empty());
        let pixels = img
            .picture
            .pixels()
            .iter()
            .filter(|px| links.iter().any(|&l| colours.links[l] == **px))
            .count();
        assert!(pixels > 50, "finger {f}: {pixels} pixels");
        // its colour is its own: no other finger or the palm shares it
        for &l in &links {
            assert_ne!(colours.links[l], Rgb::new(120, 120, 130));
        }
    }
}

#[test]
fn the_glb_reads_back_with_one_node_per_link_and_exact_bounds() {
    let cup_params = Cup::default();
    let cup = CupGeometry::new(&cup_params).expect("cup");
    let mut export = SceneExport::new(ExportSettings::default()).expect("export");
    let mut expected_names = vec![ROOT.to_owned()];
    for (name, hand) in [
        ("mimic", builtin::three_finger().expect("hand")),
        ("hybrid", builtin::two_finger().expect("hand")),
    ] {
        let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
        let poses = hand
            .link_poses(&side_plan(&hand, 0.5), LimitMode::Clamp)
            .expect("poses");
        export
            .add_hand(
                name,
                &hand,
                &shapes,
                &poses,
                ExportMaterial::from_rgb(name, Rgb::new(200, 90, 80)),
            )
            .expect("hand");
        expected_names.push(name.to_owned());
        expected_names.extend(hand.model.links().iter().map(|l| l.name.clone()));
    }
    export
        .add_cup(
            &cup,
            ExportMaterial::from_rgb("cup", Rgb::new(230, 230, 220)),
        )
        .expect("cup");
    expected_names.push("cup".into());
    let bytes = export.to_glb().expect("glb");
    std::fs::write(out_dir().join("scene.glb"), &bytes).expect("write");

    let gltf = gltf::Gltf::from_slice(&bytes).expect("a valid glb");
    let mut names: Vec<String> = gltf
        .nodes()
        .map(|n| n.name().unwrap_or_default().to_owned())
        .collect();
    names.sort();
    expected_names.sort();
    assert_eq!(names, expected_names);
    assert_eq!(gltf.nodes().count(), export.node_count());
    assert_eq!(gltf.materials().count(), 3);
    let blob = gltf.blob.as_ref().expect("binary chunk");
    // the cup's position bounds are the cup's extent (handle on +x)
    let cup_node = gltf
        .nodes()
        .find(|n| n.name() == Some("cup"))
        .expect("cup node");
    let prim = cup_node
        .mesh()
        .expect("cup mesh")
        .primitives()
        .next()
        .expect("primitive");
    let pos = prim.get(&gltf::Semantic::Positions).expect("positions");
    let min: Vec<f64> = pos
        .min()
        .expect("min")
        .as_array()
        .expect("array")
        .iter()
        .map(|v| v.as_f64().expect("number"))
        .collect();
    let max: Vec<f64> = pos
        .max()
        .expect("max")
        .as_array()
        .expect("array")
        .iter()
        .map(|v| v.as_f64().expect("number"))
        .collect();
    let r = cup_params.radius;
    let tol = 1e-6;
    assert!((min[0] + r).abs() < 2e-3 * r, "min x {}", min[0]);
    assert!(
        (max[0] - (r + cup_params.handle_reach)).abs() < tol,
        "max x {}",
        max[0]
    );
    assert!((min[2]).abs() < tol && (max[2] - cup_params.height).abs() < tol);
    assert!((max[1] - r).abs() < 2e-3 * r && (min[1] + r).abs() < 2e-3 * r);
    // and they are the bounds of the data in the buffer
    let view = pos.view().expect("view");
    let data = &blob[view.offset()..view.offset() + view.length()];
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for v in data.chunks_exact(12) {
        for k in 0..3 {
            let c = f32::from_le_bytes([v[4 * k], v[4 * k + 1], v[4 * k + 2], v[4 * k + 3]]);
            lo[k] = lo[k].min(c);
            hi[k] = hi[k].max(c);
        }
    }
    for k in 0..3 {
        assert_eq!(lo[k] as f64, min[k]);
        assert_eq!(hi[k] as f64, max[k]);
    }
    assert_eq!(pos.count(), data.len() / 12);
    // a link node carries its link's pose and a mesh when it has shapes
    let hand = builtin::three_finger().expect("hand");
    let with_shapes = HandShapes::new(&hand, &ShapeSettings::default())
        .expect("shapes")
        .shapes
        .iter()
        .map(|s| s.link)
        .collect::<std::collections::BTreeSet<_>>();
    let mimic = gltf
        .nodes()
        .find(|n| n.name() == Some("mimic"))
        .expect("hand node");
    let children: Vec<_> = mimic.children().collect();
    assert_eq!(children.len(), hand.model.links().len());
    for (i, c) in children.iter().enumerate() {
        assert_eq!(c.name(), Some(hand.model.links()[i].name.as_str()));
        assert_eq!(c.mesh().is_some(), with_shapes.contains(&i), "link {i}");
    }
}

const ROOT: &str = prefgrasp_viz::export::ROOT_NODE;

#[test]
fn nan_poses_are_named_errors_in_pictures_and_scene_files() {
    let hand = builtin::three_finger().expect("hand");
    let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
    let config = side_plan(&hand, 0.5);
    let mut posed =
        PosedHand::from_configuration(&hand, &shapes, &config, LimitMode::Clamp).expect("posed");
    posed.shapes[2].pose.translation.y = f64::NAN;
    let mut scene = FigureScene::new();
    let e = scene
        .add_hand(&posed, &LinkColours::uniform(Rgb::BLACK))
        .expect_err("NaN shape pose");
    assert!(
        matches!(
            e,
            VizError::Geometry(GeometryError::InvalidPose {
                what: "hand shape",
                ..
            })
        ),
        "{e}"
    );
    assert!(scene.is_empty(), "nothing added");
    let mut poses = hand.link_poses(&config, LimitMode::Clamp).expect("poses");
    poses.poses[1].translation.z = f64::INFINITY;
    let mut export = SceneExport::new(ExportSettings::default()).expect("export");
    let e = export
        .add_hand(
            "mimic",
            &hand,
            &shapes,
            &poses,
            ExportMaterial::from_rgb("m", Rgb::BLACK),
        )
        .expect_err("infinite link pose");
    assert!(
        matches!(
            e,
            VizError::Geometry(GeometryError::InvalidPose { what: "link", .. })
        ),
        "{e}"
    );
    assert_eq!(export.node_count(), 1, "only the root");
}

/// The panel grid against its parts composed by hand: the size, each
/// panel the scene's own render through the camera that frames all the
/// scenes, the swatches, the separators; and its errors.
#[test]
fn a_panel_grid_is_its_renders_side_by_side() {
    let hand = builtin::three_finger().expect("hand");
    let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    let (w, h) = (160, 120);
    let r = ShadedRenderer::new(ShadedSettings::with_size(w, h)).expect("renderer");
    let scenes: Vec<FigureScene> = [0.3, 0.75]
        .iter()
        .map(|&closure| {
            let posed = PosedHand::from_configuration(
                &hand,
                &shapes,
                &side_plan(&hand, closure),
                LimitMode::Clamp,
            )
            .expect("posed");
            let mut scene = FigureScene::new();
            scene
                .add_hand(
                    &posed,
                    &LinkColours::by_finger(&hand, Rgb::new(90, 90, 200)),
                )
                .expect("hand");
            scene.add_cup(&cup, Rgb::new(235, 235, 225));
            scene
        })
        .collect();
    let colours = [Rgb::new(200, 30, 30), Rgb::new(30, 160, 30)];
    let panels: Vec<LabelledScene<'_>> = scenes
        .iter()
        .zip(colours)
        .map(|(scene, colour)| LabelledScene {
            scene,
            colour,
            title: "title",
            subtitle: "second line",
        })
        .collect();
    let views = [CameraPreset::ThreeQuarter, CameraPreset::Top];
    let grid = r.panel_grid(&panels, &views, "caption").expect("grid");
    let (header, footer) = (56, 30);
    assert_eq!(
        (grid.width(), grid.height()),
        (2 * w, header + 2 * h + footer)
    );
    let spheres: Vec<(Vector, f64)> = scenes.iter().flat_map(FigureScene::spheres).collect();
    for (i, scene) in scenes.iter().enumerate() {
        for (k, view) in views.iter().enumerate() {
            let camera = view
                .frame_spheres(&spheres, r.settings().fov_y, w as f64 / h as f64)
                .expect("camera");
            let own = r.render(scene, &camera).expect("render").picture;
            // the separator covers the first two columns of the second panel
            let x0 = if i > 0 { 2 } else { 0 };
            for y in 0..h {
                for x in x0..w {
                    assert_eq!(
                        grid.get(i * w + x, header + k * h + y),
                        own.get(x, y),
                        "panel {i} view {k} pixel ({x}, {y})"
                    );
                }
            }
        }
        assert_eq!(grid.get(i * w + 20, 18), Some(colours[i]), "swatch {i}");
    }
    assert_eq!(grid.get(w, 5), Some(Rgb::new(200, 200, 200)), "separator");
    // errors, not panics
    assert!(matches!(
        r.panel_grid(&[], &views, ""),
        Err(VizError::InvalidSetting { .. })
    ));
    assert!(matches!(
        r.panel_grid(&panels, &[], ""),
        Err(VizError::InvalidSetting { .. })
    ));
    let empty = FigureScene::new();
    let nothing = [LabelledScene {
        scene: &empty,
        colour: Rgb::BLACK,
        title: "",
        subtitle: "",
    }];
    assert!(r.panel_grid(&nothing, &views, "").is_err());
}
