//! The mesh loaders side by side (issue 35): `tobj` and `stl_io` (the
//! object meshes' loaders) against `mesh-loader` (the link meshes'), on
//! the same files, parse only and into a `MeshObject`; and with
//! `PREFGRASP_HANDS` set, the time to load each real hand's link shapes
//! (first load and cached).
//!
//! `cargo run --release -p prefgrasp-geometry --example mesh_loaders`

use std::io::Cursor;
use std::time::{Duration, Instant};

use prefgrasp_geometry::urdf_mesh::{MeshFormat, parse_mesh};
use prefgrasp_geometry::{
    Cup, CupGeometry, HandShapes, MeshMode, MeshObject, MeshSettings, PackagePath, ShapeSettings,
};
use prefgrasp_kinematics::HandModel;

/// The median of `runs` timings of `f`.
fn median<T>(runs: usize, mut f: impl FnMut() -> T) -> Duration {
    let mut t: Vec<Duration> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            std::hint::black_box(f());
            s.elapsed()
        })
        .collect();
    t.sort();
    t[runs / 2]
}

fn binary_stl(m: &MeshObject) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend((m.triangles().len() as u32).to_le_bytes());
    for t in m.triangles() {
        let [p, q, r] = t.map(|i| m.vertices()[i as usize]);
        let n = (q - p).cross(r - p).normalize_or_zero();
        for w in [n, p, q, r] {
            for c in w.to_array() {
                b.extend((c as f32).to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cup = CupGeometry::new(&Cup::default())?;
    println!(
        "| mesh | triangles | format | tobj / stl_io parse | mesh-loader parse | MeshObject (tobj / stl_io) | MeshObject from mesh-loader | max vertex difference |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for segments in [32, 128] {
        let mesh = cup.solid.to_mesh(segments)?;
        let obj = mesh.to_obj();
        let stl = binary_stl(&mesh);
        let settings = MeshSettings::default();
        let tris = mesh.triangles().len();
        // OBJ
        let options = tobj::LoadOptions {
            single_index: true,
            triangulate: true,
            ignore_points: true,
            ignore_lines: true,
        };
        let t_tobj = median(21, || {
            tobj::load_obj_buf(&mut obj.as_bytes(), &options, |_| {
                Err(tobj::LoadError::OpenFileFailed)
            })
        });
        let t_ml = median(21, || parse_mesh(obj.as_bytes(), MeshFormat::Obj));
        let t_obj_mesh = median(21, || MeshObject::from_obj(obj.as_bytes(), &settings));
        let t_ml_mesh = median(21, || {
            let d = parse_mesh(obj.as_bytes(), MeshFormat::Obj).expect("parse");
            MeshObject::from_triangles(d.vertices, d.triangles, &settings)
        });
        let a = MeshObject::from_obj(obj.as_bytes(), &settings)?;
        let d = parse_mesh(obj.as_bytes(), MeshFormat::Obj)?;
        let b = MeshObject::from_triangles(d.vertices, d.triangles, &settings)?;
        let diff = a
            .vertices()
            .iter()
            .zip(b.vertices())
            .map(|(p, q)| (*p - *q).length())
            .fold(0.0, f64::max);
        println!(
            "| cup, {segments} azimuths | {tris} | OBJ ({} kB) | {t_tobj:.2?} | {t_ml:.2?} | {t_obj_mesh:.2?} | {t_ml_mesh:.2?} | {diff:.1e} m |",
            obj.len() / 1000
        );
        // STL
        let t_stl = median(21, || stl_io::read_stl(&mut Cursor::new(&stl)));
        let t_ml = median(21, || parse_mesh(&stl, MeshFormat::Stl));
        let t_stl_mesh = median(21, || MeshObject::from_stl(&stl, &settings));
        let t_ml_mesh = median(21, || {
            let d = parse_mesh(&stl, MeshFormat::Stl).expect("parse");
            MeshObject::from_triangles(d.vertices, d.triangles, &settings)
        });
        let a = MeshObject::from_stl(&stl, &settings)?;
        let d = parse_mesh(&stl, MeshFormat::Stl)?;
        let b = MeshObject::from_triangles(d.vertices, d.triangles, &settings)?;
        let diff = a
            .vertices()
            .iter()
            .zip(b.vertices())
            .map(|(p, q)| (*p - *q).length())
            .fold(0.0, f64::max);
        println!(
            "| cup, {segments} azimuths | {tris} | binary STL ({} kB) | {t_stl:.2?} | {t_ml:.2?} | {t_stl_mesh:.2?} | {t_ml_mesh:.2?} | {diff:.1e} m |",
            stl.len() / 1000
        );
    }
    // the same OBJ vertex read by both: tobj keeps f64, mesh-loader f32
    let text = "v 0.123456789012345 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n";
    let a = MeshObject::from_obj(
        text.as_bytes(),
        &MeshSettings {
            weld: 0.0,
            ..MeshSettings::default()
        },
    )?;
    let d = parse_mesh(text.as_bytes(), MeshFormat::Obj)?;
    println!(
        "\nOBJ vertex x = 0.123456789012345: tobj {:.15}, mesh-loader {:.15}",
        a.vertices()[0].x,
        d.vertices[0].x
    );

    let Some(hands) = std::env::var_os("PREFGRASP_HANDS") else {
        println!(
            "\n(set PREFGRASP_HANDS and PREFGRASP_PACKAGE_PATH for the real hands' load times)"
        );
        return Ok(());
    };
    let hands = std::path::PathBuf::from(hands);
    println!("\n| hand | shapes | meshes | first load | cached load |");
    println!("|---|---|---|---|---|");
    for urdf in [
        "barrett_hand/bhand_model.urdf",
        "robotiq/robotiq_3f_articulated.urdf",
        "robotiq/robotiq_2f_85_xacro.urdf",
        "panda_gripper/panda_gripper.urdf",
    ] {
        let model = HandModel::from_urdf_file(hands.join(urdf))?;
        let packages = PackagePath::from_env();
        let s = Instant::now();
        let shapes = HandShapes::from_model_in(&model, &[], &ShapeSettings::default(), &packages)?;
        let first = s.elapsed();
        let cached = median(21, || {
            HandShapes::from_model_in(&model, &[], &ShapeSettings::default(), &packages)
        });
        println!(
            "| {urdf} | {} | {} | {first:.2?} | {cached:.2?} |",
            shapes.shapes.len(),
            shapes.meshes().len()
        );
    }
    // the hulls' overfill, and V-HACD's where a hull overfills by > 25 %
    println!(
        "\n| mesh | hull overfill | decomposition (hull_overfill 0.25, resolution 64): pieces, overfill, time |"
    );
    println!("|---|---|---|");
    let decompose = ShapeSettings {
        mesh_mode: MeshMode::Decompose,
        ..ShapeSettings::default()
    };
    let mut seen = std::collections::BTreeSet::new();
    for urdf in [
        "barrett_hand/bhand_model.urdf",
        "robotiq/robotiq_3f_articulated.urdf",
        "robotiq/robotiq_2f_85_xacro.urdf",
    ] {
        let model = HandModel::from_urdf_file(hands.join(urdf))?;
        let shapes = HandShapes::from_model_in(
            &model,
            &[],
            &ShapeSettings::default(),
            &PackagePath::from_env(),
        )?;
        for m in shapes.meshes() {
            if !seen.insert(m.path.clone()) {
                continue;
            }
            let scale = model.links()[m.link]
                .collisions
                .iter()
                .find_map(|c| match &c.geometry {
                    prefgrasp_kinematics::model::Geometry::Mesh { filename, scale }
                        if *filename == m.filename =>
                    {
                        Some(*scale)
                    }
                    _ => None,
                })
                .unwrap_or(prefgrasp_kinematics::Vector::ONE);
            let s = Instant::now();
            let d = prefgrasp_geometry::urdf_mesh::load_link_mesh(&m.path, scale, &decompose)?;
            let took = s.elapsed();
            let name = m
                .path
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default();
            let fmt = |o: Option<f64>| {
                o.map_or("open mesh".to_owned(), |o| format!("{:.1} %", 100.0 * o))
            };
            println!(
                "| {name} | {} | {} |",
                fmt(m.overfill),
                if d.decomposed {
                    format!("{} pieces, {}, {took:.1?}", d.pieces.len(), fmt(d.overfill))
                } else {
                    "kept as the hull".to_owned()
                }
            );
        }
    }
    Ok(())
}
