//! Stl bytes -> a link mesh and its convex hull (see link_mesh.rs).
#![no_main]

use libfuzzer_sys::fuzz_target;
use prefgrasp::geometry::urdf_mesh::MeshFormat;

mod link_mesh;

fuzz_target!(|data: &[u8]| link_mesh::check(data, MeshFormat::Stl));
