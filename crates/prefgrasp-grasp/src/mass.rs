//! The object's mass, centre of mass and inertia: what the holding tests
//! ([`crate::hold`], [`crate::physics`]) load the grasp with.
//!
//! # The cup
//!
//! From its material volume ([`prefgrasp_geometry::cup`]'s exact solid) and
//! a density, [`CERAMIC_DENSITY`] (2400 kg/m³, porcelain) by default: the
//! default mug weighs 0.29 kg. The **body** (a solid cylinder minus the
//! cavity) is integrated in closed form. The **handle** is three capsules
//! (two bars and the upright joining them) in the vertical plane through the
//! handle's azimuth; at each point `(a, z)` of that plane the union of the
//! capsules is the chord `|y| <= max_i sqrt(t² - d_i²)` across it (`d_i` the
//! distance to bar `i` in the plane), so the handle is integrated exactly
//! across the plane and by the midpoint rule over it
//! ([`HANDLE_CELL`] = 0.1 mm cells), less the part inside the body's outer
//! cylinder (the bars' ends reach into the wall, never into the cavity).
//!
//! # A mesh object
//!
//! parry3d's mass properties of the closed triangle mesh
//! ([`parry3d_f64::mass_properties::MassProperties::from_trimesh`]: signed
//! tetrahedra) at a density the caller gives.
//!
//! # Overrides
//!
//! [`ObjectMass::new`] takes a measured mass, centre of mass and inertia;
//! [`ObjectMass::with_mass`] rescales a computed one to a weighed mass (the
//! same shape, another material), [`ObjectMass::with_centre_of_mass`] moves
//! its centre (a liquid, a weight inside).

use parry3d_f64::mass_properties::MassProperties;
use parry3d_f64::math::{Matrix, Vector};
use prefgrasp_geometry::{CupGeometry, MeshGeometry, ObjectRef};
use serde::{Deserialize, Serialize};

use crate::error::{GraspError, Result};

/// Standard gravity (m/s²): the holding tests' weight is `mass * GRAVITY`.
pub const GRAVITY: f64 = 9.81;

/// The density of porcelain (kg/m³), the cup's default material: the
/// default cup then weighs 0.29 kg (a mug is about 0.3 kg).
pub const CERAMIC_DENSITY: f64 = 2400.0;

/// The side of the handle's integration cells (m).
pub const HANDLE_CELL: f64 = 1e-4;

/// The mass properties of a rigid object (object frame, SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectMass {
    /// Mass (kg, positive).
    pub mass: f64,
    /// Centre of mass (object frame, m).
    pub centre_of_mass: Vector,
    /// Inertia tensor about the centre of mass, in the object frame's axes
    /// (kg m², symmetric positive definite), row by row.
    pub inertia: [[f64; 3]; 3],
}

/// Mass, first moment and second moments `∫ x xᵀ dm` of a solid about the
/// object origin: solids add and subtract in this form.
#[derive(Debug, Clone, Copy)]
struct Moments {
    mass: f64,
    first: Vector,
    second: [[f64; 3]; 3],
}

impl Moments {
    const ZERO: Moments = Moments {
        mass: 0.0,
        first: Vector::ZERO,
        second: [[0.0; 3]; 3],
    };

    /// A solid cylinder along z of radius `r` from `z0` to `z1`, on the z
    /// axis, density `rho`.
    fn cylinder(rho: f64, r: f64, z0: f64, z1: f64) -> Moments {
        let h = z1 - z0;
        let m = rho * std::f64::consts::PI * r * r * h;
        let zc = 0.5 * (z0 + z1);
        let radial = m * r * r / 4.0;
        let axial = m * (zc * zc + h * h / 12.0);
        Moments {
            mass: m,
            first: Vector::new(0.0, 0.0, m * zc),
            second: [[radial, 0.0, 0.0], [0.0, radial, 0.0], [0.0, 0.0, axial]],
        }
    }

    fn add(self, o: Moments, sign: f64) -> Moments {
        let mut second = self.second;
        for (row, orow) in second.iter_mut().zip(&o.second) {
            for (v, ov) in row.iter_mut().zip(orow) {
                *v += sign * ov;
            }
        }
        Moments {
            mass: self.mass + sign * o.mass,
            first: self.first + sign * o.first,
            second,
        }
    }

    /// The mass properties: centre `first / mass`, inertia about it
    /// `tr(S_c) 1 - S_c` with `S_c = S - m c cᵀ`.
    fn to_mass(self) -> ObjectMass {
        let c = self.first / self.mass;
        let ca = c.to_array();
        let mut sc = self.second;
        for (i, row) in sc.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v -= self.mass * ca[i] * ca[j];
            }
        }
        let tr = sc[0][0] + sc[1][1] + sc[2][2];
        let mut inertia = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                inertia[i][j] = if i == j { tr } else { 0.0 } - sc[i][j];
            }
        }
        ObjectMass {
            mass: self.mass,
            centre_of_mass: c,
            inertia,
        }
    }
}

/// The distance from `(a, z)` to the segment `p`-`q` in the plane.
fn segment_distance(a: f64, z: f64, p: (f64, f64), q: (f64, f64)) -> f64 {
    let (dx, dz) = (q.0 - p.0, q.1 - p.1);
    let len2 = dx * dx + dz * dz;
    let t = if len2 > 0.0 {
        (((a - p.0) * dx + (z - p.1) * dz) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a - p.0 - t * dx).hypot(z - p.1 - t * dz)
}

/// The handle's material outside the body's outer cylinder, in the frame
/// `(a, y, z)` of the handle plane (`a` along the handle direction).
fn handle_moments(cup: &CupGeometry, rho: f64) -> Moments {
    let s = &cup.solid;
    let u = s.handle_direction;
    let t = s.handle_radius;
    let bars: Vec<((f64, f64), (f64, f64))> = s
        .handle
        .iter()
        .map(|(p, q)| ((p.dot(u), p.z), (q.dot(u), q.z)))
        .collect();
    let (mut a0, mut a1, mut z0, mut z1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (p, q) in &bars {
        a0 = a0.min(p.0.min(q.0) - t);
        a1 = a1.max(p.0.max(q.0) + t);
        z0 = z0.min(p.1.min(q.1) - t);
        z1 = z1.max(p.1.max(q.1) + t);
    }
    let na = ((a1 - a0) / HANDLE_CELL).ceil().max(1.0) as usize;
    let nz = ((z1 - z0) / HANDLE_CELL).ceil().max(1.0) as usize;
    let (da, dz) = ((a1 - a0) / na as f64, (z1 - z0) / nz as f64);
    let (r2, height) = (s.radius * s.radius, s.height);
    // sums over cells of the chord length L, a L, z L, a² L, z² L, a z L
    // and ∫ y² across the chord
    let mut acc = [0.0f64; 7];
    for i in 0..na {
        let a = a0 + (i as f64 + 0.5) * da;
        // the body's half chord at this `a` (within its height)
        let body = if a * a < r2 { (r2 - a * a).sqrt() } else { 0.0 };
        for k in 0..nz {
            let z = z0 + (k as f64 + 0.5) * dz;
            let d = bars
                .iter()
                .map(|(p, q)| segment_distance(a, z, *p, *q))
                .fold(f64::INFINITY, f64::min);
            if d >= t {
                continue;
            }
            let h = (t * t - d * d).sqrt();
            let inside = if (0.0..=height).contains(&z) {
                body.min(h)
            } else {
                0.0
            };
            let len = 2.0 * (h - inside);
            if len <= 0.0 {
                continue;
            }
            let y2 = 2.0 * (h.powi(3) - inside.powi(3)) / 3.0;
            acc[0] += len;
            acc[1] += a * len;
            acc[2] += z * len;
            acc[3] += a * a * len;
            acc[4] += z * z * len;
            acc[5] += a * z * len;
            acc[6] += y2;
        }
    }
    let w = rho * da * dz;
    let [m, ma, mz, saa, szz, saz, syy] = acc.map(|v| v * w);
    // to the object frame: x = a u + y v + z e_z, v = e_z × u
    let v = Vector::Z.cross(u);
    let basis = [u, v, Vector::Z];
    let local = [[saa, 0.0, saz], [0.0, syy, 0.0], [saz, 0.0, szz]];
    let mut second = [[0.0; 3]; 3];
    for (i, row) in second.iter_mut().enumerate() {
        for (j, out) in row.iter_mut().enumerate() {
            let mut sum = 0.0;
            for (p, bp) in basis.iter().enumerate() {
                for (q, bq) in basis.iter().enumerate() {
                    sum += bp.to_array()[i] * local[p][q] * bq.to_array()[j];
                }
            }
            *out = sum;
        }
    }
    Moments {
        mass: m,
        first: ma * u + mz * Vector::Z,
        second,
    }
}

fn check_density(density: f64) -> Result<()> {
    if density.is_finite() && density > 0.0 {
        Ok(())
    } else {
        Err(GraspError::InvalidSetting {
            field: "mass.density",
            reason: format!("{density} kg/m³ must be finite and positive"),
        })
    }
}

impl ObjectMass {
    /// Mass properties given by the caller (measured, or from a CAD model).
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] naming `mass.mass` (not finite and
    /// positive), `mass.inertia` (not finite, not symmetric, or not
    /// positive definite) or [`GraspError::NonFinitePoint`] for the centre.
    pub fn new(mass: f64, centre_of_mass: Vector, inertia: [[f64; 3]; 3]) -> Result<Self> {
        let m = ObjectMass {
            mass,
            centre_of_mass,
            inertia,
        };
        m.validate()?;
        Ok(m)
    }

    /// Checks the fields (as [`ObjectMass::new`]).
    ///
    /// # Errors
    /// As [`ObjectMass::new`].
    pub fn validate(&self) -> Result<()> {
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return Err(GraspError::InvalidSetting {
                field: "mass.mass",
                reason: format!("{} kg must be finite and positive", self.mass),
            });
        }
        if !self.centre_of_mass.is_finite() {
            return Err(GraspError::NonFinitePoint {
                what: "centre of mass",
            });
        }
        let i = &self.inertia;
        let bad = |reason: String| GraspError::InvalidSetting {
            field: "mass.inertia",
            reason,
        };
        if i.iter().flatten().any(|v| !v.is_finite()) {
            return Err(bad("has a non-finite entry".into()));
        }
        let scale = i[0][0].abs() + i[1][1].abs() + i[2][2].abs();
        for (a, b) in [(0, 1), (0, 2), (1, 2)] {
            if (i[a][b] - i[b][a]).abs() > 1e-9 * scale.max(f64::MIN_POSITIVE) {
                return Err(bad(format!("is not symmetric ([{a}][{b}] != [{b}][{a}])")));
            }
        }
        // positive definite: the leading principal minors (Sylvester)
        let m1 = i[0][0];
        let m2 = i[0][0] * i[1][1] - i[0][1] * i[1][0];
        let m3 = i[0][0] * (i[1][1] * i[2][2] - i[1][2] * i[2][1])
            - i[0][1] * (i[1][0] * i[2][2] - i[1][2] * i[2][0])
            + i[0][2] * (i[1][0] * i[2][1] - i[1][1] * i[2][0]);
        if !(m1 > 0.0 && m2 > 0.0 && m3 > 0.0) {
            return Err(bad("is not positive definite".into()));
        }
        Ok(())
    }

    /// The cup's mass properties at `density` (kg/m³;
    /// [`CERAMIC_DENSITY`] for a mug): see the module docs.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] naming `mass.density`.
    pub fn of_cup(cup: &CupGeometry, density: f64) -> Result<Self> {
        check_density(density)?;
        let s = &cup.solid;
        let body = Moments::cylinder(density, s.radius, 0.0, s.height).add(
            Moments::cylinder(density, s.inner_radius, s.floor, s.height),
            -1.0,
        );
        let m = Moments::ZERO
            .add(body, 1.0)
            .add(handle_moments(cup, density), 1.0)
            .to_mass();
        m.validate()?;
        Ok(m)
    }

    /// A closed mesh's mass properties at `density` (kg/m³), by parry3d.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] naming `mass.density`, or
    /// `mass.mesh` when the mesh encloses no volume.
    pub fn of_mesh(mesh: &MeshGeometry, density: f64) -> Result<Self> {
        check_density(density)?;
        let m = mesh.mesh();
        let props = MassProperties::from_trimesh(density, m.vertices(), m.triangles());
        let inertia: Matrix = props.reconstruct_inertia_matrix();
        let out = ObjectMass {
            mass: props.mass(),
            centre_of_mass: props.local_com,
            inertia: inertia.transpose().to_cols_array_2d(),
        };
        out.validate().map_err(|e| GraspError::InvalidSetting {
            field: "mass.mesh",
            reason: format!("the mesh's mass properties are not usable: {e}"),
        })?;
        Ok(out)
    }

    /// [`ObjectMass::of_cup`] or [`ObjectMass::of_mesh`], by the object's kind.
    ///
    /// # Errors
    /// As those.
    pub fn of_object<'a>(object: impl Into<ObjectRef<'a>>, density: f64) -> Result<Self> {
        match object.into() {
            ObjectRef::Cup(c) => Self::of_cup(c, density),
            ObjectRef::Mesh(m) => Self::of_mesh(m, density),
        }
    }

    /// The same shape at another total mass (kg): the inertia scales with
    /// it, the centre stays.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] naming `mass.mass`.
    pub fn with_mass(self, mass: f64) -> Result<Self> {
        if !(mass.is_finite() && mass > 0.0) {
            return Err(GraspError::InvalidSetting {
                field: "mass.mass",
                reason: format!("{mass} kg must be finite and positive"),
            });
        }
        let k = mass / self.mass;
        Ok(ObjectMass {
            mass,
            centre_of_mass: self.centre_of_mass,
            inertia: self.inertia.map(|r| r.map(|v| v * k)),
        })
    }

    /// The same mass and inertia (about the centre) with the centre moved
    /// to `centre` (object frame).
    ///
    /// # Errors
    /// [`GraspError::NonFinitePoint`] for a non-finite centre.
    pub fn with_centre_of_mass(self, centre: Vector) -> Result<Self> {
        if !centre.is_finite() {
            return Err(GraspError::NonFinitePoint {
                what: "centre of mass",
            });
        }
        Ok(ObjectMass {
            centre_of_mass: centre,
            ..self
        })
    }

    /// The weight `mass * GRAVITY` (N).
    pub fn weight(&self) -> f64 {
        self.mass * GRAVITY
    }

    /// As parry3d's (and rapier's) mass properties.
    pub fn to_parry(&self) -> MassProperties {
        MassProperties::with_inertia_matrix(
            self.centre_of_mass,
            self.mass,
            Matrix::from_cols_array_2d(&self.inertia).transpose(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prefgrasp_geometry::Cup;

    #[test]
    fn a_cylinder_has_the_textbook_inertia() {
        // a solid cylinder r = 0.1, from z = 0 to 0.4, density 1000
        let m = Moments::cylinder(1000.0, 0.1, 0.0, 0.4).to_mass();
        let mass = 1000.0 * std::f64::consts::PI * 0.01 * 0.4;
        assert!((m.mass - mass).abs() < 1e-9);
        assert!((m.centre_of_mass - Vector::new(0.0, 0.0, 0.2)).length() < 1e-12);
        let ixx = mass * (3.0 * 0.01 + 0.16) / 12.0;
        assert!((m.inertia[0][0] - ixx).abs() < 1e-9 * ixx);
        assert!((m.inertia[1][1] - ixx).abs() < 1e-9 * ixx);
        assert!((m.inertia[2][2] - mass * 0.01 / 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_handle_integral_matches_a_straight_capsule() {
        // the handle's integration on one capsule far from the body: a
        // capsule of radius t and length l has volume π t² l + 4/3 π t³
        let (t, l) = (0.006f64, 0.05f64);
        let exact = std::f64::consts::PI * t * t * l + 4.0 / 3.0 * std::f64::consts::PI * t.powi(3);
        let bars = [((0.2, 0.0), (0.2 + l, 0.0))];
        let mut v = 0.0;
        let n = 2000;
        let (a0, a1, z0, z1) = (0.2 - t, 0.2 + l + t, -t, t);
        let (da, dz) = ((a1 - a0) / n as f64, (z1 - z0) / n as f64);
        for i in 0..n {
            for k in 0..n {
                let a = a0 + (i as f64 + 0.5) * da;
                let z = z0 + (k as f64 + 0.5) * dz;
                let d = segment_distance(a, z, bars[0].0, bars[0].1);
                if d < t {
                    v += 2.0 * (t * t - d * d).sqrt() * da * dz;
                }
            }
        }
        assert!((v - exact).abs() < 1e-4 * exact, "{v} vs {exact}");
    }

    #[test]
    fn the_default_mug_weighs_about_0_3_kg() {
        let cup = CupGeometry::new(&Cup::default()).expect("default cup");
        let m = ObjectMass::of_cup(&cup, CERAMIC_DENSITY).expect("mass");
        assert!((0.25..0.35).contains(&m.mass), "{}", m.mass);
        // the handle (on +x) pulls the centre off the axis toward it
        assert!(m.centre_of_mass.x > 1e-3, "{:?}", m.centre_of_mass);
        assert!(m.centre_of_mass.y.abs() < 1e-9);
        // the open top puts the centre below half height
        assert!(m.centre_of_mass.z < 0.05);
        m.validate().expect("a valid inertia");
    }
}
