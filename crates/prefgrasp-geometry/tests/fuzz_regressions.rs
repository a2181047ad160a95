//! Inputs the link-mesh fuzz targets (`fuzz/fuzz_targets/link_mesh_*.rs`,
//! issue 35) found, and small hand-made cases of the same defects: each
//! must now load into a hull that holds every vertex of its mesh, or be a
//! named error. Never a panic, never a wrong hull.

use prefgrasp_geometry::urdf_mesh::{self, MeshData, MeshFormat, make_convex, parse_mesh};
use prefgrasp_geometry::{GeometryError, Primitive, ShapeSettings};
use prefgrasp_kinematics::Vector;

/// What the fuzz targets check of a mesh that loads: every vertex inside
/// its hull to 1e-6 of the hull's size (`fuzz_targets/link_mesh.rs`).
fn assert_hull_holds_every_vertex(mesh: &MeshData, what: &str) -> Result<(), GeometryError> {
    let convex = make_convex(std::path::Path::new(what), mesh, &ShapeSettings::default())?;
    assert_eq!(convex.pieces.len(), 1, "{what}: one hull");
    let piece = convex.pieces[0];
    assert!(piece.hull.volume() > 0.0, "{what}: positive volume");
    let scale = piece.hull.bounding_radius();
    let prim = Primitive::Hull { hull: piece.hull };
    for v in &mesh.vertices {
        let d = prim.signed_distance_local(*v - piece.offset);
        assert!(
            d <= 1e-6 * scale,
            "{what}: vertex {v:?} outside its hull by {d} (hull radius {scale})"
        );
    }
    Ok(())
}

/// A Collada document of one geometry `g` whose `<mesh>` is `mesh`.
fn dae(mesh: &str) -> String {
    format!(
        r##"<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="1"/></asset>
  <library_geometries><geometry id="g"><mesh>
{mesh}
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"##
    )
}

/// A tetrahedron's positions: a `<source id="p">` of `count` points over a
/// `<float_array>` of 12 values, and `<vertices id="v">`.
fn tetra_source(count: u32) -> String {
    format!(
        r##"<source id="p"><float_array id="pa" count="12">0 0 0 1 0 0 0 1 0 0 0 1</float_array>
  <technique_common><accessor source="#pa" count="{count}" stride="3">
    <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
  </accessor></technique_common></source>
<vertices id="v"><input semantic="POSITION" source="#p"/></vertices>"##
    )
}

const TETRA_TRIANGLES: &str = r##"<triangles count="4"><input semantic="VERTEX" source="#v" offset="0"/><p>0 2 1 0 1 3 0 3 2 1 2 3</p></triangles>"##;

/// Parses Collada text; it must be refused by the check with a reason
/// holding `reason` (and so never reach mesh-loader's panics: a panic here
/// fails the test, no hook catches it).
fn assert_collada_refused(text: &str, reason: &str) {
    match parse_mesh(text.as_bytes(), MeshFormat::Collada) {
        Err(GeometryError::ColladaInvalid { reason: r, .. }) => {
            assert!(r.contains(reason), "expected {reason:?} in {r:?}")
        }
        other => panic!("expected ColladaInvalid ({reason}), got {other:?}"),
    }
}

#[test]
fn a_well_formed_collada_tetrahedron_passes_the_check() {
    let mesh = parse_mesh(
        dae(&format!("{}\n{TETRA_TRIANGLES}", tetra_source(4))).as_bytes(),
        MeshFormat::Collada,
    )
    .expect("a valid tetrahedron");
    assert_eq!(mesh.triangles.len(), 4);
    assert_hull_holds_every_vertex(&mesh, "tetra.dae").expect("a hull");
}

#[test]
fn the_fuzz_collada_whose_accessor_overran_its_array_is_refused_before_parsing() {
    // found by link_mesh_dae: accessor count 6 × stride 3 over a
    // float_array of 12; mesh-loader asserts (collada/iter.rs:69)
    assert_collada_refused(
        std::str::from_utf8(include_bytes!("data/fuzz_collada_panic.dae")).expect("utf-8"),
        "count 6 × stride 3 = 18 values, its array `#pa` has 12",
    );
}

#[test]
fn collada_accessors_larger_than_their_arrays_are_refused() {
    assert_collada_refused(
        &dae(&format!("{}\n{TETRA_TRIANGLES}", tetra_source(5))),
        "count 5 × stride 3 = 15 values",
    );
    // a product past u32 (mesh-loader multiplies in u32)
    let huge = tetra_source(4).replace(
        r#"count="4" stride="3""#,
        r#"count="2147483648" stride="4""#,
    );
    let huge = huge.replace(
        r#"<param name="Z" type="float"/>"#,
        r#"<param name="Z" type="float"/><param name="W" type="float"/>"#,
    );
    assert_collada_refused(
        &dae(&format!("{huge}\n{TETRA_TRIANGLES}")),
        "= 8589934592 values",
    );
}

#[test]
fn collada_indices_past_their_source_are_refused() {
    let tris = TETRA_TRIANGLES.replace("1 2 3</p>", "1 2 4</p>");
    assert_collada_refused(
        &dae(&format!("{}\n{tris}", tetra_source(4))),
        "takes position 4, there are 4",
    );
    // a normal index past the normals (the normals' own offset)
    let normals = r##"<source id="n"><float_array id="na" count="3">0 0 1</float_array>
  <technique_common><accessor source="#na" count="1" stride="3">
    <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
  </accessor></technique_common></source>"##;
    let tris = r##"<triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><input semantic="NORMAL" source="#n" offset="1"/><p>0 0 1 0 2 1</p></triangles>"##;
    assert_collada_refused(
        &dae(&format!("{}\n{normals}\n{tris}", tetra_source(4))),
        "takes normal 1, there are 1",
    );
}

#[test]
fn collada_structures_mesh_loader_cannot_take_are_refused() {
    let src = tetra_source(4);
    // a VERTEX input naming another <vertices> (mesh-loader: todo!())
    assert_collada_refused(
        &dae(&format!("{src}\n{}", TETRA_TRIANGLES.replace("#v", "#w"))),
        "names `#w`, not the <vertices> `v`",
    );
    // triangles without their <p> (mesh-loader unwraps the missing indices)
    assert_collada_refused(
        &dae(&format!(
            "{src}\n{}",
            r##"<triangles count="4"><input semantic="VERTEX" source="#v" offset="0"/></triangles>"##
        )),
        "need 12 indices, <p> gives 0",
    );
    // a <p> before any <input> of <polygons> (mesh-loader divides by 0)
    assert_collada_refused(
        &dae(&format!(
            "{src}\n{}",
            r##"<polygons count="1"><p>0 1 2</p><input semantic="VERTEX" source="#v" offset="0"/></polygons>"##
        )),
        "a <p> before any <input>",
    );
    // a polygon of 2 vertices (mesh-loader does not step over it)
    assert_collada_refused(
        &dae(&format!(
            "{src}\n{}",
            r##"<polylist count="2"><input semantic="VERTEX" source="#v" offset="0"/><vcount>2 3</vcount><p>0 1 0 1 2</p></polylist>"##
        )),
        "polygon 0 has 2 vertices",
    );
    // positions without three float params
    assert_collada_refused(
        &dae(&format!(
            "{}\n{TETRA_TRIANGLES}",
            src.replace(r#"<param name="Z" type="float"/>"#, "")
        )),
        "its positions are not three floats",
    );
    // an accessor of count 0 (mesh-loader's iterator underflows)
    assert_collada_refused(
        &dae(&format!("{}\n{TETRA_TRIANGLES}", tetra_source(0))),
        "a position accessor of count 0",
    );
    // an accessor over a missing array
    assert_collada_refused(
        &dae(&format!(
            "{}\n{TETRA_TRIANGLES}",
            src.replace(r##"source="#pa""##, r##"source="#nothing""##)
        )),
        "its array `#nothing` does not exist",
    );
}

#[test]
fn collada_that_would_hang_or_exhaust_memory_is_refused() {
    let src = tetra_source(4);
    // mesh-loader 0.1.13 never advances through a non-empty Name_array
    let names = r#"<source id="names"><Name_array id="na" count="2">a b</Name_array></source>"#;
    assert_collada_refused(
        &dae(&format!("{names}\n{src}\n{TETRA_TRIANGLES}")),
        "a non-empty string array is not read",
    );
    // counts that would reserve gigabytes before reading anything
    assert_collada_refused(
        &dae(&format!(
            "{}\n{TETRA_TRIANGLES}",
            src.replace(r#"count="12""#, r#"count="4000000000""#)
        )),
        "count 4000000000 is more values than its 23 characters can hold",
    );
    assert_collada_refused(
        &dae(&format!(
            "{src}\n{}",
            TETRA_TRIANGLES.replace(r#"count="4""#, r#"count="1000000000""#)
        )),
        "more indices than its",
    );
    assert_collada_refused(
        &dae(&format!(
            "{src}\n{}",
            TETRA_TRIANGLES.replace(r#"offset="0""#, r#"offset="4294967295""#)
        )),
        "offset 4294967295 is above 1024",
    );
    // nodes nested past the bound (mesh-loader recurses per node)
    let deep = format!("{}{}", "<node>".repeat(400), "</node>".repeat(400));
    let text = dae(&format!("{src}\n{TETRA_TRIANGLES}"))
        .replace("<node id=\"n\">", &format!("<node id=\"n\">{deep}"));
    assert_collada_refused(&text, "elements nest deeper than 256");
    // not XML at all: a parse error
    assert!(matches!(
        parse_mesh(b"<COLLADA><mesh>", MeshFormat::Collada),
        Err(GeometryError::MeshParse {
            format: "Collada",
            ..
        })
    ));
}

#[test]
fn the_fuzz_stl_with_coordinates_near_1e31_is_refused() {
    // found by link_mesh_stl: a binary STL read from text bytes, its
    // vertices near 7e31 m, one of them 7e28 m outside parry3d's hull
    let bytes = include_bytes!("data/fuzz_stl_huge_coordinates.stl");
    let mesh = parse_mesh(bytes, MeshFormat::Stl).expect("mesh-loader reads it");
    match assert_hull_holds_every_vertex(&mesh, "fuzz.stl") {
        Err(GeometryError::MeshVertexOutOfRange { bound, value, .. }) => {
            assert_eq!(bound, urdf_mesh::MAX_MESH_COORDINATE);
            assert!(value.iter().any(|c| c.abs() > 1e30), "{value:?}");
        }
        other => panic!("expected MeshVertexOutOfRange, got {other:?}"),
    }
}

/// The unit cube's 8 corners, times `s`, shifted by `o`, as a mesh of 12
/// triangles.
fn cube(s: f64, o: Vector) -> MeshData {
    let vertices = (0..8)
        .map(|i| o + s * Vector::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
        .collect();
    let triangles = vec![
        [0, 2, 3],
        [0, 3, 1],
        [4, 5, 7],
        [4, 7, 6],
        [0, 1, 5],
        [0, 5, 4],
        [2, 6, 7],
        [2, 7, 3],
        [0, 4, 6],
        [0, 6, 2],
        [1, 3, 7],
        [1, 7, 5],
    ];
    MeshData {
        vertices,
        triangles,
    }
}

#[test]
fn link_mesh_coordinates_beyond_the_bound_are_refused_after_scale() {
    // 1 km cubes load; a vertex beyond 1e6 m (as read, or after scale) does not
    assert_hull_holds_every_vertex(&cube(1e3, Vector::ZERO), "km.obj").expect("a 1 km cube");
    let far = cube(1.0, Vector::new(0.0, 2e6, 0.0));
    match make_convex(
        std::path::Path::new("far.obj"),
        &far,
        &ShapeSettings::default(),
    ) {
        Err(GeometryError::MeshVertexOutOfRange { path, vertex, .. }) => {
            assert_eq!(path, std::path::Path::new("far.obj"));
            assert_eq!(vertex, 0);
        }
        other => panic!("expected MeshVertexOutOfRange, got {other:?}"),
    }
    let scaled = cube(1.0, Vector::ZERO).scaled(Vector::new(1.0, 1.0, 2e6));
    assert!(matches!(
        make_convex(
            std::path::Path::new("s.obj"),
            &scaled,
            &ShapeSettings::default()
        ),
        Err(GeometryError::MeshVertexOutOfRange { vertex: 4, .. })
    ));
    // a scale that overflows: (2, 0, 0) × f64::MAX is infinite
    let infinite = cube(2.0, Vector::ZERO).scaled(Vector::splat(f64::MAX));
    assert!(matches!(
        make_convex(
            std::path::Path::new("inf.obj"),
            &infinite,
            &ShapeSettings::default()
        ),
        Err(GeometryError::NonFiniteVertex { vertex: 1, .. })
    ));
}

#[test]
fn the_fuzz_obj_whose_hull_missed_a_vertex_now_holds_it() {
    // found by link_mesh_obj: a quadrilateral base of 1-2 m in the plane
    // y = 0 under an apex 1017 m away; parry3d's hull (tolerances absolute
    // after scaling into a unit box) dropped the base corner (1, 0, 1),
    // 0.447 m outside it
    let bytes = include_bytes!("data/fuzz_obj_hull_misses_vertex.obj");
    let mesh = parse_mesh(bytes, MeshFormat::Obj).expect("mesh-loader reads it");
    assert!(mesh.vertices.contains(&Vector::new(1.0, 0.0, 1.0)));
    assert_hull_holds_every_vertex(&mesh, "fuzz.obj").expect("a hull that holds every vertex");
}

/// A small deterministic generator (xorshift), for the sliver cases.
fn rng(seed: &mut u64) -> f64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn slivers_and_nearly_flat_meshes_get_a_hull_that_holds_every_vertex_or_an_error() {
    // as the fuzz input: a few points near a plane (a random one) and one
    // far from them, or all within a hair of the plane; every hull built
    // must hold every point, and most of these must get one
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut built = 0;
    let cases = 300;
    for case in 0..cases {
        let n = Vector::new(
            rng(&mut seed) - 0.5,
            rng(&mut seed) - 0.5,
            rng(&mut seed) - 0.5,
        )
        .normalize();
        let u = n.any_orthonormal_vector();
        let w = n.cross(u);
        let thin = [1e-3, 1e-6, 0.0][case % 3];
        let mut vertices: Vec<Vector> = (0..4 + case % 5)
            .map(|_| {
                2.0 * (rng(&mut seed) - 0.5) * u
                    + 2.0 * (rng(&mut seed) - 0.5) * w
                    + thin * rng(&mut seed) * n
            })
            .collect();
        // an apex 10 m to 10 km away, or none (a nearly flat slab)
        if case % 2 == 0 {
            vertices.push(10f64.powf(1.0 + 3.0 * rng(&mut seed)) * n + 0.5 * u);
        }
        let triangles = (0..vertices.len() as u32 - 2)
            .map(|k| [0, k + 1, k + 2])
            .collect();
        let mesh = MeshData {
            vertices,
            triangles,
        };
        match assert_hull_holds_every_vertex(&mesh, "sliver.obj") {
            Ok(()) => built += 1,
            Err(GeometryError::DegenerateLinkMesh { reason, .. }) => {
                assert!(!reason.is_empty());
            }
            Err(e) => panic!("case {case}: an unexpected error {e}"),
        }
    }
    // the slabs 1 mm thick and every case with an apex are solids
    assert!(built >= cases / 2, "{built} of {cases} built");
}

#[test]
fn the_second_runs_slivers_get_hulls_without_a_panic() {
    // found by the first 60 s runs after the retry on the principal axes:
    // a sliver OBJ (a base in y = 0 under a vertex 43 km up) and an STL of
    // denormal and ~97 m coordinates; the retry turned its triangles one
    // by one, by rounding, and parry3d's polyhedron asserted
    // (convex_polyhedron.rs:527) on the disagreeing orientations
    for (name, bytes, format) in [
        (
            "fuzz_obj_mirrored_retry.obj",
            &include_bytes!("data/fuzz_obj_mirrored_retry.obj")[..],
            MeshFormat::Obj,
        ),
        (
            "fuzz_stl_mirrored_retry.stl",
            &include_bytes!("data/fuzz_stl_mirrored_retry.stl")[..],
            MeshFormat::Stl,
        ),
    ] {
        let mesh = parse_mesh(bytes, format).expect("mesh-loader reads it");
        assert_hull_holds_every_vertex(&mesh, name).expect("a hull that holds every vertex");
    }
}

#[test]
fn a_thin_hulls_own_vertex_is_on_its_surface() {
    // found by the second 60 s link_mesh_stl run: a tetrahedron 0.2 mm
    // long and 2.6 µm thin; its vertex (6.4e-10, 6.4e-10, 2.6e-6) is above
    // a face plane by rounding, and parry3d's GJK put it 6.5e-7 m outside
    // the polyhedron (5e-3 of the hull's size)
    let bytes = include_bytes!("data/fuzz_stl_polyhedron_gap.stl");
    let mesh = parse_mesh(bytes, MeshFormat::Stl).expect("mesh-loader reads it");
    assert_hull_holds_every_vertex(&mesh, "fuzz_stl_polyhedron_gap.stl")
        .expect("a hull that holds every vertex");
}

#[test]
fn the_fuzz_stl_whose_vertex_was_outside_its_hull_is_held() {
    // found by a 60 s link_mesh_stl run (stop 42): 24 vertices, most of
    // them within 1e-9 m of two corners 1.2 mm apart; the hull's faces
    // among the clustered corner are slivers whose normals carry the
    // rounding of their short edges, so one of the hull's own vertices was
    // above a sliver's plane and its distance, taken from parry3d's GJK,
    // 2.7e-9 m outside (2.7e-6 of the hull's size). Each face plane is now
    // made supporting (its offset the largest over the hull's vertices).
    let bytes = include_bytes!("data/fuzz_stl_vertex_outside_hull.stl");
    let mesh = parse_mesh(bytes, MeshFormat::Stl).expect("mesh-loader reads it");
    assert_eq!(mesh.vertices.len(), 24);
    assert_hull_holds_every_vertex(&mesh, "fuzz_stl_vertex_outside_hull.stl")
        .expect("a hull that holds every vertex");
}
