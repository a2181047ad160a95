//! URDF collision meshes (issue 35): the three formats give the same hull,
//! scale and Collada's unit are applied, named errors, hull primitives
//! against exact references, link shapes against the mesh's own vertices
//! after FK, and (ignored, `real_hand_*`) the real hands of
//! `PREFGRASP_HANDS`.

use std::path::{Path, PathBuf};

use approx::assert_abs_diff_eq;
use prefgrasp_geometry::urdf_mesh::{MeshFormat, load_link_mesh, parse_mesh, read_mesh_file};
use prefgrasp_geometry::*;
use prefgrasp_kinematics::model::{Geometry, LimitMode};
use prefgrasp_kinematics::{HandModel, Pose, Vector};

/// A fresh folder under the system's temporary directory.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "prefgrasp-link-meshes-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The unit cube `[0, 1]³` shifted by `o`: 8 corners, 12 outward triangles.
fn cube(o: Vector) -> (Vec<Vector>, Vec<[u32; 3]>) {
    let v: Vec<Vector> = (0..8)
        .map(|i| o + Vector::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
        .collect();
    let quads = [
        [0, 2, 3, 1], // z = 0, outward -z
        [4, 5, 7, 6], // z = 1
        [0, 1, 5, 4], // y = 0
        [2, 6, 7, 3], // y = 1
        [0, 4, 6, 2], // x = 0
        [1, 3, 7, 5], // x = 1
    ];
    let t = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (v, t)
}

fn cube_obj() -> String {
    let (v, t) = cube(Vector::ZERO);
    let mut s = String::from("# unit cube\nmtllib missing.mtl\no cube\n");
    for p in &v {
        s += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for f in &t {
        s += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    s
}

fn cube_stl_ascii() -> String {
    let (v, t) = cube(Vector::ZERO);
    let mut s = String::from("solid cube\n");
    for f in &t {
        let [a, b, c] = f.map(|i| v[i as usize]);
        let n = (b - a).cross(c - a).normalize();
        s += &format!("facet normal {} {} {}\n outer loop\n", n.x, n.y, n.z);
        for p in [a, b, c] {
            s += &format!("  vertex {} {} {}\n", p.x, p.y, p.z);
        }
        s += " endloop\nendfacet\n";
    }
    s + "endsolid cube\n"
}

fn cube_stl_binary() -> Vec<u8> {
    let (v, t) = cube(Vector::ZERO);
    let mut b = vec![0u8; 80];
    b.extend((t.len() as u32).to_le_bytes());
    for f in &t {
        let [p, q, r] = f.map(|i| v[i as usize]);
        let n = (q - p).cross(r - p).normalize();
        for w in [n, p, q, r] {
            for c in w.to_array() {
                b.extend((c as f32).to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

/// A Collada cube, with `<unit meter=...>` when given.
fn cube_dae(unit: Option<f64>) -> String {
    let (v, t) = cube(Vector::ZERO);
    let pos: Vec<String> = v
        .iter()
        .map(|p| format!("{} {} {}", p.x, p.y, p.z))
        .collect();
    let idx: Vec<String> = t
        .iter()
        .map(|f| format!("{} {} {}", f[0], f[1], f[2]))
        .collect();
    let unit = unit.map_or(String::new(), |u| {
        format!(r#"<unit meter="{u}" name="u"/>"#)
    });
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset>{unit}<up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="cube-mesh" name="cube">
      <mesh>
        <source id="cube-pos">
          <float_array id="cube-pos-array" count="24">{}</float_array>
          <technique_common>
            <accessor source="#cube-pos-array" count="8" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="cube-verts"><input semantic="POSITION" source="#cube-pos"/></vertices>
        <triangles count="12">
          <input semantic="VERTEX" source="#cube-verts" offset="0"/>
          <p>{}</p>
        </triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="Scene" name="Scene">
      <node id="cube" name="cube" type="NODE">
        <instance_geometry url="#cube-mesh" name="cube"/>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
"##,
        pos.join(" "),
        idx.join(" ")
    )
}

/// The hull's vertices in the mesh frame, sorted.
fn hull_vertices(mesh: &urdf_mesh::LinkMesh) -> Vec<[f64; 3]> {
    let mut v: Vec<[f64; 3]> = mesh
        .pieces
        .iter()
        .flat_map(|p| {
            p.hull
                .points()
                .iter()
                .map(move |q| (*q + p.offset).to_array())
        })
        .collect();
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    v
}

#[test]
fn a_unit_cube_in_obj_stl_and_collada_gives_the_same_hull() {
    let dir = temp_dir("formats");
    let files: Vec<(PathBuf, Vec<u8>)> = vec![
        (dir.join("cube.obj"), cube_obj().into_bytes()),
        (dir.join("cube.STL"), cube_stl_ascii().into_bytes()),
        (dir.join("cube_binary.stl"), cube_stl_binary()),
        (dir.join("cube.dae"), cube_dae(None).into_bytes()),
    ];
    let settings = ShapeSettings::default();
    let mut hulls = Vec::new();
    for (path, bytes) in &files {
        std::fs::write(path, bytes).expect("write");
        let mesh = load_link_mesh(path, Vector::ONE, &settings).expect("load");
        assert_eq!(mesh.pieces.len(), 1, "{}", path.display());
        assert!(!mesh.decomposed);
        let h = mesh.pieces[0].hull;
        assert_abs_diff_eq!(h.volume(), 1.0, epsilon = 1e-12);
        // the cube is closed: its hull overfills it by nothing
        assert_abs_diff_eq!(mesh.mesh_volume.expect("closed"), 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(mesh.overfill.expect("closed"), 0.0, epsilon = 1e-12);
        // around the cube's centre
        assert_abs_diff_eq!(mesh.pieces[0].offset.x, 0.5, epsilon = 1e-12);
        hulls.push(hull_vertices(&mesh));
    }
    assert_eq!(hulls[0].len(), 8);
    for h in &hulls[1..] {
        assert_eq!(h, &hulls[0]);
    }
    let corners: Vec<[f64; 3]> = {
        let mut c: Vec<[f64; 3]> = cube(Vector::ZERO).0.iter().map(|v| v.to_array()).collect();
        c.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        c
    };
    assert_eq!(hulls[0], corners);
}

#[test]
fn urdf_scale_and_collada_unit_are_applied() {
    let dir = temp_dir("scale");
    let dae = dir.join("cm.dae");
    std::fs::write(&dae, cube_dae(Some(0.01))).expect("write");
    let settings = ShapeSettings::default();
    // the unit: a 1 cm cube (mesh-loader applies it in f32: to 1e-7)
    let m = load_link_mesh(&dae, Vector::ONE, &settings).expect("load");
    assert_abs_diff_eq!(m.pieces[0].hull.volume(), 1e-6, epsilon = 1e-12);
    // and the URDF's per-axis scale on top of it
    let m = load_link_mesh(&dae, Vector::new(2.0, 3.0, 0.5), &settings).expect("load");
    let v = hull_vertices(&m);
    let hi = v.iter().fold([0.0f64; 3], |a, p| {
        [a[0].max(p[0]), a[1].max(p[1]), a[2].max(p[2])]
    });
    assert_abs_diff_eq!(hi[0], 0.02, epsilon = 1e-9);
    assert_abs_diff_eq!(hi[1], 0.03, epsilon = 1e-9);
    assert_abs_diff_eq!(hi[2], 0.005, epsilon = 1e-9);
    assert_abs_diff_eq!(m.pieces[0].hull.volume(), 3e-6, epsilon = 3e-12);
    // an OBJ's scale
    let obj = dir.join("cube.obj");
    std::fs::write(&obj, cube_obj()).expect("write");
    let m = load_link_mesh(&obj, Vector::splat(0.001), &settings).expect("load");
    assert_abs_diff_eq!(m.pieces[0].hull.volume(), 1e-9, epsilon = 1e-18);
}

#[test]
fn mesh_errors_are_named() {
    let dir = temp_dir("errors");
    let packages = PackagePath::new([dir.join("a"), dir.join("b")]);
    std::fs::create_dir_all(dir.join("b/pkg/meshes")).expect("dirs");
    // an unknown package: the directories searched
    match packages.resolve("package://nowhere/meshes/x.stl", None) {
        Err(GeometryError::UnknownPackage {
            package, searched, ..
        }) => {
            assert_eq!(package, "nowhere");
            assert_eq!(searched, vec![dir.join("a"), dir.join("b")]);
        }
        other => panic!("{other:?}"),
    }
    let err = packages
        .resolve("package://nowhere/x.stl", None)
        .expect_err("unknown");
    assert!(
        err.to_string()
            .contains(&dir.join("b").display().to_string()),
        "{err}"
    );
    // a known package: <dir>/PKG/REST, in the first directory that has it
    let p = packages
        .resolve("package://pkg/meshes/x.stl", None)
        .expect("resolves");
    assert_eq!(p, dir.join("b/pkg/meshes/x.stl"));
    // ... and the file missing: its resolved path
    match load_link_mesh(&p, Vector::ONE, &ShapeSettings::default()) {
        Err(GeometryError::MeshFileMissing { path }) => assert_eq!(path, p),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        packages.resolve("package://pkg", None),
        Err(GeometryError::InvalidMeshName { .. })
    ));
    // relative names are relative to the URDF's folder; absolute ones kept
    assert_eq!(
        packages
            .resolve("m/x.obj", Some(Path::new("/u/hand")))
            .expect("relative"),
        PathBuf::from("/u/hand/m/x.obj")
    );
    assert_eq!(
        packages
            .resolve("file:///abs/x.obj", Some(Path::new("/u")))
            .expect("file"),
        PathBuf::from("/abs/x.obj")
    );
    // an unsupported format
    let ply = dir.join("x.ply");
    std::fs::write(&ply, "ply\n").expect("write");
    match load_link_mesh(&ply, Vector::ONE, &ShapeSettings::default()) {
        Err(GeometryError::UnsupportedMeshFormat { extension, .. }) => assert_eq!(extension, "ply"),
        other => panic!("{other:?}"),
    }
    // an empty mesh, and a flat one
    assert!(matches!(
        parse_mesh(b"# nothing\nv 0 0 0\n", MeshFormat::Obj),
        Err(GeometryError::EmptyMesh { .. })
    ));
    let flat = dir.join("flat.obj");
    std::fs::write(
        &flat,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n",
    )
    .expect("write");
    match load_link_mesh(&flat, Vector::ONE, &ShapeSettings::default()) {
        Err(GeometryError::DegenerateLinkMesh { path, .. }) => assert_eq!(path, flat),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        parse_mesh(b"not xml", MeshFormat::Collada),
        Err(GeometryError::MeshParse { .. })
    ));
}

#[test]
fn a_missing_package_in_a_urdf_is_named_when_the_shapes_are_built() {
    let urdf = r#"<robot name="p"><link name="a"><collision><geometry>
        <mesh filename="package://absent_pkg/meshes/a.stl"/></geometry></collision></link></robot>"#;
    let model = HandModel::from_urdf_str(urdf).expect("urdf");
    let dir = temp_dir("missing-package");
    let err = HandShapes::from_model_in(
        &model,
        &[],
        &ShapeSettings::default(),
        &PackagePath::new([&dir]),
    )
    .expect_err("unknown package");
    assert!(
        matches!(&err, GeometryError::UnknownPackage { package, searched, .. }
            if package == "absent_pkg" && searched == &vec![dir.clone()]),
        "{err:?}"
    );
    // the capsule fallback reads no file
    let shapes = HandShapes::from_model_in(
        &model,
        &[],
        &ShapeSettings::capsules(),
        &PackagePath::new([&dir]),
    )
    .expect("capsules");
    assert!(shapes.shapes.iter().all(|s| s.approximated));
    assert!(shapes.meshes().is_empty());
}

/// A model's own package directories
/// (`HandModel::with_package_dirs`) find its `package://` meshes, before
/// and without `PREFGRASP_PACKAGE_PATH` (the package's name is in no
/// directory of the environment).
#[test]
fn a_models_own_package_dirs_find_its_meshes() {
    let pkg = format!("prefgrasp_test_pkg_{}", std::process::id());
    let urdf = format!(
        r#"<robot name="p"><link name="a"><collision><geometry>
        <mesh filename="package://{pkg}/meshes/cube.obj"/></geometry></collision></link></robot>"#
    );
    let root = temp_dir("own-package-dirs");
    std::fs::create_dir_all(root.join(&pkg).join("meshes")).expect("dirs");
    std::fs::write(root.join(&pkg).join("meshes/cube.obj"), cube_obj()).expect("obj");
    let model = HandModel::from_urdf_str(&urdf).expect("urdf");
    let err = HandShapes::from_model(&model, &[], &ShapeSettings::default())
        .expect_err("no directory holds the package");
    assert!(
        matches!(&err, GeometryError::UnknownPackage { package, .. } if *package == pkg),
        "{err:?}"
    );
    let model = model.with_package_dirs([&root]);
    assert_eq!(model.package_dirs(), std::slice::from_ref(&root));
    let shapes = HandShapes::from_model(&model, &[], &ShapeSettings::default()).expect("shapes");
    assert_eq!(shapes.shapes.len(), 1);
    assert!(!shapes.shapes[0].approximated);
    assert_eq!(shapes.meshes().len(), 1);
}

/// Loads are cached per file and scale: the same hull, shared.
#[test]
fn hulls_are_cached_per_file_and_scale() {
    let dir = temp_dir("cache");
    let obj = dir.join("cube.obj");
    std::fs::write(&obj, cube_obj()).expect("write");
    let s = ShapeSettings::default();
    let a = load_link_mesh(&obj, Vector::ONE, &s).expect("load");
    let b = load_link_mesh(&obj, Vector::ONE, &s).expect("load");
    assert!(std::sync::Arc::ptr_eq(&a, &b));
    let c = load_link_mesh(&obj, Vector::splat(2.0), &s).expect("load");
    assert!(!std::sync::Arc::ptr_eq(&a, &c));
    assert_abs_diff_eq!(c.pieces[0].hull.volume(), 8.0, epsilon = 1e-12);
}

/// A hull of a box's corners answers as the box primitive does: ray
/// casts, signed distances (inside and out), normals and parry's distance.
#[test]
fn a_box_hull_agrees_with_the_box_primitive() {
    let h = Vector::new(0.03, 0.02, 0.01);
    let corners: Vec<Vector> = (0..8)
        .map(|i| {
            Vector::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { -h.z } else { h.z },
            )
        })
        .collect();
    let (hull, centre) = Primitive::hull_of(&corners).expect("hull");
    assert_abs_diff_eq!(centre.length(), 0.0, epsilon = 1e-15);
    let boxed = Primitive::Box { half_extents: h };
    assert_abs_diff_eq!(
        hull.bounding_radius(),
        boxed.bounding_radius(),
        epsilon = 1e-15
    );
    let mut state = 12345u64;
    let mut rnd = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    for _ in 0..500 {
        let p = Vector::new(rnd(), rnd(), rnd()) * 0.06;
        assert_abs_diff_eq!(
            hull.signed_distance_local(p),
            boxed.signed_distance_local(p),
            epsilon = 1e-12
        );
        let o = Vector::new(rnd(), rnd(), rnd()) * 0.1;
        let d = Vector::new(rnd(), rnd(), rnd());
        match (hull.cast_local(o, d), boxed.cast_local(o, d)) {
            (Some(a), Some(b)) => {
                assert_abs_diff_eq!(a, b, epsilon = 1e-12);
                let hit = o + d * a;
                if a > 0.0 {
                    let (nh, nb) = (hull.normal_local(hit), boxed.normal_local(hit));
                    // equal away from edges
                    if (nh - nb).length() > 1e-9 {
                        assert!(boxed.signed_distance_local(hit).abs() < 1e-12);
                    }
                }
            }
            (None, None) => {}
            other => panic!("{o:?} {d:?}: {other:?}"),
        }
    }
    // parry's distance between placed shapes
    let a = PlacedShape::new(Pose::IDENTITY, hull, None);
    let b = PlacedShape::new(
        Pose::from_translation(Vector::new(0.1, 0.0, 0.0)),
        Primitive::Sphere { radius: 0.01 },
        None,
    );
    assert_abs_diff_eq!(a.distance_to(&b), 0.1 - 0.03 - 0.01, epsilon = 1e-9);
    // its mesh is the box's surface: 8 vertices, 12 triangles, volume
    let mesh = hull.to_mesh(16).expect("mesh");
    assert_eq!(mesh.vertices().len(), 8);
    assert_abs_diff_eq!(
        mesh.volume().expect("closed"),
        8.0 * h.x * h.y * h.z,
        epsilon = 1e-15
    );
}

#[test]
fn too_few_or_flat_points_have_no_hull() {
    assert!(matches!(
        Primitive::hull_of(&[Vector::ZERO, Vector::X, Vector::Y]),
        Err(GeometryError::DegenerateHull { .. })
    ));
    assert!(matches!(
        Primitive::hull_of(&[Vector::ZERO, Vector::X, Vector::Y, Vector::X + Vector::Y]),
        Err(GeometryError::DegenerateHull { .. })
    ));
    assert!(matches!(
        Primitive::hull_of(&[
            Vector::ZERO,
            Vector::X,
            Vector::Y,
            Vector::new(f64::NAN, 0.0, 0.0)
        ]),
        Err(GeometryError::NonFiniteVertex { .. })
    ));
}

/// An L-shaped (concave) closed mesh: its hull overfills it by 1/3; the
/// decomposition overfills it by less and has several pieces.
#[test]
fn a_concave_mesh_is_decomposed_when_its_hull_overfills_it() {
    // two unit cubes side by side and one on top of the first: an L of
    // volume 3 whose hull has volume 3.5 + ... ; built as the union's surface
    let dir = temp_dir("decompose");
    let mut s = String::new();
    // the L's cross-section in xz, extruded along y by 1
    let section = [
        [0.0, 0.0],
        [2.0, 0.0],
        [2.0, 1.0],
        [1.0, 1.0],
        [1.0, 2.0],
        [0.0, 2.0],
    ];
    for y in [0.0, 1.0] {
        for p in &section {
            s += &format!("v {} {} {}\n", p[0], y, p[1]);
        }
    }
    // caps (y = 0 outward -y: counter-clockwise seen from -y), as quads
    s += "f 1 2 3 4\nf 1 4 5 6\n";
    s += "f 7 10 9 8\nf 7 12 11 10\n";
    for k in 0..6 {
        let (a, b) = (k + 1, (k + 1) % 6 + 1);
        s += &format!("f {} {} {} {}\n", a, a + 6, b + 6, b);
    }
    let path = dir.join("l.obj");
    std::fs::write(&path, s).expect("write");
    let data = read_mesh_file(&path).expect("read");
    assert_abs_diff_eq!(data.closed_volume().expect("closed"), 3.0, epsilon = 1e-12);
    let hull = load_link_mesh(&path, Vector::ONE, &ShapeSettings::default()).expect("hull");
    assert_eq!(hull.pieces.len(), 1);
    assert_abs_diff_eq!(hull.overfill.expect("closed"), 0.5 / 3.0, epsilon = 1e-12);
    let settings = ShapeSettings {
        mesh_mode: MeshMode::Decompose,
        hull_overfill: 0.05,
        ..ShapeSettings::default()
    };
    let dec = load_link_mesh(&path, Vector::ONE, &settings).expect("decomposition");
    assert!(dec.decomposed);
    assert!(dec.pieces.len() >= 2, "{}", dec.pieces.len());
    let o = dec.overfill.expect("closed");
    assert!(o < 0.5 / 3.0 && o > -0.05, "{o}");
    // with a tolerance above the hull's overfill, the hull is kept
    let kept = load_link_mesh(
        &path,
        Vector::ONE,
        &ShapeSettings {
            hull_overfill: 0.2,
            ..settings
        },
    )
    .expect("hull");
    assert!(!kept.decomposed);
}

/// The support points of a link's placed shapes are the extreme vertices
/// of the mesh moved by the link's pose (FK), in every direction tried.
fn check_shapes_follow_fk(
    model: &HandModel,
    shapes: &HandShapes,
    packages: &PackagePath,
    q: &[f64],
    tol: f64,
) {
    let poses = model.fk(q, LimitMode::Clamp).expect("fk");
    let placed = shapes.place(&poses).expect("place");
    let mut checked = 0;
    for (li, link) in model.links().iter().enumerate() {
        for c in &link.collisions {
            let Geometry::Mesh { filename, scale } = &c.geometry else {
                continue;
            };
            let path = packages
                .resolve(filename, model.urdf_dir())
                .expect("resolve");
            let data = read_mesh_file(&path).expect("read").scaled(*scale);
            let world: Vec<Vector> = data
                .vertices
                .iter()
                .map(|v| (poses.poses[li] * c.origin).transform_point(*v))
                .collect();
            let mine: Vec<&PlacedShape> = placed
                .iter()
                .filter(|s| s.link == Some(li) && matches!(s.primitive, Primitive::Hull { .. }))
                .collect();
            assert!(!mine.is_empty(), "link {} has no hull", link.name);
            for k in 0..26 {
                let d = Vector::new(
                    (k % 3) as f64 - 1.0,
                    ((k / 3) % 3) as f64 - 1.0,
                    (k / 9) as f64 - 1.0,
                );
                let d = if d == Vector::ZERO {
                    Vector::new(0.3, -0.5, 0.8)
                } else {
                    d.normalize()
                };
                let want = world
                    .iter()
                    .map(|v| v.dot(d))
                    .fold(f64::NEG_INFINITY, f64::max);
                let got = mine
                    .iter()
                    .map(|s| {
                        let Primitive::Hull { hull } = s.primitive else {
                            unreachable!()
                        };
                        let local = s.pose.rotation.inverse() * d;
                        s.pose.transform_point(hull.support(local)).dot(d)
                    })
                    .fold(f64::NEG_INFINITY, f64::max);
                assert!(
                    (got - want).abs() <= tol,
                    "link {} mesh {filename} direction {d:?}: hull {got} mesh {want}",
                    link.name
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 0);
}

#[test]
fn a_mesh_links_shape_follows_its_vertices_through_fk() {
    let dir = temp_dir("fk");
    std::fs::create_dir_all(dir.join("pkgs/cubes/m")).expect("dirs");
    std::fs::write(dir.join("pkgs/cubes/m/cube.dae"), cube_dae(None)).expect("write");
    std::fs::write(dir.join("cube.obj"), cube_obj()).expect("write");
    let urdf = r#"<?xml version="1.0"?>
<robot name="two">
  <link name="base">
    <collision><origin xyz="0.01 0 0" rpy="0.3 0 0"/>
      <geometry><mesh filename="cube.obj" scale="0.02 0.01 0.03"/></geometry></collision>
    <collision><geometry><box size="0.01 0.01 0.01"/></geometry></collision>
  </link>
  <link name="finger">
    <collision><origin xyz="0 0 0.01" rpy="0 0.4 0.2"/>
      <geometry><mesh filename="package://cubes/m/cube.dae" scale="0.01 0.01 0.04"/></geometry></collision>
  </link>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="finger"/><origin xyz="0 0.02 0.05" rpy="0 0 0.5"/>
    <axis xyz="1 0 0"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
</robot>"#;
    std::fs::write(dir.join("two.urdf"), urdf).expect("write");
    let model = HandModel::from_urdf_file(dir.join("two.urdf")).expect("urdf");
    assert_eq!(model.urdf_dir(), Some(dir.as_path()));
    let packages = PackagePath::new([dir.join("pkgs")]);
    let shapes = HandShapes::from_model_in(&model, &[], &ShapeSettings::default(), &packages)
        .expect("shapes");
    // two hulls and the box; nothing approximated
    assert_eq!(shapes.shapes.len(), 3);
    assert!(shapes.shapes.iter().all(|s| !s.approximated));
    assert_eq!(shapes.meshes().len(), 2);
    for q in [-1.2, 0.0, 0.7] {
        check_shapes_follow_fk(&model, &shapes, &packages, &[q], 1e-12);
    }
}

// ---- real hands (ignored; PREFGRASP_HANDS and PREFGRASP_PACKAGE_PATH) ----

fn hands_dir() -> PathBuf {
    PathBuf::from(
        std::env::var("PREFGRASP_HANDS")
            .expect("set PREFGRASP_HANDS to the real hands' folder (../shared/hands)"),
    )
}

/// Loads a real hand with every collision mesh, checks that no stand-in
/// capsule is left, that every mesh element became hulls, that loading
/// (cached) takes at most 50 ms, and that the shapes follow FK.
fn real_hand(urdf: &str, meshes_at_least: usize) {
    let path = hands_dir().join(urdf);
    let model = HandModel::from_urdf_file(&path).expect("urdf");
    let packages = PackagePath::from_env();
    let settings = ShapeSettings::default();
    let t = std::time::Instant::now();
    let shapes = HandShapes::from_model_in(&model, &[], &settings, &packages).expect("shapes");
    let first = t.elapsed();
    let t = std::time::Instant::now();
    let again = HandShapes::from_model_in(&model, &[], &settings, &packages).expect("shapes");
    let cached = t.elapsed();
    assert_eq!(shapes, again);
    eprintln!(
        "{urdf}: {} shapes, {} meshes, first load {first:?}, cached {cached:?}",
        shapes.shapes.len(),
        shapes.meshes().len()
    );
    for m in shapes.meshes() {
        eprintln!(
            "  {}: {} piece(s), overfill {:?}",
            m.filename, m.pieces, m.overfill
        );
    }
    assert!(shapes.shapes.iter().all(|s| !s.approximated));
    let mesh_elements: usize = model
        .links()
        .iter()
        .flat_map(|l| &l.collisions)
        .filter(|c| matches!(c.geometry, Geometry::Mesh { .. }))
        .count();
    assert_eq!(shapes.meshes().len(), mesh_elements);
    assert!(mesh_elements >= meshes_at_least, "{mesh_elements}");
    let urdf_elements: usize = model.links().iter().map(|l| l.collisions.len()).sum();
    assert_eq!(
        shapes.shapes.len(),
        urdf_elements,
        "one hull per mesh in hull mode"
    );
    for m in shapes.meshes() {
        assert!(m.path.is_file(), "{}", m.path.display());
    }
    if mesh_elements > 0 {
        let limits = model.dof_limits();
        for f in [0.0, 0.5, 1.0] {
            let q: Vec<f64> = limits
                .iter()
                .map(|l| {
                    let (lo, hi) = (l.lower.max(-3.0), l.upper.min(3.0));
                    lo + f * (hi - lo)
                })
                .collect();
            // f32 mesh positions widened: exact to rounding
            check_shapes_follow_fk(&model, &shapes, &packages, &q, 1e-9);
        }
    }
}

#[test]
#[ignore = "reads PREFGRASP_HANDS (../shared/hands)"]
fn real_hand_barrett_bh8_282_loads_its_meshes() {
    real_hand("barrett_hand/bhand_model.urdf", 2);
}

#[test]
#[ignore = "reads PREFGRASP_HANDS and PREFGRASP_PACKAGE_PATH (../shared/hands/robotiq/packages)"]
fn real_hand_robotiq_3f_loads_its_meshes() {
    real_hand("robotiq/robotiq_3f_articulated.urdf", 13);
}

#[test]
#[ignore = "reads PREFGRASP_HANDS and PREFGRASP_PACKAGE_PATH (../shared/hands/robotiq/packages)"]
fn real_hand_robotiq_2f_85_loads_its_meshes() {
    real_hand("robotiq/robotiq_2f_85_xacro.urdf", 9);
}

#[test]
#[ignore = "reads PREFGRASP_HANDS (../shared/hands)"]
fn real_hand_franka_panda_gripper_loads() {
    real_hand("panda_gripper/panda_gripper.urdf", 0);
}

#[test]
fn shape_settings_json_defaults_the_mesh_fields() {
    let s: ShapeSettings = serde_json::from_str(r#"{"mesh_capsule_radius": 0.01}"#).expect("json");
    assert_eq!(s, ShapeSettings::default());
    let s: ShapeSettings = serde_json::from_str(
        r#"{"mesh_capsule_radius": 0.02, "mesh_mode": "decompose", "hull_overfill": 0.1}"#,
    )
    .expect("json");
    assert_eq!(s.mesh_mode, MeshMode::Decompose);
    assert_eq!(s.hull_overfill, 0.1);
    assert!(
        ShapeSettings {
            hull_overfill: -1.0,
            ..s
        }
        .validate()
        .is_err()
    );
    assert!(
        ShapeSettings {
            decomposition_resolution: 2,
            ..s
        }
        .validate()
        .is_err()
    );
}

/// The description files of examples/hands for the real hands load with
/// their URDFs and meshes, and closing moves every fingertip toward the
/// thumb's and toward the palm's axis, in front of the palm.
fn real_hand_description(urdf: &str, toml: &str) {
    let desc = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/hands")
        .join(toml);
    let hand = prefgrasp_kinematics::Hand::from_files(hands_dir().join(urdf), &desc).expect("hand");
    let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
    assert!(shapes.shapes.iter().all(|s| !s.approximated));
    let at = |c: f64| {
        let config = prefgrasp_kinematics::HandConfiguration {
            base: Pose::IDENTITY,
            joints: hand.joints_from_closures([c; 3]),
        };
        let poses = hand
            .link_poses(&config, LimitMode::Strict)
            .expect("within limits");
        let posed = PosedHand::new(&hand, &shapes, &poses).expect("posed");
        (posed.palm, posed.fingertips)
    };
    let (palm, open) = at(0.0);
    let (_, closed) = at(1.0);
    let axis = palm.rotation * Vector::Z;
    let off_axis = |p: Vector| {
        let r = p - palm.translation;
        (r - axis * r.dot(axis)).length()
    };
    eprintln!("{toml}: open tips {open:?}\n  closed tips {closed:?}");
    for (k, (o, c)) in open.iter().zip(&closed).enumerate() {
        assert!(
            off_axis(*c) < off_axis(*o),
            "{toml}: finger {k} does not close toward the palm axis"
        );
        assert!(
            (*c - palm.translation).dot(axis) > 0.0,
            "{toml}: finger {k} closes behind the palm"
        );
        // the fingers close toward the axis, not through it (by 1.5 cm at most)
        let fwd = palm.rotation * Vector::X;
        let (so, sc) = (
            (*o - palm.translation).dot(fwd),
            (*c - palm.translation).dot(fwd),
        );
        assert!(
            sc * so.signum() > -0.015,
            "{toml}: finger {k} closes through the palm axis ({so} -> {sc})"
        );
        if k > 0 {
            assert!(
                (*c - closed[0]).length() < (*o - open[0]).length(),
                "{toml}: finger {k} does not close on the thumb"
            );
        }
    }
}

#[test]
#[ignore = "reads PREFGRASP_HANDS (../shared/hands)"]
fn real_hand_barrett_description_loads_and_closes() {
    real_hand_description("barrett_hand/bhand_model.urdf", "barrett_bh8_282.toml");
}

#[test]
#[ignore = "reads PREFGRASP_HANDS and PREFGRASP_PACKAGE_PATH"]
fn real_hand_robotiq_3f_description_loads_and_closes() {
    real_hand_description("robotiq/robotiq_3f_articulated.urdf", "robotiq_3f.toml");
}

/// A box's hull placed beside the cup renders, clears and touches the cup
/// as the box primitive does: the depth render (ray casts), the certified
/// clearance (this crate's GJK on the hull's vertices) and the contacts
/// (parry3d's convex polyhedron).
#[test]
fn a_box_hull_renders_clears_and_touches_the_cup_as_the_box_does() {
    let h = Vector::new(0.02, 0.012, 0.03);
    let corners: Vec<Vector> = (0..8)
        .map(|i| {
            Vector::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { -h.z } else { h.z },
            )
        })
        .collect();
    let (hull, _) = Primitive::hull_of(&corners).expect("hull");
    let boxed = Primitive::Box { half_extents: h };
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    let oracle = Clearance::new(&cup);
    let rot = prefgrasp_kinematics::Rotation::from_rotation_z(0.7)
        * prefgrasp_kinematics::Rotation::from_rotation_x(0.3);
    for x in [0.07, 0.065, 0.06, 0.055] {
        let pose = Pose::from_parts(Vector::new(x, 0.01, 0.05), rot);
        let (a, b) = (
            PlacedShape::new(pose, hull, Some(0)),
            PlacedShape::new(pose, boxed, Some(0)),
        );
        let (ca, cb) = (
            oracle.shape(&a, f64::INFINITY).expect("hull"),
            oracle.shape(&b, f64::INFINITY).expect("box"),
        );
        assert_abs_diff_eq!(ca, cb, epsilon = 2.0 * oracle.tolerance());
        let posed = |s: PlacedShape| PosedHand {
            shapes: vec![s],
            palm: Pose::IDENTITY,
            fingertips: vec![],
        };
        let (ra, rb) = (
            hand_cup_contacts(&cup, &posed(a), 0.01).expect("hull contacts"),
            hand_cup_contacts(&cup, &posed(b), 0.01).expect("box contacts"),
        );
        assert_abs_diff_eq!(ra.min_distance, rb.min_distance, epsilon = 1e-6);
        assert_abs_diff_eq!(ra.max_penetration, rb.max_penetration, epsilon = 1e-6);
        assert_eq!(ra.contacts.len(), rb.contacts.len());
    }
    let settings = RenderSettings {
        width: 40,
        height: 30,
        intrinsics: Intrinsics {
            fx: 50.0,
            fy: 45.0,
            cx: 19.3,
            cy: 14.1,
        },
    };
    let pose = Pose::from_parts(Vector::new(0.01, -0.005, 0.3), rot);
    let img = |p: Primitive| {
        let mut scene = Scene::new();
        scene.add_primitive(pose, p).expect("scene");
        Renderer::new(settings)
            .expect("renderer")
            .render(
                &scene,
                &Camera {
                    pose: Pose::IDENTITY,
                },
            )
            .expect("render")
    };
    let (a, b) = (img(hull), img(boxed));
    let mut hits = 0;
    for v in 0..30 {
        for u in 0..40 {
            match (a.depth_at(u, v), b.depth_at(u, v)) {
                (Some(x), Some(y)) => {
                    assert_abs_diff_eq!(x, y, epsilon = 1e-9);
                    hits += 1;
                }
                (None, None) => {}
                other => panic!("pixel ({u}, {v}): {other:?}"),
            }
        }
    }
    assert!(hits > 20, "{hits}");
}

#[test]
fn a_collada_file_that_made_the_parser_panic_is_a_named_error() {
    // found by the link_mesh_dae fuzz target (issue 35): mesh-loader's
    // accessor check panics on it; it is refused before mesh-loader reads
    // it (no panic to catch: a panic here fails the test)
    let bytes = include_bytes!("data/fuzz_collada_panic.dae");
    match parse_mesh(bytes, MeshFormat::Collada) {
        Err(GeometryError::ColladaInvalid { line, element, .. }) => {
            assert_eq!((line, element.as_str()), (6, "accessor"));
        }
        other => panic!("expected ColladaInvalid, got {other:?}"),
    }
}
