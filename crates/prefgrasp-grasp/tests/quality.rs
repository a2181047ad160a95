//! Force closure and the Ferrari-Canny ε against hand-worked cases and a
//! brute-force facet enumeration (issue 13).

use std::f64::consts::TAU;

use prefgrasp_grasp::*;
use prefgrasp_kinematics::Vector;
use proptest::prelude::*;

/// A contact on the unit sphere at the origin, at `p` (normalised).
fn on_sphere(p: Vector) -> ContactPoint {
    let n = p.normalize();
    ContactPoint {
        point: n,
        normal: n,
        patch: None,
        link: None,
    }
}

fn quality(contacts: &[ContactPoint], mu: f64) -> GraspQuality {
    let s = QualitySettings {
        friction: mu,
        ..QualitySettings::default()
    };
    grasp_quality(contacts, Vector::ZERO, 1.0, &s).expect("valid input")
}

fn equator(n: usize, phase: f64) -> Vec<ContactPoint> {
    (0..n)
        .map(|k| {
            let a = phase + TAU * k as f64 / n as f64;
            on_sphere(Vector::new(a.cos(), a.sin(), 0.0))
        })
        .collect()
}

#[test]
fn two_antipodal_contacts_are_never_in_force_closure() {
    let c = [on_sphere(Vector::X), on_sphere(-Vector::X)];
    for mu in [0.0, 0.2, 0.5, 1.0, 3.0, 10.0] {
        let q = quality(&c, mu);
        assert!(!q.force_closure, "mu = {mu}");
        assert_eq!(q.epsilon, 0.0);
        // nothing resists torsion about the x axis: the wrenches lie in a
        // 5-D subspace (or less)
        assert!(q.wrench_rank <= 5, "rank {}", q.wrench_rank);
    }
}

#[test]
fn three_contacts_on_the_equator_need_friction() {
    let c = equator(3, 0.3);
    let q = quality(&c, 0.5);
    assert!(q.force_closure);
    assert_eq!(q.wrench_rank, 6);
    // hand-worked upper bounds: the largest torque about z any edge gives is
    // mu * r / rho = 0.5, and the largest force along z is mu = 0.5; the
    // ball cannot reach past either support
    assert!(q.epsilon > 0.0 && q.epsilon <= 0.5 + 1e-12, "{}", q.epsilon);
    // without friction every force passes through the centre: no torque
    let q0 = quality(&c, 0.0);
    assert!(!q0.force_closure);
    assert_eq!(q0.epsilon, 0.0);
    assert!(q0.wrench_rank <= 2);
}

#[test]
fn more_friction_and_more_contacts_never_lower_epsilon() {
    let three = equator(3, 0.0);
    let e_low = quality(&three, 0.3).epsilon;
    let e_mid = quality(&three, 0.5).epsilon;
    assert!(e_low > 0.0 && e_mid >= e_low);
    // four contacts: the three plus the north pole (the hull only grows)
    let mut four = three.clone();
    four.push(on_sphere(Vector::Z));
    let e4 = quality(&four, 0.5).epsilon;
    assert!(e4 >= e_mid - 1e-12, "{e4} < {e_mid}");
    // a regular tetrahedron of contacts is in force closure even at low
    // friction
    let s = 1.0 / 3f64.sqrt();
    let tetra = [
        on_sphere(Vector::new(s, s, s)),
        on_sphere(Vector::new(s, -s, -s)),
        on_sphere(Vector::new(-s, s, -s)),
        on_sphere(Vector::new(-s, -s, s)),
    ];
    let qt = quality(&tetra, 0.2);
    assert!(qt.force_closure);
    assert_eq!(qt.contacts, 4);
    // four contacts on the equator, pairwise antipodal: still nothing but
    // friction resists torsion about z, and friction does
    let q4 = quality(&equator(4, 0.0), 0.5);
    assert!(q4.force_closure);
}

#[test]
fn collinear_contacts_are_degenerate() {
    // three contact points on one line, any normals: no torque about that
    // line can be resisted... the wrench set loses a dimension
    let c: Vec<ContactPoint> = [0.0, 0.5, 1.0]
        .iter()
        .zip([Vector::X, Vector::Y, Vector::new(1.0, 1.0, 1.0).normalize()])
        .map(|(&t, n)| ContactPoint {
            point: Vector::new(0.0, 0.0, -0.5 + t),
            normal: n,
            patch: None,
            link: None,
        })
        .collect();
    for mu in [0.5, 2.0] {
        let q = quality(&c, mu);
        assert!(!q.force_closure);
        assert_eq!(q.epsilon, 0.0);
        assert!(q.wrench_rank <= 5);
    }
    // a single contact and no contact at all
    assert!(!quality(&c[..1], 0.5).force_closure);
    let none = quality(&[], 0.5);
    assert!(!none.force_closure);
    assert_eq!(none.contacts, 0);
}

#[test]
fn torques_scale_with_the_characteristic_length() {
    // the same grasp measured with a larger rho has smaller torque
    // components: epsilon cannot grow past the force-only support (mu)
    let c = equator(3, 0.0);
    let s = QualitySettings::default();
    let e1 = grasp_quality(&c, Vector::ZERO, 1.0, &s).unwrap().epsilon;
    let e10 = grasp_quality(&c, Vector::ZERO, 10.0, &s).unwrap().epsilon;
    assert!(e10 < e1);
}

#[test]
fn bad_input_is_rejected() {
    let c = equator(3, 0.0);
    let s = QualitySettings::default();
    assert!(grasp_quality(&c, Vector::ZERO, 0.0, &s).is_err());
    assert!(grasp_quality(&c, Vector::ZERO, f64::NAN, &s).is_err());
    assert!(grasp_quality(&c, Vector::new(f64::NAN, 0.0, 0.0), 1.0, &s).is_err());
    let mut bad = c.clone();
    bad[0].point.x = f64::INFINITY;
    assert!(grasp_quality(&bad, Vector::ZERO, 1.0, &s).is_err());
    let mut bad = c.clone();
    bad[1].normal = Vector::new(0.0, 0.0, 2.0);
    assert!(grasp_quality(&bad, Vector::ZERO, 1.0, &s).is_err());
    for (field, settings) in [
        (
            "quality.friction",
            QualitySettings {
                friction: -0.1,
                ..s
            },
        ),
        (
            "quality.friction",
            QualitySettings {
                friction: f64::NAN,
                ..s
            },
        ),
        (
            "quality.pyramid_sides",
            QualitySettings {
                pyramid_sides: 2,
                ..s
            },
        ),
    ] {
        match grasp_quality(&c, Vector::ZERO, 1.0, &settings) {
            Err(GraspError::InvalidSetting { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

// ---- brute force -------------------------------------------------------
// Index loops mirror the textbook formulas (cofactors, elimination).

/// The unit normal of the hyperplane through 6 points (None if dependent),
/// by the cofactor expansion of the 5 x 6 difference matrix.
#[allow(clippy::needless_range_loop)]
fn hyperplane(p: &[[f64; 6]; 6]) -> Option<([f64; 6], f64)> {
    let mut m = [[0.0; 6]; 5];
    for i in 0..5 {
        for k in 0..6 {
            m[i][k] = p[i + 1][k] - p[0][k];
        }
    }
    let mut n = [0.0; 6];
    for (col, nk) in n.iter_mut().enumerate() {
        // minor without column `col`
        let mut sub = [[0.0; 5]; 5];
        for i in 0..5 {
            let mut c = 0;
            for k in 0..6 {
                if k != col {
                    sub[i][c] = m[i][k];
                    c += 1;
                }
            }
        }
        let sign = if col % 2 == 0 { 1.0 } else { -1.0 };
        *nk = sign * det5(sub);
    }
    let len = n.iter().map(|x| x * x).sum::<f64>().sqrt();
    if len < 1e-9 {
        return None;
    }
    for x in &mut n {
        *x /= len;
    }
    let b: f64 = n.iter().zip(&p[0]).map(|(a, b)| a * b).sum();
    Some((n, b))
}

#[allow(clippy::needless_range_loop)]
fn det5(mut a: [[f64; 5]; 5]) -> f64 {
    let mut det = 1.0;
    for c in 0..5 {
        let p = (c..5)
            .max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))
            .expect("non-empty range");
        if a[p][c] == 0.0 {
            return 0.0;
        }
        if p != c {
            a.swap(p, c);
            det = -det;
        }
        det *= a[c][c];
        for r in (c + 1)..5 {
            let f = a[r][c] / a[c][c];
            for k in c..5 {
                a[r][k] -= f * a[c][k];
            }
        }
    }
    det
}

/// ε by enumerating every 6-subset whose hyperplane has all points on one
/// side: the smallest distance from the origin to such a supporting
/// hyperplane, 0 if the origin is on or outside one of them (or none).
fn brute_force_epsilon(w: &[[f64; 6]]) -> f64 {
    let n = w.len();
    let mut best = f64::INFINITY;
    let mut found = false;
    let mut idx = [0usize, 1, 2, 3, 4, 5];
    if n < 7 {
        return 0.0;
    }
    loop {
        let pts = idx.map(|i| w[i]);
        if let Some((mut nrm, mut b)) = hyperplane(&pts) {
            let side: Vec<f64> = w
                .iter()
                .map(|p| nrm.iter().zip(p).map(|(a, c)| a * c).sum::<f64>() - b)
                .collect();
            let above = side.iter().any(|&s| s > 1e-9);
            let below = side.iter().any(|&s| s < -1e-9);
            if above != below {
                if above {
                    for x in &mut nrm {
                        *x = -*x;
                    }
                    b = -b;
                }
                // all points satisfy nrm·x <= b; the origin's distance
                found = true;
                best = best.min(b);
            }
        }
        // next combination
        let mut i = 5;
        loop {
            if idx[i] < n - 6 + i {
                idx[i] += 1;
                for j in i + 1..6 {
                    idx[j] = idx[j - 1] + 1;
                }
                break;
            }
            if i == 0 {
                return if found && best > 1e-9 { best } else { 0.0 };
            }
            i -= 1;
        }
    }
}

fn unit(v: (f64, f64, f64)) -> Vector {
    let v = Vector::new(v.0, v.1, v.2);
    if v.length() < 1e-3 {
        Vector::Z
    } else {
        v.normalize()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    /// The hull's ε equals the brute-force ε on random contacts on a sphere
    /// (4-sided pyramids keep the enumeration small).
    #[test]
    fn epsilon_matches_brute_force(
        dirs in proptest::collection::vec((-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64), 2..=4),
        tilt in proptest::collection::vec((-0.3..0.3f64, -0.3..0.3f64), 4),
        mu in 0.1..1.0f64,
    ) {
        let contacts: Vec<ContactPoint> = dirs
            .iter()
            .zip(&tilt)
            .map(|(&d, &(a, b))| {
                let p = unit(d);
                // normals tilted off the radial direction: a general surface
                let n = (p + Vector::new(a, b, 0.0)).normalize();
                ContactPoint { point: p, normal: n, patch: None, link: None }
            })
            .collect();
        let s = QualitySettings { friction: mu, pyramid_sides: 4 };
        let q = grasp_quality(&contacts, Vector::new(0.1, 0.0, -0.05), 1.0, &s).unwrap();
        let w = contact_wrenches(&contacts, Vector::new(0.1, 0.0, -0.05), 1.0, &s).unwrap();
        let bf = brute_force_epsilon(&w);
        prop_assert!((q.epsilon - bf).abs() < 1e-7, "hull {} vs brute force {}", q.epsilon, bf);
        prop_assert_eq!(q.force_closure, bf > 0.0);
    }
}

#[test]
fn epsilon_matches_brute_force_with_eight_sided_pyramids() {
    // three contacts, 24 wrenches, 134 596 subsets
    let contacts = [
        on_sphere(Vector::new(1.0, 0.2, 0.1)),
        on_sphere(Vector::new(-0.5, 0.9, -0.2)),
        on_sphere(Vector::new(-0.4, -0.8, 0.3)),
    ];
    let s = QualitySettings::default();
    let q = grasp_quality(&contacts, Vector::ZERO, 1.0, &s).unwrap();
    let w = contact_wrenches(&contacts, Vector::ZERO, 1.0, &s).unwrap();
    assert_eq!(w.len(), 24);
    let bf = brute_force_epsilon(&w);
    assert!(bf > 0.0);
    assert!((q.epsilon - bf).abs() < 1e-9, "{} vs {bf}", q.epsilon);
}
