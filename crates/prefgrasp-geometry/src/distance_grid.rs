//! A mesh object's signed distance sampled on a grid: certified bounds on
//! the signed distance of any point in a few dozen operations, where the
//! exact value costs a closest-point search of the mesh (what settling
//! asks of every hand shape's centre, [`crate::clearance`]).
//!
//! The signed distance `δ` of a closed mesh ([`MeshObject::signed_distance`],
//! the smallest over its closed parts) is 1-Lipschitz, so a vertex `v` of
//! the grid with its exact value `δ(v)` bounds every point `p`:
//! `δ(v) - |p - v| ≤ δ(p) ≤ δ(v) + |p - v|`. The bounds returned are the
//! tightest of the eight corners of `p`'s cell: within one cell diagonal of
//! the exact value, and of its sign wherever `p` is farther than that from
//! the surface. The grid covers the mesh's box and two cells around it;
//! outside it, the distance to the mesh's parts' boxes is the lower bound
//! (there is no upper bound).

use parry3d_f64::math::Vector;

use crate::mesh::MeshObject;

/// The most vertices a grid has (about 8 bytes each; building costs a
/// closest-point search per vertex).
const MAX_VERTICES: usize = 24_000;

/// The cells of padding around the mesh's box.
const PAD_CELLS: f64 = 2.0;

/// A grid of exact signed distances of a closed mesh.
#[derive(Debug, Clone)]
pub(crate) struct DistanceGrid {
    /// The corner of the grid's first vertex.
    origin: Vector,
    /// The grid's spacing (m, the same along every axis).
    spacing: f64,
    /// Vertices along x, y, z (each at least 2).
    dims: [usize; 3],
    /// The signed distance at each vertex, x fastest.
    values: Vec<f64>,
}

impl DistanceGrid {
    /// The grid of `mesh` (closed), at the spacing that keeps it within
    /// [`MAX_VERTICES`]; `None` for an open mesh or a degenerate box.
    pub(crate) fn new(mesh: &MeshObject) -> Option<Self> {
        let (lo, hi) = mesh.aabb();
        let size = hi - lo;
        if !(size.is_finite() && size.max_element() > 0.0) {
            return None;
        }
        // the spacing s with (x/s + 2P + 1)(y/s + 2P + 1)(z/s + 2P + 1) at
        // most the budget: from the volume's estimate, grown until it fits
        let padded = |s: f64| size + Vector::splat(2.0 * PAD_CELLS * s);
        let count = |s: f64| -> [usize; 3] {
            let n = padded(s) / s;
            [n.x, n.y, n.z].map(|k| k.ceil() as usize + 1)
        };
        let mut spacing = (size.x.max(1e-6 * size.max_element())
            * size.y.max(1e-6 * size.max_element())
            * size.z.max(1e-6 * size.max_element())
            / MAX_VERTICES as f64)
            .cbrt();
        while count(spacing).iter().product::<usize>() > MAX_VERTICES {
            spacing *= 1.05;
        }
        let dims = count(spacing);
        let origin = lo - Vector::splat(PAD_CELLS * spacing);
        let mut values = Vec::with_capacity(dims.iter().product());
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let v = origin + Vector::new(i as f64, j as f64, k as f64) * spacing;
                    values.push(mesh.signed_distance(v).ok()?);
                }
            }
        }
        Some(Self {
            origin,
            spacing,
            dims,
            values,
        })
    }

    /// Certified `(lower, upper)` bounds on the signed distance of a
    /// finite `p`; `None` outside the grid.
    pub(crate) fn bounds(&self, p: Vector) -> Option<(f64, f64)> {
        let u = (p - self.origin) / self.spacing;
        let mut cell = [0usize; 3];
        for (a, (c, n)) in [u.x, u.y, u.z]
            .into_iter()
            .zip(cell.iter_mut().zip(self.dims))
        {
            if !(a >= 0.0 && a <= (n - 1) as f64) {
                return None;
            }
            *c = (a as usize).min(n - 2);
        }
        let [nx, ny, _] = self.dims;
        let (mut lower, mut upper) = (f64::NEG_INFINITY, f64::INFINITY);
        for dk in 0..2 {
            for dj in 0..2 {
                for di in 0..2 {
                    let (i, j, k) = (cell[0] + di, cell[1] + dj, cell[2] + dk);
                    let g = self.values[i + nx * (j + ny * k)];
                    let v = self.origin + Vector::new(i as f64, j as f64, k as f64) * self.spacing;
                    let d = (p - v).length();
                    lower = lower.max(g - d);
                    upper = upper.min(g + d);
                }
            }
        }
        Some((lower, upper))
    }

    /// The grid's spacing (m).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) fn spacing(&self) -> f64 {
        self.spacing
    }

    /// The vertices along x, y, z.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) fn dims(&self) -> [usize; 3] {
        self.dims
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Cup;
    use crate::cup::CupGeometry;
    use proptest::prelude::*;

    fn cup_mesh() -> MeshObject {
        let cup = CupGeometry::new(&Cup::default()).expect("default cup");
        cup.solid.to_mesh(24).expect("tessellates")
    }

    #[test]
    fn the_grid_fits_its_budget_and_covers_the_mesh() {
        let mesh = cup_mesh();
        let grid = DistanceGrid::new(&mesh).expect("closed mesh");
        let [nx, ny, nz] = grid.dims();
        assert!(nx * ny * nz <= MAX_VERTICES);
        // not far below it either: the spacing grows by 5 % at a time
        assert!(nx * ny * nz > MAX_VERTICES / 2, "{nx} x {ny} x {nz}");
        let (lo, hi) = mesh.aabb();
        for p in [lo, hi, 0.5 * (lo + hi)] {
            assert!(grid.bounds(p).is_some());
        }
        let out = hi + Vector::splat(3.0 * grid.spacing());
        assert!(grid.bounds(out).is_none());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Every bound holds against the exact signed distance, and the
        /// two are within a cell diagonal of each other (twice the
        /// distance to the nearest corner at most, which is at most half
        /// the diagonal).
        #[test]
        fn bounds_hold_and_are_tight(
            pts in proptest::collection::vec(
                [-0.07..0.07f64, -0.07..0.07f64, -0.02..0.13f64], 32)
        ) {
            let mesh = cup_mesh();
            let grid = DistanceGrid::new(&mesh).expect("closed mesh");
            let diagonal = grid.spacing() * 3f64.sqrt();
            for p in pts {
                let p = Vector::from(p);
                let exact = mesh.signed_distance(p).expect("finite");
                let Some((lower, upper)) = grid.bounds(p) else { continue };
                prop_assert!(lower <= exact + 1e-12, "{lower} > {exact} at {p:?}");
                prop_assert!(upper >= exact - 1e-12, "{upper} < {exact} at {p:?}");
                prop_assert!(upper - lower <= diagonal + 1e-12, "{lower}..{upper} wider than {diagonal}");
            }
        }
    }
}
