//! Helpers shared by the holding tests.

use prefgrasp_geometry::{HandShapes, MeshGeometry, MeshObject, MeshSettings, ShapeSettings};
use prefgrasp_grasp::{ObjectMass, PhysicsObject};
use prefgrasp_kinematics::Vector;
use prefgrasp_kinematics::model::HandModel;

/// A closed box mesh of half extents `h`, centred at `c`.
#[allow(dead_code)]
pub fn box_mesh(h: Vector, c: Vector) -> MeshObject {
    let v: Vec<Vector> = (0..8)
        .map(|i| {
            c + Vector::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { -h.z } else { h.z },
            )
        })
        .collect();
    let quads = [
        [0, 2, 6, 4],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 1, 3, 2],
        [4, 5, 7, 6],
    ];
    let mut t = Vec::new();
    for q in quads {
        for tri in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            let [a, b, cc] = tri.map(|i| v[i as usize]);
            let out = (a + b + cc) / 3.0 - c;
            if (b - a).cross(cc - a).dot(out) > 0.0 {
                t.push(tri);
            } else {
                t.push([tri[0], tri[2], tri[1]]);
            }
        }
    }
    MeshObject::from_triangles(v, t, &MeshSettings::default()).expect("a box")
}

/// A gripper of two prismatic paddles closing along x onto the origin: the
/// left paddle's inner face is at `x = -0.025` at `q = 0.02`, the right's
/// at `x = 0.025`.
#[allow(dead_code)]
pub const PADDLES: &str = r#"<robot name="paddles">
  <link name="palm">
    <collision><origin xyz="0 0 0.04"/><geometry><box size="0.12 0.04 0.01"/></geometry></collision>
  </link>
  <link name="left">
    <collision><geometry><box size="0.01 0.04 0.06"/></geometry></collision>
  </link>
  <link name="right">
    <collision><geometry><box size="0.01 0.04 0.06"/></geometry></collision>
  </link>
  <joint name="left_slide" type="prismatic">
    <parent link="palm"/><child link="left"/>
    <origin xyz="-0.05 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.05" effort="10" velocity="1"/>
  </joint>
  <joint name="right_slide" type="prismatic">
    <parent link="palm"/><child link="right"/>
    <origin xyz="0.05 0 0"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.05" effort="10" velocity="1"/>
  </joint>
</robot>"#;

/// [`PADDLES`] with its shapes, and the box it closes on: half extents
/// (25, 20, 30) mm at the origin, 1000 kg/m³, as a mesh and as the
/// physics test's object.
#[allow(dead_code)]
pub struct Scene {
    pub model: HandModel,
    pub shapes: HandShapes,
    pub mesh: MeshGeometry,
    pub object: PhysicsObject,
}

/// The paddles' [`Scene`].
#[allow(dead_code)]
pub fn paddles() -> Scene {
    let model = HandModel::from_urdf_str(PADDLES).expect("paddles");
    let shapes = HandShapes::from_model(&model, &[], &ShapeSettings::default()).expect("shapes");
    let mesh = MeshGeometry::new(box_mesh(Vector::new(0.025, 0.02, 0.03), Vector::ZERO))
        .expect("closed box");
    let mass = ObjectMass::of_mesh(&mesh, 1000.0).expect("mass");
    let object = PhysicsObject::new(&mesh, mass).expect("object");
    Scene {
        model,
        shapes,
        mesh,
        object,
    }
}
