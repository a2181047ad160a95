//! The cup as a mesh (`CupSolid::to_mesh`) against the parametric cup's
//! exact signed distance, ray casts and volume, within the proven
//! tessellation bound. (The shipped bottle against its generator: the
//! workspace's `tests/custom_object.rs`, which ships with the file.)

use std::f64::consts::PI;

use prefgrasp_geometry::{Cup, CupSolid};
use prefgrasp_kinematics::Vector;

/// Rounding allowance on top of the proven bound (m).
const ROUND: f64 = 1e-12;

/// A small seeded generator (xorshift64*), uniform in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }

    /// A point of the box around the default cup (its handle on +x).
    fn around_cup(&mut self) -> Vector {
        Vector::new(
            self.range(-0.06, 0.09),
            self.range(-0.06, 0.06),
            self.range(-0.02, 0.12),
        )
    }
}

fn cup() -> CupSolid {
    CupSolid::new(&Cup::default()).expect("the default cup is valid")
}

#[test]
fn bound_is_the_body_sagitta_and_shrinks_fourfold() {
    let c = cup();
    // The body's radius (0.04) dominates the bars' two sagittas (0.006 each).
    for n in [64, 128] {
        let body = 0.04 * (1.0 - (PI / n as f64).cos());
        assert!((c.tessellation_error(n) - body).abs() <= 1e-18, "{n}");
    }
    let ratio = c.tessellation_error(64) / c.tessellation_error(128);
    assert!((ratio - 4.0).abs() < 0.01, "{ratio}");
    // 48 µm at 64 segments, 12 µm at 128.
    assert!((c.tessellation_error(64) - 4.818e-5).abs() < 1e-8);
    assert!(c.tessellation_error(2).is_infinite());
    assert!(c.to_mesh(2).is_err());
}

#[test]
fn cup_mesh_is_four_closed_parts() {
    let c = cup();
    for n in [64, 128] {
        let m = c.to_mesh(n).expect("valid");
        assert!(m.is_closed());
        assert!(!m.flipped());
        assert_eq!(m.component_count(), 4);
        // Body: 4 rings of n plus 2 poles; each bar: 2 n/4 rings of n (two
        // quarter circles of n/4 steps, the poles apart) plus 2 poles.
        let bar = 2 * (n / 4) * n + 2;
        assert_eq!(m.vertices().len(), 4 * n + 2 + 3 * bar);
    }
}

#[test]
fn cup_mesh_distance_within_the_bound() {
    let c = cup();
    let mut errors = Vec::new();
    for n in [64, 128] {
        let m = c.to_mesh(n).expect("valid");
        let bound = c.tessellation_error(n);
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ n as u64);
        let (mut outside, mut inside, mut worst) = (0, 0, 0.0f64);
        for _ in 0..2000 {
            let p = rng.around_cup();
            let exact = c.sdf(p);
            let mesh = m.signed_distance(p).expect("closed");
            let err = (mesh - exact).abs();
            worst = worst.max(err);
            // The bound holds everywhere (both are minima over the same
            // four parts); outside the material it is the error to the true
            // distance.
            assert!(err <= bound + ROUND, "{n} {p:?}: mesh {mesh}, cup {exact}");
            if exact.abs() > bound + ROUND {
                assert_eq!(mesh > 0.0, exact > 0.0, "{n} {p:?}: {mesh} vs {exact}");
            }
            if exact > 0.0 {
                outside += 1;
            } else {
                inside += 1;
            }
        }
        // The box samples both sides (the material is some 6% of it).
        assert!(outside > 1500 && inside > 20, "{outside} {inside}");
        errors.push(worst);
        eprintln!("{n} segments: bound {bound:.3e}, worst sampled error {worst:.3e}");
    }
    // The measured error shrinks too (by about 4).
    assert!(errors[1] < 0.5 * errors[0], "{errors:?}");
}

/// Points near the surface, where the error is largest: on the rim's outer
/// edge between two vertex columns and on the inner wall's chord middle.
#[test]
fn cup_mesh_error_at_hand_worked_points() {
    let c = cup();
    let n = 64;
    let m = c.to_mesh(n).expect("valid");
    let sag = 1.0 - (PI / n as f64).cos();
    let half = PI / n as f64;
    // Opposite the handle, between two vertex columns.
    let dir = Vector::new(-half.cos(), half.sin(), 0.0);
    // The outer surface's point at mid-azimuth, half height: the mesh face
    // is the chord, r sag inward, so the true point is outside the mesh by
    // that much (and nothing else is nearer).
    let p = dir * c.radius + Vector::Z * 0.03;
    let d = m.signed_distance(p).expect("closed");
    assert!((d - c.radius * sag).abs() <= 1e-12, "{d}");
    // The inner wall's point at mid-azimuth is inside the mesh material by
    // ri sag (the chord stands into the cavity).
    let p = dir * c.inner_radius + Vector::Z * 0.03;
    let d = m.signed_distance(p).expect("closed");
    assert!((d + c.inner_radius * sag).abs() <= 1e-12, "{d}");
}

#[test]
fn cup_mesh_rays_hit_the_cup_surface() {
    let c = cup();
    for n in [64, 128] {
        let m = c.to_mesh(n).expect("valid");
        let bound = c.tessellation_error(n);
        let mut rng = Rng(42 + n as u64);
        let (mut hits, mut grazing) = (0, 0);
        for _ in 0..2000 {
            // From a sphere of radius 0.2 about the cup towards its box.
            let u = Vector::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
            if u.length() < 0.1 {
                continue;
            }
            let o = c.bounding_centre + u.normalize() * 0.2;
            let d = rng.around_cup() - o;
            // The mesh and the exact cup disagree on hitting only for rays
            // that graze the surface within the bound.
            let exact = c.cast(o, d);
            let Some((t, normal)) = m.cast_ray_normal(o, d) else {
                grazing += usize::from(exact.is_some());
                continue;
            };
            grazing += usize::from(exact.is_none());
            hits += 1;
            let hit = o + d * t;
            // The first hit is on the union's surface: the cup's sdf there
            // is within the bound of 0.
            let s = c.sdf(hit);
            assert!(
                s.abs() <= bound + ROUND,
                "{n}: {o:?} {d:?}: hit {hit:?} at sdf {s}"
            );
            // From outside, the ray meets the outward side of the face.
            assert!(
                normal.dot(d) <= 0.0,
                "{n}: normal {normal:?} along the ray {d:?}"
            );
            assert!((normal.length() - 1.0).abs() < 1e-12);
            assert_eq!(m.cast_ray(o, d), Some(t));
        }
        eprintln!("{n} segments: {hits} ray hits, {grazing} hit/miss disagreements");
        assert!(hits > 1000 && grazing < hits / 100, "{hits} {grazing}");
    }
}

#[test]
fn cup_mesh_volume_against_the_analytic_parts() {
    let c = cup();
    for n in [64, 128] {
        let nf = n as f64;
        let m = c.to_mesh(n).expect("valid");
        let (r, ri, h, f) = (c.radius, c.inner_radius, c.height, c.floor);
        // The body mesh is the true body with every circle replaced by its
        // inscribed n-gon: volume times n sin(2π/n) / (2π), exactly.
        let body_true = PI * (r * r * h - ri * ri * (h - f));
        let factor = nf * (2.0 * PI / nf).sin() / (2.0 * PI);
        let body = c.body_mesh(n).expect("valid");
        let bv = body.volume().expect("closed");
        assert!((bv - factor * body_true).abs() <= 1e-12 * body_true, "{n}");
        // The bars: convex, inscribed in their capsules, short of them by
        // less than the capsule's area times its bound.
        let t = c.handle_radius;
        let tb = prefgrasp_geometry::tessellate::capsule_tessellation_error(t, n);
        let mut bars_true = 0.0;
        let mut slack = 0.0;
        for (a, b) in c.handle {
            let len = (b - a).length();
            bars_true += PI * t * t * len + 4.0 / 3.0 * PI * t.powi(3);
            slack += (2.0 * PI * t * len + 4.0 * PI * t * t) * tb;
        }
        // The mesh's volume is the sum of its four parts (overlaps counted
        // once per part), as is `body_true + bars_true`.
        let mv = m.volume().expect("closed");
        let bars = mv - bv;
        assert!(
            bars < bars_true && bars_true - bars <= slack,
            "{n}: {bars} vs {bars_true}"
        );
        let total_true = body_true + bars_true;
        let error = total_true - mv;
        assert!(error > 0.0 && error <= (1.0 - factor) * body_true + slack + 1e-15);
        eprintln!(
            "{n} segments: volume {mv:.6e} m³, analytic parts {total_true:.6e} m³ (rel. {:.2e})",
            error / total_true
        );
    }
}
