#![allow(dead_code)]
//! Shared check of the link-mesh targets (`link_mesh_obj`, `link_mesh_stl`,
//! `link_mesh_dae`): bytes of one format -> `parse_mesh` -> its convex
//! hull (`mesh_hull`, as `make_convex` builds it). What parses has finite
//! vertices, in-range indices and at least one triangle; a hull, when one is built, has a positive volume and contains
//! every vertex of the mesh (to rounding), and answers a ray cast and a
//! signed distance.

use prefgrasp::geometry::urdf_mesh::{MeshFormat, mesh_hull, parse_mesh};
use prefgrasp::kinematics::Vector;

pub fn check(data: &[u8], format: MeshFormat) {
    let Ok(mesh) = parse_mesh(data, format) else {
        return;
    };
    let n = mesh.vertices.len();
    assert!(
        mesh.vertices.iter().all(|v| v.is_finite()),
        "finite vertices"
    );
    assert!(
        mesh.triangles.iter().flatten().all(|&i| (i as usize) < n),
        "indices in range"
    );
    assert!(!mesh.triangles.is_empty(), "at least one triangle");
    let _ = mesh.closed_volume();
    // mesh_hull: make_convex's hull (Hull mode), owned; make_convex leaks
    // its hulls (`&'static`, cached per file by load_link_mesh), which a
    // million calls would grow past the 512 MiB limit
    let Ok((hull, offset)) = mesh_hull(std::path::Path::new("fuzz"), &mesh) else {
        return;
    };
    assert!(
        hull.volume() > 0.0,
        "positive volume, got {}",
        hull.volume()
    );
    let scale = hull.bounding_radius().max(1e-300);
    for v in &mesh.vertices {
        let d = hull.signed_distance(*v - offset);
        assert!(d <= 1e-6 * scale, "vertex {v:?} outside its hull by {d}");
    }
    let probe = Vector::X * (2.0 * scale + 1.0);
    assert_eq!(
        hull.cast(Vector::ZERO, Vector::X),
        Some(0.0),
        "the centre is inside"
    );
    if let Some(t) = hull.cast(probe, -Vector::X) {
        assert!(t >= 0.0, "a forward hit, got {t}");
    }
}
