//! OBJ and STL bytes -> `MeshObject` (both loaders get every input); what
//! loads has finite vertices, in-range indices and a positive area, and
//! answers a point query and a ray cast.
#![no_main]

use libfuzzer_sys::fuzz_target;
use prefgrasp::geometry::{MeshObject, MeshSettings};
use prefgrasp::kinematics::Vector;

fuzz_target!(|data: &[u8]| {
    let settings = MeshSettings::default();
    for mesh in [
        MeshObject::from_obj(data, &settings),
        MeshObject::from_stl(data, &settings),
    ]
    .into_iter()
    .flatten()
    {
        check(&mesh);
    }
});

fn check(mesh: &MeshObject) {
    let n = mesh.vertices().len();
    assert!(
        mesh.vertices().iter().all(|v| v.is_finite()),
        "finite vertices"
    );
    assert!(
        mesh.triangles().iter().flatten().all(|&i| (i as usize) < n),
        "indices in range"
    );
    assert!(!mesh.triangles().is_empty(), "at least one triangle");
    assert!(mesh.area() > 0.0, "positive area, got {}", mesh.area());
    if let Some(volume) = mesh.volume() {
        assert!(mesh.is_closed() && volume >= 0.0, "non-negative volume");
    }
    let (centre, radius) = mesh.bounding_sphere();
    let probe = centre + Vector::X * (radius + 1.0);
    let (_, d) = mesh.closest_point(probe);
    assert!(d >= 0.0, "a distance, got {d}");
    if mesh.is_closed() {
        let _ = mesh.signed_distance(probe);
    }
    let _ = mesh.cast_ray(probe, -Vector::X);
}
