//! Mesh objects loaded from OBJ, STL and triangle lists (issue 19): hand-worked
//! areas, volumes, distances and ray hits of a unit cube and a corner
//! tetrahedron, and the named errors of bad input.

use approx::assert_abs_diff_eq;
use prefgrasp_geometry::{GeometryError, MeshObject, MeshSettings};
use prefgrasp_kinematics::Vector;
use proptest::prelude::*;

const TOL: f64 = 1e-9;

fn v(x: f64, y: f64, z: f64) -> Vector {
    Vector::new(x, y, z)
}

/// The corners of the cube [0, 1]³ (OBJ numbers them from 1).
fn cube_vertices() -> Vec<Vector> {
    vec![
        v(0.0, 0.0, 0.0),
        v(1.0, 0.0, 0.0),
        v(1.0, 1.0, 0.0),
        v(0.0, 1.0, 0.0),
        v(0.0, 0.0, 1.0),
        v(1.0, 0.0, 1.0),
        v(1.0, 1.0, 1.0),
        v(0.0, 1.0, 1.0),
    ]
}

/// The cube's faces, counter-clockwise seen from outside (0-based):
/// bottom, top, front (y = 0), back, left (x = 0), right.
const CUBE_QUADS: [[u32; 4]; 6] = [
    [0, 3, 2, 1],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [2, 3, 7, 6],
    [0, 4, 7, 3],
    [1, 2, 6, 5],
];

fn cube_triangles() -> Vec<[u32; 3]> {
    CUBE_QUADS
        .iter()
        .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
        .collect()
}

/// The cube as OBJ text, six quads for tobj to triangulate.
const CUBE_OBJ: &str = "# unit cube
o cube
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 3 4 8 7
f 1 5 8 4
f 2 3 7 6
";

/// The cube with a normal per face: single-index mode makes 24 vertices
/// (one per corner of each face) that welding merges back into 8.
const CUBE_OBJ_NORMALS: &str = "v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
vn 0 0 -1
vn 0 0 1
vn 0 -1 0
vn 0 1 0
vn -1 0 0
vn 1 0 0
f 1//1 4//1 3//1 2//1
f 5//2 6//2 7//2 8//2
f 1//3 2//3 6//3 5//3
f 3//4 4//4 8//4 7//4
f 1//5 5//5 8//5 4//5
f 2//6 3//6 7//6 6//6
";

fn cube_corners() -> Vec<[Vector; 3]> {
    let vs = cube_vertices();
    cube_triangles()
        .iter()
        .map(|t| t.map(|i| vs[i as usize]))
        .collect()
}

fn ascii_stl(triangles: &[[Vector; 3]]) -> String {
    let mut s = String::from("solid cube\n");
    for t in triangles {
        s.push_str("  facet normal 0 0 0\n    outer loop\n");
        for p in t {
            s.push_str(&format!("      vertex {} {} {}\n", p.x, p.y, p.z));
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str("endsolid cube\n");
    s
}

fn binary_stl(triangles: &[[Vector; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in triangles {
        for _ in 0..3 {
            b.extend_from_slice(&0f32.to_le_bytes());
        }
        for p in t {
            for c in [p.x, p.y, p.z] {
                b.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

fn cube() -> MeshObject {
    MeshObject::from_triangles(cube_vertices(), cube_triangles(), &MeshSettings::default())
        .expect("the cube is valid")
}

/// The cube without its top face.
fn open_box() -> MeshObject {
    let mut t = cube_triangles();
    t.drain(2..4);
    MeshObject::from_triangles(cube_vertices(), t, &MeshSettings::default())
        .expect("the open box is valid")
}

/// Checks the hand-worked measures of the unit cube.
fn assert_unit_cube(m: &MeshObject) {
    assert_eq!(m.vertices().len(), 8);
    assert_eq!(m.triangles().len(), 12);
    assert!(m.is_closed());
    assert_abs_diff_eq!(m.area(), 6.0, epsilon = TOL);
    assert_abs_diff_eq!(m.volume().expect("closed"), 1.0, epsilon = TOL);
    let (lo, hi) = m.aabb();
    assert_eq!((lo, hi), (Vector::ZERO, Vector::ONE));
    let sd = |p| m.signed_distance(p).expect("closed");
    assert_abs_diff_eq!(sd(v(0.5, 0.5, 0.5)), -0.5, epsilon = TOL);
    assert_abs_diff_eq!(sd(v(2.0, 0.5, 0.5)), 1.0, epsilon = TOL);
    assert_abs_diff_eq!(sd(v(0.5, 0.5, 0.9)), -0.1, epsilon = TOL);
    for d in [0.1, 1.0, 2.5] {
        assert_abs_diff_eq!(
            sd(v(1.0 + d, 1.0 + d, 1.0 + d)),
            3f64.sqrt() * d,
            epsilon = TOL
        );
        assert_abs_diff_eq!(sd(v(-d, -d, -d)), 3f64.sqrt() * d, epsilon = TOL);
    }
    let t = m.cast_ray(v(-1.0, 0.5, 0.5), Vector::X).expect("hits");
    assert_abs_diff_eq!(t, 1.0, epsilon = TOL);
}

#[test]
fn cube_from_triangles_has_hand_worked_measures() {
    let m = cube();
    assert_unit_cube(&m);
    assert!(!m.flipped());
    assert_eq!(m.dropped(), 0);
}

#[test]
fn cube_from_obj_quads_is_triangulated() {
    let m = MeshObject::from_obj(CUBE_OBJ.as_bytes(), &MeshSettings::default()).expect("loads");
    assert_unit_cube(&m);
}

#[test]
fn obj_materials_are_not_read_and_objects_merge() {
    // Real exports name a material library; it is not opened. Two objects
    // (each half of the cube's faces) merge into one closed mesh.
    let obj = CUBE_OBJ
        .replace("o cube\n", "mtllib cube.mtl\no bottom_half\nusemtl red\n")
        .replace("f 3 4 8 7\n", "o top_half\nusemtl blue\nf 3 4 8 7\n");
    let m = MeshObject::from_obj(obj.as_bytes(), &MeshSettings::default()).expect("loads");
    assert_unit_cube(&m);
}

#[test]
fn cube_from_obj_with_normals_is_welded() {
    let welded =
        MeshObject::from_obj(CUBE_OBJ_NORMALS.as_bytes(), &MeshSettings::default()).expect("loads");
    assert_unit_cube(&welded);
    // Without welding, every face has its own four corners: 24 vertices, no
    // edge shared, not closed.
    let settings = MeshSettings {
        weld: 0.0,
        ..MeshSettings::default()
    };
    let apart = MeshObject::from_obj(CUBE_OBJ_NORMALS.as_bytes(), &settings).expect("loads");
    assert_eq!(apart.vertices().len(), 24);
    assert!(!apart.is_closed());
    assert_eq!(apart.volume(), None);
    assert_abs_diff_eq!(apart.area(), 6.0, epsilon = TOL);
}

#[test]
fn cube_from_ascii_stl() {
    let text = ascii_stl(&cube_corners());
    let m = MeshObject::from_stl(text.as_bytes(), &MeshSettings::default()).expect("loads");
    assert_unit_cube(&m);
}

#[test]
fn cube_from_binary_stl() {
    let bytes = binary_stl(&cube_corners());
    assert_eq!(bytes.len(), 84 + 12 * 50);
    let m = MeshObject::from_stl(&bytes, &MeshSettings::default()).expect("loads");
    assert_unit_cube(&m);
}

#[test]
fn load_chooses_the_format_by_extension_in_any_case() {
    let dir = std::env::temp_dir().join(format!("prefgrasp-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let obj = dir.join("cube.OBJ");
    let stl = dir.join("cube.Stl");
    std::fs::write(&obj, CUBE_OBJ).expect("write");
    std::fs::write(&stl, binary_stl(&cube_corners())).expect("write");
    let s = MeshSettings::default();
    assert_unit_cube(&MeshObject::load(&obj, &s).expect("obj"));
    assert_unit_cube(&MeshObject::load(&stl, &s).expect("stl"));
    let ply = dir.join("cube.ply");
    std::fs::write(&ply, CUBE_OBJ).expect("write");
    match MeshObject::load(&ply, &s) {
        Err(GeometryError::UnknownMeshFormat { extension, .. }) => assert_eq!(extension, "ply"),
        other => panic!("expected UnknownMeshFormat, got {other:?}"),
    }
    assert!(matches!(
        MeshObject::load(dir.join("cube"), &s),
        Err(GeometryError::UnknownMeshFormat { .. })
    ));
    assert!(matches!(
        MeshObject::load(dir.join("missing.obj"), &s),
        Err(GeometryError::MeshRead { .. })
    ));
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// The corner tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1), outward.
fn tetrahedron(settings: &MeshSettings) -> MeshObject {
    MeshObject::from_triangles(
        vec![
            v(0.0, 0.0, 0.0),
            v(1.0, 0.0, 0.0),
            v(0.0, 1.0, 0.0),
            v(0.0, 0.0, 1.0),
        ],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        settings,
    )
    .expect("the tetrahedron is valid")
}

#[test]
fn corner_tetrahedron_volume_and_area() {
    let m = tetrahedron(&MeshSettings::default());
    assert!(m.is_closed());
    assert_abs_diff_eq!(m.volume().expect("closed"), 1.0 / 6.0, epsilon = TOL);
    assert_abs_diff_eq!(m.area(), 1.5 + 3f64.sqrt() / 2.0, epsilon = TOL);
    // (1,1,1) projects onto the slanted face x + y + z = 1 at its centroid
    // (1/3,1/3,1/3), (3 - 1)/√3 away.
    let d = m.signed_distance(v(1.0, 1.0, 1.0)).expect("closed");
    assert_abs_diff_eq!(d, 2.0 / 3f64.sqrt(), epsilon = TOL);
    // The centroid (1/4, 1/4, 1/4) is 1/4 from the three axis faces and
    // |3/4 - 1|/√3 from the slanted one, the nearest.
    let d = m.signed_distance(v(0.25, 0.25, 0.25)).expect("closed");
    assert_abs_diff_eq!(d, -0.25 / 3f64.sqrt(), epsilon = TOL);
}

#[test]
fn scale_converts_millimetres_to_metres() {
    let mm = MeshSettings {
        scale: 0.001,
        ..MeshSettings::default()
    };
    let m = tetrahedron(&mm);
    assert_abs_diff_eq!(m.volume().expect("closed"), 1e-9 / 6.0, epsilon = 1e-18);
    assert_abs_diff_eq!(m.area(), 1e-6 * (1.5 + 3f64.sqrt() / 2.0), epsilon = 1e-15);
    let c = MeshObject::from_obj(CUBE_OBJ.as_bytes(), &mm).expect("loads");
    assert_abs_diff_eq!(c.area(), 6e-6, epsilon = 1e-15);
    assert_abs_diff_eq!(c.volume().expect("closed"), 1e-9, epsilon = 1e-18);
    assert_eq!(c.aabb().1, Vector::splat(0.001));
}

#[test]
fn inside_out_cube_is_flipped_to_positive_volume() {
    let inverted: Vec<[u32; 3]> = cube_triangles()
        .iter()
        .map(|&[a, b, c]| [a, c, b])
        .collect();
    let m = MeshObject::from_triangles(cube_vertices(), inverted, &MeshSettings::default())
        .expect("valid");
    assert!(m.flipped());
    assert_unit_cube(&m);
    assert_eq!(m.triangles()[0], [0, 3, 2]);
}

#[test]
fn open_box_has_no_volume_or_sign_but_distances() {
    let m = open_box();
    assert!(!m.is_closed());
    assert_eq!(m.volume(), None);
    assert_abs_diff_eq!(m.area(), 5.0, epsilon = TOL);
    assert!(matches!(
        m.signed_distance(v(0.5, 0.5, 0.5)),
        Err(GeometryError::MeshNotClosed { .. })
    ));
    // From the centre the nearest walls are all 0.5 away (the open top is
    // 0.5 away too, but it holds no surface: the rim is at √(0.25+0.25)).
    let (_, d) = m.closest_point(v(0.5, 0.5, 0.5));
    assert_abs_diff_eq!(d, 0.5, epsilon = TOL);
    // Above the open top, the nearest surface point is on the rim.
    let (p, d) = m.closest_point(v(0.5, 0.5, 1.5));
    assert_abs_diff_eq!(d, (0.25f64 + 0.25).sqrt(), epsilon = TOL);
    assert_abs_diff_eq!(p.z, 1.0, epsilon = TOL);
    // A ray down through the open top hits the bottom at t = 2.
    let t = m
        .cast_ray(v(0.5, 0.5, 2.0), -Vector::Z)
        .expect("hits the bottom");
    assert_abs_diff_eq!(t, 2.0, epsilon = TOL);
}

#[test]
fn closest_point_on_the_cube() {
    let m = cube();
    let (p, d) = m.closest_point(v(0.5, 0.5, 3.0));
    assert_abs_diff_eq!(d, 2.0, epsilon = TOL);
    assert_abs_diff_eq!((p - v(0.5, 0.5, 1.0)).length(), 0.0, epsilon = TOL);
    // Inside: the unsigned distance to the nearest face.
    let (_, d) = m.closest_point(v(0.2, 0.5, 0.5));
    assert_abs_diff_eq!(d, 0.2, epsilon = TOL);
    assert!(m.closest_point(v(f64::NAN, 0.0, 0.0)).1.is_nan());
    assert!(matches!(
        m.signed_distance(v(f64::INFINITY, 0.0, 0.0)),
        Err(GeometryError::NonFinitePoint { .. })
    ));
}

#[test]
fn rays_from_inside_and_missing() {
    let m = cube();
    // From the centre, the first surface hit is the face 0.5 away.
    let t = m.cast_ray(v(0.5, 0.5, 0.5), Vector::Y).expect("exits");
    assert_abs_diff_eq!(t, 0.5, epsilon = TOL);
    // t is in units of the direction.
    let t = m
        .cast_ray(v(-1.0, 0.5, 0.5), 2.0 * Vector::X)
        .expect("hits");
    assert_abs_diff_eq!(t, 0.5, epsilon = TOL);
    assert_eq!(m.cast_ray(v(-1.0, 0.5, 0.5), -Vector::X), None);
    assert_eq!(m.cast_ray(v(-1.0, 2.0, 0.5), Vector::X), None);
    assert_eq!(m.cast_ray(v(-1.0, 0.5, 0.5), Vector::ZERO), None);
}

#[test]
fn bounding_sphere_contains_the_cube() {
    let (c, r) = cube().bounding_sphere();
    assert_abs_diff_eq!((c - Vector::splat(0.5)).length(), 0.0, epsilon = TOL);
    assert_abs_diff_eq!(r, 3f64.sqrt() / 2.0, epsilon = TOL);
}

#[test]
fn zero_area_triangles_are_dropped() {
    let mut vs = cube_vertices();
    vs.push(v(0.5, 0.0, 0.0)); // on the edge from vertex 0 to vertex 1
    let mut t = cube_triangles();
    t.push([0, 8, 1]); // collinear
    t.push([2, 2, 5]); // repeated vertex
    let m = MeshObject::from_triangles(vs, t, &MeshSettings::default()).expect("valid");
    assert_eq!(m.dropped(), 2);
    // Vertex 8 only served a dropped triangle: it is gone.
    assert_unit_cube(&m);
}

#[test]
fn only_zero_area_triangles_is_an_error() {
    let vs = vec![v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0)];
    match MeshObject::from_triangles(vs, vec![[0, 1, 2], [1, 1, 2]], &MeshSettings::default()) {
        Err(GeometryError::DegenerateMesh { triangles }) => assert_eq!(triangles, 2),
        other => panic!("expected DegenerateMesh, got {other:?}"),
    }
    let obj = "v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\n";
    assert!(matches!(
        MeshObject::from_obj(obj.as_bytes(), &MeshSettings::default()),
        Err(GeometryError::DegenerateMesh { triangles: 1 })
    ));
}

#[test]
fn non_finite_vertices_are_named() {
    let s = MeshSettings::default();
    for word in ["nan", "NaN", "inf", "-inf", "1e400"] {
        let obj = format!("v 0 0 0\nv 1 0 0\n# comment\nv 0 {word} 0\nf 1 2 3\n");
        match MeshObject::from_obj(obj.as_bytes(), &s) {
            Err(GeometryError::NonFiniteVertex { vertex, line, .. }) => {
                assert_eq!((vertex, line), (2, Some(4)), "{word}");
            }
            other => panic!("{word}: expected NonFiniteVertex, got {other:?}"),
        }
    }
    let mut vs = cube_vertices();
    vs[5].z = f64::NAN;
    match MeshObject::from_triangles(vs, cube_triangles(), &s) {
        Err(GeometryError::NonFiniteVertex { vertex, line, .. }) => {
            assert_eq!((vertex, line), (5, None));
        }
        other => panic!("expected NonFiniteVertex, got {other:?}"),
    }
    // Finite in the file, infinite once scaled.
    let huge = MeshSettings { scale: 1e300, ..s };
    let vs = vec![v(0.0, 0.0, 0.0), v(1e10, 0.0, 0.0), v(0.0, 1.0, 0.0)];
    assert!(matches!(
        MeshObject::from_triangles(vs, vec![[0, 1, 2]], &huge),
        Err(GeometryError::NonFiniteVertex { vertex: 1, .. })
    ));
    let mut corners = cube_corners();
    corners[3][1].y = f32::INFINITY as f64;
    assert!(matches!(
        MeshObject::from_stl(&binary_stl(&corners), &s),
        Err(GeometryError::NonFiniteVertex { .. })
    ));
}

#[test]
fn triangle_index_out_of_range_is_named() {
    let mut t = cube_triangles();
    t[7] = [0, 1, 8];
    match MeshObject::from_triangles(cube_vertices(), t, &MeshSettings::default()) {
        Err(GeometryError::TriangleIndexOutOfRange {
            triangle,
            index,
            vertices,
        }) => assert_eq!((triangle, index, vertices), (7, 8, 8)),
        other => panic!("expected TriangleIndexOutOfRange, got {other:?}"),
    }
    // tobj rejects the face itself.
    assert!(matches!(
        MeshObject::from_obj(
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
            &MeshSettings::default()
        ),
        Err(GeometryError::MeshParse { format: "OBJ", .. })
    ));
}

#[test]
fn empty_inputs_are_named() {
    let s = MeshSettings::default();
    for bytes in [&b""[..], b"# nothing\n", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"] {
        assert!(matches!(
            MeshObject::from_obj(bytes, &s),
            Err(GeometryError::EmptyMesh { what: "OBJ data" })
        ));
    }
    for bytes in [&b""[..], b"solid empty\nendsolid empty\n"] {
        assert!(matches!(
            MeshObject::from_stl(bytes, &s),
            Err(GeometryError::EmptyMesh { what: "STL data" })
        ));
    }
    assert!(matches!(
        MeshObject::from_stl(&binary_stl(&[]), &s),
        Err(GeometryError::EmptyMesh { .. })
    ));
    assert!(matches!(
        MeshObject::from_triangles(cube_vertices(), vec![], &s),
        Err(GeometryError::EmptyMesh { .. })
    ));
}

#[test]
fn binary_bytes_as_obj_are_a_parse_error() {
    // Not UTF-8: the bytes of a binary STL, and arbitrary high bytes.
    let stl = binary_stl(&cube_corners());
    let mut noise: Vec<u8> = (0..=255u8).cycle().take(1000).collect();
    noise.reverse();
    for bytes in [&stl[..], &noise[..]] {
        match MeshObject::from_obj(bytes, &MeshSettings::default()) {
            Err(GeometryError::MeshParse { format, message }) => {
                assert_eq!(format, "OBJ");
                assert!(message.contains("UTF-8"), "{message}");
            }
            other => panic!("expected MeshParse, got {other:?}"),
        }
    }
}

#[test]
fn truncated_binary_stl_is_a_parse_error() {
    let bytes = binary_stl(&cube_corners());
    for len in [10, 83, 84 + 50 * 5 + 7, bytes.len() - 1] {
        match MeshObject::from_stl(&bytes[..len], &MeshSettings::default()) {
            Err(GeometryError::MeshParse { format, .. }) => assert_eq!(format, "STL"),
            other => panic!("{len} bytes: expected MeshParse, got {other:?}"),
        }
    }
    match MeshObject::from_stl(&bytes[..200], &MeshSettings::default()) {
        Err(GeometryError::MeshParse { message, .. }) => {
            assert!(message.contains("12 triangles"), "{message}");
        }
        other => panic!("expected MeshParse, got {other:?}"),
    }
}

#[test]
fn settings_are_validated_and_strict() {
    for (scale, weld, field) in [
        (0.0, 1e-9, "mesh.scale"),
        (-1.0, 1e-9, "mesh.scale"),
        (f64::NAN, 1e-9, "mesh.scale"),
        (1.0, -1e-9, "mesh.weld"),
        (1.0, f64::INFINITY, "mesh.weld"),
    ] {
        let s = MeshSettings { scale, weld };
        match s.validate() {
            Err(GeometryError::InvalidSetting { field: f, .. }) => assert_eq!(f, field),
            other => panic!("expected InvalidSetting, got {other:?}"),
        }
        assert!(matches!(
            MeshObject::from_obj(CUBE_OBJ.as_bytes(), &s),
            Err(GeometryError::InvalidSetting { .. })
        ));
    }
    let s: MeshSettings = serde_json::from_str(r#"{"scale": 0.001}"#).expect("parses");
    assert_eq!(
        s,
        MeshSettings {
            scale: 0.001,
            weld: 1e-9
        }
    );
    assert!(serde_json::from_str::<MeshSettings>(r#"{"scael": 0.001}"#).is_err());
}

/// The exact signed distance of the box [0, 1]³.
fn box_sdf(p: Vector) -> f64 {
    let q = (p - Vector::splat(0.5)).abs() - Vector::splat(0.5);
    q.max(Vector::ZERO).length() + q.max_element().min(0.0)
}

/// The first hit t >= 0 of `o + t d` with the surface of [0, 1]³ (slabs),
/// and how far the ray is from grazing (the length of the inside interval).
fn box_ray(o: Vector, d: Vector) -> Option<(f64, f64)> {
    let (mut enter, mut exit) = (f64::NEG_INFINITY, f64::INFINITY);
    for i in 0..3 {
        let (t0, t1) = ((0.0 - o[i]) / d[i], (1.0 - o[i]) / d[i]);
        enter = enter.max(t0.min(t1));
        exit = exit.min(t0.max(t1));
    }
    if exit < enter.max(0.0) {
        return None;
    }
    Some((if enter >= 0.0 { enter } else { exit }, exit - enter))
}

proptest! {
    #[test]
    fn cube_signed_distance_is_the_box_sdf(
        x in -2.0..3.0f64, y in -2.0..3.0f64, z in -2.0..3.0f64,
    ) {
        let p = v(x, y, z);
        let m = cube();
        let d = m.signed_distance(p).expect("closed");
        prop_assert!((d - box_sdf(p)).abs() <= TOL, "{p:?}: {d} vs {}", box_sdf(p));
        let (_, u) = m.closest_point(p);
        prop_assert!((u - box_sdf(p).abs()).abs() <= TOL);
    }

    #[test]
    fn cube_ray_cast_is_the_slab_intersection(
        x in -2.0..3.0f64, y in -2.0..3.0f64, z in -2.0..3.0f64,
        dx in -1.0..1.0f64, dy in -1.0..1.0f64, dz in -1.0..1.0f64,
    ) {
        let (o, d) = (v(x, y, z), v(dx, dy, dz));
        prop_assume!(d.abs().min_element() > 1e-6);
        let got = cube().cast_ray(o, d);
        match box_ray(o, d) {
            // A ray that only grazes an edge or a corner may go either way.
            Some((_, span)) if span < 1e-6 => {}
            Some((t, _)) => {
                let got = got.expect("the ray hits the box");
                prop_assert!((got - t).abs() <= TOL, "{o:?} {d:?}: {got} vs {t}");
            }
            None => {
                // Near misses within rounding of an edge may hit.
                if let Some(t) = got {
                    prop_assert!(box_sdf(o + t * d).abs() <= 1e-9, "{o:?} {d:?}: hit at {t}");
                }
            }
        }
    }
}

/// The cube [0, 1]³ and the cube [0.5, 1.5]³ as one mesh of two closed
/// components (the second inside-out when `invert_second`): their union.
fn two_cubes(invert_second: bool) -> MeshObject {
    let mut vs = cube_vertices();
    vs.extend(cube_vertices().iter().map(|p| *p + Vector::splat(0.5)));
    let mut t = cube_triangles();
    t.extend(cube_triangles().iter().map(|&[a, b, c]| {
        if invert_second {
            [a + 8, c + 8, b + 8]
        } else {
            [a + 8, b + 8, c + 8]
        }
    }));
    MeshObject::from_triangles(vs, t, &MeshSettings::default()).expect("valid")
}

#[test]
fn overlapping_cubes_are_their_union() {
    for invert in [false, true] {
        let m = two_cubes(invert);
        assert!(m.is_closed());
        assert_eq!(m.flipped(), invert);
        assert_eq!(m.component_count(), 2);
        // 1 + 1: the overlap [0.5, 1]³ (1/8) is counted once per cube.
        assert_abs_diff_eq!(m.volume().expect("closed"), 2.0, epsilon = TOL);
        assert_abs_diff_eq!(m.area(), 12.0, epsilon = TOL);
        let sd = |p| m.signed_distance(p).expect("closed");
        // In the overlap: 0.25 deep in each cube, so -0.25 (the union's
        // surface is farther: √(0.25² + 0.25²), the bound is on the safe side).
        let d = sd(v(0.75, 0.75, 0.75));
        assert_abs_diff_eq!(d, -0.25, epsilon = TOL);
        assert!(d < 0.0 && -d <= (0.125f64).sqrt());
        // Deeper in the second cube (0.4, face x = 0.5) than in the first
        // (0.1): the deeper part counts, whichever part comes first.
        assert_abs_diff_eq!(sd(v(0.9, 0.9, 0.9)), -0.4, epsilon = TOL);
        // Inside the first cube only, 0.05 from the second cube's embedded
        // face x = 0.5: 0.25 deep in the first cube (faces y = 1, z = 1), and
        // the union's surface is that far too (y = 1 is exposed for x < 0.5).
        // One pseudo-normal test would say +0.05 (outside).
        assert_abs_diff_eq!(sd(v(0.45, 0.75, 0.75)), -0.25, epsilon = TOL);
        // On the embedded face: material, negative.
        assert!(sd(v(0.5, 0.75, 0.75)) < -0.2);
        // Outside, exact: beyond the second cube's face x = 1.5 by 0.5.
        assert_abs_diff_eq!(sd(v(2.0, 0.75, 0.75)), 0.5, epsilon = TOL);
        // Nearest the first cube's edge x = 1, y = 0: √(0.2² + 0.3²) (the
        // second cube is 0.8 away).
        assert_abs_diff_eq!(sd(v(1.2, -0.3, 0.75)), 0.13f64.sqrt(), epsilon = TOL);
        // In the notch by the concave corner: the first cube's face x = 1 at
        // 0.2, the second cube's edge at √0.08.
        assert_abs_diff_eq!(sd(v(1.2, 0.3, 0.3)), 0.2, epsilon = TOL);
        // Closest points and rays see the whole mesh.
        let (_, d) = m.closest_point(v(0.45, 0.75, 0.75));
        assert_abs_diff_eq!(d, 0.05, epsilon = TOL);
        let t = m.cast_ray(v(-1.0, 0.75, 0.75), Vector::X).expect("hits");
        assert_abs_diff_eq!(t, 1.0, epsilon = TOL);
    }
}

#[test]
fn ray_normals_point_out_of_the_solid() {
    for m in [cube(), two_cubes(false), two_cubes(true)] {
        let (t, n) = m
            .cast_ray_normal(v(-1.0, 0.75, 0.75), Vector::X)
            .expect("hits");
        assert_abs_diff_eq!(t, 1.0, epsilon = TOL);
        assert_abs_diff_eq!((n - -Vector::X).length(), 0.0, epsilon = TOL);
        // From inside, the face hit still reports its outward side.
        let (t, n) = m
            .cast_ray_normal(v(0.25, 0.25, 0.25), -Vector::Z)
            .expect("hits");
        assert_abs_diff_eq!(t, 0.25, epsilon = TOL);
        assert_abs_diff_eq!((n - -Vector::Z).length(), 0.0, epsilon = TOL);
    }
    let (t, n) = two_cubes(true)
        .cast_ray_normal(v(3.0, 1.2, 1.2), -2.0 * Vector::X)
        .expect("hits");
    assert_abs_diff_eq!(t, 0.75, epsilon = TOL);
    assert_abs_diff_eq!((n - Vector::X).length(), 0.0, epsilon = TOL);
    assert_eq!(cube().cast_ray_normal(v(-1.0, 2.0, 0.5), Vector::X), None);
    assert_eq!(
        cube().cast_ray_normal(v(-1.0, 0.5, 0.5), Vector::ZERO),
        None
    );
}

#[test]
fn closed_and_open_components_are_not_closed() {
    let mut vs = cube_vertices();
    vs.extend(cube_vertices().iter().map(|p| *p + Vector::splat(3.0)));
    let mut t = cube_triangles();
    // The second cube without its bottom face: open.
    t.extend(cube_triangles()[2..].iter().map(|tri| tri.map(|i| i + 8)));
    let m = MeshObject::from_triangles(vs, t, &MeshSettings::default()).expect("valid");
    assert_eq!(m.component_count(), 2);
    assert!(!m.is_closed());
    assert_eq!(m.volume(), None);
    assert!(matches!(
        m.signed_distance(v(0.5, 0.5, 0.5)),
        Err(GeometryError::MeshNotClosed { .. })
    ));
    assert_abs_diff_eq!(m.area(), 11.0, epsilon = TOL);
    // The open box's floor is gone: a ray up from below enters it and hits
    // its lid from inside, at z = 4.
    let t = m
        .cast_ray(v(3.5, 3.5, 2.0), Vector::Z)
        .expect("hits the lid");
    assert_abs_diff_eq!(t, 2.0, epsilon = TOL);
    assert_eq!(cube().component_count(), 1);
}

/// Each triangle as its three corners.
fn corners_of(m: &MeshObject) -> Vec<[Vector; 3]> {
    m.triangles()
        .iter()
        .map(|t| t.map(|i| m.vertices()[i as usize]))
        .collect()
}

#[test]
fn obj_text_round_trips() {
    for m in [
        cube(),
        two_cubes(true),
        tetrahedron(&MeshSettings::default()),
    ] {
        let text = m.to_obj();
        let back = MeshObject::from_obj(text.as_bytes(), &MeshSettings::default()).expect("loads");
        assert_eq!(corners_of(&back), corners_of(&m));
        assert_eq!(back.vertices().len(), m.vertices().len());
        assert!(!back.flipped());
        // Written once more, the text is the same.
        assert_eq!(back.to_obj(), text);
    }
    // The cube's triangles use its vertices in the order 0, 3, 2, 1, 4, ...
    let text = cube().to_obj();
    assert!(
        text.contains("\nv 0.0 0.0 0.0\nv 0.0 1.0 0.0\nv 1.0 1.0 0.0\n"),
        "{text}"
    );
    assert!(text.contains("\nf 1 2 3\nf 1 3 4\n"), "{text}");
    // Digits that need all 17 significant figures survive, and a mesh in
    // first-use order comes back equal.
    let third = 1.0 / 3.0;
    let vs = vec![
        v(third, 0.1, 0.2),
        v(1.0 + f64::EPSILON, 0.0, 0.0),
        v(0.0, 1e-7, 7e-3),
    ];
    let m = MeshObject::from_triangles(vs.clone(), vec![[0, 1, 2]], &MeshSettings::default())
        .expect("valid");
    let back =
        MeshObject::from_obj(m.to_obj().as_bytes(), &MeshSettings::default()).expect("loads");
    assert_eq!(back.vertices(), &vs[..]);
    assert_eq!(back.triangles(), &[[0, 1, 2]]);
}

/// `a` and `b` agree to `rel` relative to `b`.
fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

#[test]
fn lathe_cylinder_is_the_polygon_prism() {
    let (r, h) = (2.0, 3.0);
    for n in [3, 7, 8, 64] {
        let nf = n as f64;
        for profile in [
            vec![[0.0, 0.0], [r, 0.0], [r, h], [0.0, h]],
            vec![[0.0, h], [r, h], [r, 0.0], [0.0, 0.0]],
        ] {
            let m = MeshObject::lathe(&profile, n, &MeshSettings::default()).expect("valid");
            assert!(m.is_closed());
            assert!(!m.flipped());
            assert_eq!(m.component_count(), 1);
            assert_eq!(m.vertices().len(), 2 * n + 2);
            assert_eq!(m.triangles().len(), 4 * n);
            // The regular n-gon of circumradius r: area n/2 r² sin(2π/n),
            // side 2 r sin(π/n).
            let base = 0.5 * nf * r * r * (std::f64::consts::TAU / nf).sin();
            let side = 2.0 * r * (std::f64::consts::PI / nf).sin();
            let volume = m.volume().expect("closed");
            assert!(close(volume, base * h, 1e-12), "{n}: {volume}");
            assert!(close(m.area(), 2.0 * base + nf * side * h, 1e-12), "{n}");
        }
    }
}

#[test]
fn lathe_cylinder_signed_distances() {
    let (r, h, n) = (1.0, 4.0, 8usize);
    let m = MeshObject::lathe(
        &[[0.0, 0.0], [r, 0.0], [r, h], [0.0, h]],
        n,
        &MeshSettings::default(),
    )
    .expect("valid");
    let sd = |p| m.signed_distance(p).expect("closed");
    let apothem = r * (std::f64::consts::PI / n as f64).cos();
    // On the axis: the nearer of the bottom and the side faces (apothem).
    assert_abs_diff_eq!(sd(v(0.0, 0.0, 0.25)), -0.25, epsilon = TOL);
    assert_abs_diff_eq!(sd(v(0.0, 0.0, 2.0)), -apothem, epsilon = TOL);
    assert_abs_diff_eq!(sd(v(0.0, 0.0, h + 0.5)), 0.5, epsilon = TOL);
    // Beyond the vertex (r, 0, h), inside its normal cone: √2.
    assert_abs_diff_eq!(sd(v(r + 1.0, 0.0, h + 1.0)), 2f64.sqrt(), epsilon = TOL);
    // Off the middle of a side face (azimuth π/n), 0.3 out.
    let az = std::f64::consts::PI / n as f64;
    let p = (apothem + 0.3) * v(az.cos(), az.sin(), 0.0) + v(0.0, 0.0, 2.0);
    assert_abs_diff_eq!(sd(p), 0.3, epsilon = TOL);
    // The true circle's point at that azimuth is outside the mesh by the
    // sagitta r (1 - cos(π/n)).
    let p = r * v(az.cos(), az.sin(), 0.0) + v(0.0, 0.0, 2.0);
    assert_abs_diff_eq!(sd(p), r - apothem, epsilon = TOL);
}

#[test]
fn lathe_cone_is_the_polygon_pyramid() {
    let (r, h, n) = (1.5, 2.0, 12usize);
    let nf = n as f64;
    let m = MeshObject::lathe(
        &[[0.0, 0.0], [r, 0.0], [0.0, h]],
        n,
        &MeshSettings::default(),
    )
    .expect("valid");
    assert!(m.is_closed());
    assert_eq!(m.vertices().len(), n + 2);
    assert_eq!(m.triangles().len(), 2 * n);
    let base = 0.5 * nf * r * r * (std::f64::consts::TAU / nf).sin();
    assert!(close(m.volume().expect("closed"), base * h / 3.0, 1e-12));
    // Each lateral triangle: base 2 r sin(π/n), height from the apex to the
    // chord's middle √(h² + (r cos(π/n))²).
    let (s, c) = (std::f64::consts::PI / nf).sin_cos();
    let lateral = nf * r * s * (h * h + (r * c).powi(2)).sqrt();
    assert!(close(m.area(), base + lateral, 1e-12));
    let sd = |p| m.signed_distance(p).expect("closed");
    // Above the apex: the apex is nearest.
    assert_abs_diff_eq!(sd(v(0.0, 0.0, h + 0.7)), 0.7, epsilon = TOL);
    // Below the base centre.
    assert_abs_diff_eq!(sd(v(0.0, 0.0, -0.4)), 0.4, epsilon = TOL);
    // Just above the base centre, the base is nearest: -0.1.
    assert_abs_diff_eq!(sd(v(0.0, 0.0, 0.1)), -0.1, epsilon = TOL);
}

#[test]
fn lathe_rejects_bad_profiles() {
    let s = MeshSettings::default();
    let field = |r: Result<MeshObject, GeometryError>| match r {
        Err(GeometryError::InvalidSetting { field, .. }) => field,
        other => panic!("expected InvalidSetting, got {other:?}"),
    };
    let ok = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    assert!(MeshObject::lathe(&ok, 3, &s).is_ok());
    assert_eq!(field(MeshObject::lathe(&ok, 2, &s)), "lathe.segments");
    assert_eq!(field(MeshObject::lathe(&ok, 0, &s)), "lathe.segments");
    assert_eq!(
        field(MeshObject::lathe(&ok, usize::MAX / 2, &s)),
        "lathe.segments"
    );
    for bad in [
        vec![[0.0, 0.0], [0.0, 1.0]],
        vec![],
        vec![[0.1, 0.0], [1.0, 0.0], [0.0, 1.0]],
        vec![[0.0, 0.0], [1.0, 0.0], [-1e-9, 1.0]],
        vec![[0.0, 0.0], [1.0, 0.0], [0.0, 0.5], [1.0, 1.0], [0.0, 1.0]],
        vec![[0.0, 0.0], [-1.0, 0.0], [0.0, 1.0]],
        vec![[0.0, 0.0], [f64::NAN, 0.0], [0.0, 1.0]],
        vec![[0.0, 0.0], [1.0, f64::INFINITY], [0.0, 1.0]],
        // Folds back onto itself: out and back along the same line.
        vec![[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]],
    ] {
        assert_eq!(
            field(MeshObject::lathe(&bad, 8, &s)),
            "lathe.profile",
            "{bad:?}"
        );
    }
}

#[test]
fn capsule_mesh_is_inscribed_and_convex() {
    let (a, b, t) = (v(0.1, -0.2, 0.3), v(0.4, 0.2, 0.3), 0.05);
    let n = 16;
    let m = MeshObject::capsule(a, b, t, n).expect("valid");
    assert!(m.is_closed());
    let bound = prefgrasp_geometry::tessellate::capsule_tessellation_error(t, n);
    // n = 16: 1 - cos(π/16) twice (q = 4 steps on a quarter circle).
    let sag = 1.0 - (std::f64::consts::PI / 16.0).cos();
    assert_abs_diff_eq!(bound, 2.0 * t * sag, epsilon = 1e-15);
    // Every vertex on the true capsule surface.
    for p in m.vertices() {
        let s = (*p - a).dot(b - a) / (b - a).length_squared();
        let c = a + (b - a) * s.clamp(0.0, 1.0);
        assert_abs_diff_eq!((*p - c).length(), t, epsilon = 1e-12);
    }
    // Volume below the capsule's, by less than its area times the bound.
    let len = (b - a).length();
    let pi = std::f64::consts::PI;
    let true_volume = pi * t * t * len + 4.0 / 3.0 * pi * t.powi(3);
    let true_area = 2.0 * pi * t * len + 4.0 * pi * t * t;
    let vol = m.volume().expect("closed");
    assert!(vol < true_volume && true_volume - vol <= true_area * bound);
    // The ends' poles: the surface point on the axis beyond b is 0 away,
    // and the middle is t (less the sagitta) deep.
    let beyond = b + (b - a) / len * t;
    assert_abs_diff_eq!(
        m.signed_distance(beyond).expect("closed"),
        0.0,
        epsilon = 1e-12
    );
    let d = m.signed_distance(0.5 * (a + b)).expect("closed");
    assert!(d < 0.0 && (d + t).abs() <= bound, "{d}");
    assert!(
        MeshObject::capsule(a, a, t, n)
            .expect("a sphere")
            .is_closed()
    );
    assert!(matches!(
        MeshObject::capsule(a, b, -1.0, n),
        Err(GeometryError::InvalidShape { .. })
    ));
    assert!(matches!(
        MeshObject::capsule(a, v(f64::NAN, 0.0, 0.0), t, n),
        Err(GeometryError::NonFinitePoint { .. })
    ));
}

/// `Primitive::to_mesh` (the tessellation the glTF export uses, issue 29):
/// closed, every vertex on the primitive's surface, and the hand-worked
/// volumes of the box (exact) and the cylinder (the inscribed `n`-gon
/// prism, `n/2 r² sin(2π/n)` times the length).
#[test]
fn primitives_tessellate_closed_on_their_surface() {
    use prefgrasp_geometry::Primitive;
    let (hx, hy, hz) = (0.01, 0.02, 0.03);
    let cuboid = Primitive::Box {
        half_extents: v(hx, hy, hz),
    };
    let (r, hl, n) = (0.01, 0.02, 32);
    let cylinder = Primitive::Cylinder {
        radius: r,
        half_length: hl,
    };
    let capsule = Primitive::Capsule {
        radius: r,
        half_length: hl,
    };
    let sphere = Primitive::Sphere { radius: r };
    for p in [cuboid, cylinder, capsule, sphere] {
        let m = p.to_mesh(n).expect("mesh");
        assert!(m.is_closed(), "{p:?}");
        for q in m.vertices() {
            assert!(p.signed_distance_local(*q).abs() < 1e-12, "{p:?}: {q:?}");
        }
    }
    let box_mesh = cuboid.to_mesh(n).expect("box");
    assert_eq!(
        (box_mesh.vertices().len(), box_mesh.triangles().len()),
        (8, 12)
    );
    assert_abs_diff_eq!(
        box_mesh.volume().expect("volume"),
        8.0 * hx * hy * hz,
        epsilon = 1e-15
    );
    let prism = n as f64 / 2.0 * r * r * (std::f64::consts::TAU / n as f64).sin() * 2.0 * hl;
    assert_abs_diff_eq!(
        cylinder
            .to_mesh(n)
            .expect("cylinder")
            .volume()
            .expect("volume"),
        prism,
        epsilon = 1e-15
    );
    // inscribed: the capsule's and the sphere's meshes hold less than the
    // solids, but within a few percent at 32 facets
    for (p, full) in [
        (
            capsule,
            std::f64::consts::PI * r * r * (2.0 * hl + 4.0 / 3.0 * r),
        ),
        (sphere, 4.0 / 3.0 * std::f64::consts::PI * r * r * r),
    ] {
        let got = p.to_mesh(n).expect("mesh").volume().expect("volume");
        assert!(got < full && got > 0.97 * full, "{p:?}: {got} of {full}");
    }
    let bad = Primitive::Box {
        half_extents: v(hx, -1.0, hz),
    };
    let e = bad.to_mesh(n).expect_err("negative half extent");
    assert!(e.to_string().contains("half_extents.y"), "{e}");
    let bad = Primitive::Cylinder {
        radius: 0.0,
        half_length: hl,
    };
    assert!(bad.to_mesh(n).is_err());
    assert!(cylinder.to_mesh(2).is_err());
}
