//! The feasible set of eq. 9, 11 and 14: the box `L_a <= R_a <= U_a` and a
//! unit palm direction; checks of bounds and projections onto the set.

use prefgrasp_kinematics::AttributeBounds;
use prefgrasp_kinematics::attributes::{ATTRIBUTE_NAMES, PALM_DIRECTION};

use crate::error::{ControlError, Result};
use crate::gaussian::{Attr, DIM};

/// Tolerance on `|palm direction| = 1` of every returned grasp.
pub const UNIT_TOLERANCE: f64 = 1e-12;

/// Checks bounds: finite, `lower <= upper`, and some unit palm direction
/// inside the palm-direction box.
///
/// # Errors
/// [`ControlError::NonFinite`], [`ControlError::InvertedBounds`],
/// [`ControlError::InfeasibleBounds`].
pub fn validate_bounds(bounds: &AttributeBounds) -> Result<()> {
    for (what, v) in [
        ("bounds.lower", &bounds.lower),
        ("bounds.upper", &bounds.upper),
    ] {
        if let Some((index, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(ControlError::NonFinite { what, index, value });
        }
    }
    for a in 0..DIM {
        if bounds.lower[a] > bounds.upper[a] {
            return Err(ControlError::InvertedBounds {
                attribute: ATTRIBUTE_NAMES[a],
                lower: bounds.lower[a],
                upper: bounds.upper[a],
            });
        }
    }
    let (mut near, mut far) = (0.0, 0.0);
    for i in PALM_DIRECTION {
        let (lo, hi) = (bounds.lower[i], bounds.upper[i]);
        near += 0.0_f64.clamp(lo, hi).powi(2);
        far += lo.abs().max(hi.abs()).powi(2);
    }
    if near > 1.0 || far < 1.0 {
        return Err(ControlError::InfeasibleBounds {
            reason: format!(
                "the box's squared distance to the origin spans [{near}, {far}], which excludes 1"
            ),
        });
    }
    Ok(())
}

fn clamp3(v: [f64; 3], s: f64, lo: &[f64], hi: &[f64]) -> [f64; 3] {
    [0, 1, 2].map(|i| (s * v[i]).clamp(lo[i], hi[i]))
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The unit vector inside the box `[lo, hi]` nearest to `v`: `clamp(s v)`
/// with the scale `s > 0` that gives unit length (the stationary point of
/// the projection; the nearest point whenever the box contains the
/// origin, as the default `[-1, 1]^3` does). When no positive scale reaches
/// unit length (a box that excludes the origin and lies against `v`), a
/// unit point of the box on the segment to its farthest corner.
/// The box must meet the unit sphere ([`validate_bounds`]).
pub(crate) fn project_direction(v: [f64; 3], lo: &[f64], hi: &[f64]) -> [f64; 3] {
    // Only the direction of v matters: rescale so tiny vectors do not
    // underflow.
    let big = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let v = if big > 0.0 { v.map(|x| x / big) } else { v };
    let n = norm3(v);
    if n > 0.0 {
        let u = [v[0] / n, v[1] / n, v[2] / n];
        if (0..3).all(|i| u[i] >= lo[i] && u[i] <= hi[i]) {
            return u;
        }
    }
    // The limit of clamp(s v) as s grows: the box face v points to.
    let far: [f64; 3] = [0, 1, 2].map(|i| {
        if v[i] > 0.0 {
            hi[i]
        } else if v[i] < 0.0 {
            lo[i]
        } else {
            0.0_f64.clamp(lo[i], hi[i])
        }
    });
    let (mut a, mut b);
    let point: Box<dyn Fn(f64) -> [f64; 3] + '_>;
    if n > 0.0 && norm3(far) >= 1.0 {
        // Bisection on s: |clamp(s v)| is non-decreasing in s >= 0.
        a = 0.0;
        b = 1.0 / n;
        for _ in 0..2100 {
            if norm3(clamp3(v, b, lo, hi)) >= 1.0 {
                break;
            }
            b *= 2.0;
        }
        point = Box::new(move |s| clamp3(v, s, lo, hi));
    } else {
        let corner: [f64; 3] = [0, 1, 2].map(|i| {
            if hi[i].abs() >= lo[i].abs() {
                hi[i]
            } else {
                lo[i]
            }
        });
        a = 0.0;
        b = 1.0;
        point = Box::new(move |t| [0, 1, 2].map(|i| far[i] + t * (corner[i] - far[i])));
    }
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if norm3(point(m)) < 1.0 {
            a = m;
        } else {
            b = m;
        }
        if b - a <= f64::EPSILON * b {
            break;
        }
    }
    let p = point(b);
    // Final renormalisation is safe when it stays in the box.
    let n = norm3(p);
    let q = [p[0] / n, p[1] / n, p[2] / n];
    if (0..3).all(|i| q[i] >= lo[i] && q[i] <= hi[i]) {
        q
    } else {
        p
    }
}

/// The nearest feasible point to `x`: every attribute clamped into its
/// bounds, the palm direction projected onto the unit sphere inside its
/// box (the mimic strategy, eq. 11 with bounds). Bounds must be valid.
pub fn project(x: &Attr, bounds: &AttributeBounds) -> Attr {
    let mut out = [0.0; DIM];
    for a in 0..DIM {
        out[a] = x[a].clamp(bounds.lower[a], bounds.upper[a]);
    }
    let d = project_direction(
        [x[0], x[1], x[2]],
        &bounds.lower[PALM_DIRECTION],
        &bounds.upper[PALM_DIRECTION],
    );
    out[PALM_DIRECTION].copy_from_slice(&d);
    out
}

/// Euclidean projection of `y` onto the linearised feasible set at the
/// feasible point `x`: the box, and the tangent plane `u·(y_dir - x_dir) = 0`
/// of the unit sphere (`u = x_dir`).
pub(crate) fn project_linearised(y: &Attr, x: &Attr, bounds: &AttributeBounds) -> Attr {
    let mut out = [0.0; DIM];
    for a in 0..DIM {
        out[a] = y[a].clamp(bounds.lower[a], bounds.upper[a]);
    }
    let u = [x[0], x[1], x[2]];
    let at = |nu: f64| -> ([f64; 3], f64) {
        let p = [0, 1, 2].map(|i| (y[i] - nu * u[i]).clamp(bounds.lower[i], bounds.upper[i]));
        let phi = (0..3).map(|i| u[i] * (p[i] - x[i])).sum::<f64>();
        (p, phi)
    };
    // phi(nu) is non-increasing; find its root.
    let (mut a, mut b) = (-1.0, 1.0);
    while at(a).1 < 0.0 && a > -1e12 {
        a *= 2.0;
    }
    while at(b).1 > 0.0 && b < 1e12 {
        b *= 2.0;
    }
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        if at(m).1 > 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    let (p, _) = at(0.5 * (a + b));
    out[PALM_DIRECTION].copy_from_slice(&p);
    out
}

/// Largest violation of the feasible set at `x`: bounds, and `| |dir| - 1 |`.
pub fn violation(x: &Attr, bounds: &AttributeBounds) -> f64 {
    let n = norm3([x[0], x[1], x[2]]);
    bounds.violation(x).max((n - 1.0).abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> AttributeBounds {
        let mut lower = [-0.2; DIM];
        let mut upper = [0.2; DIM];
        for i in PALM_DIRECTION {
            lower[i] = -1.0;
            upper[i] = 1.0;
        }
        lower[6] = 0.0;
        upper[6] = 1.0;
        AttributeBounds { lower, upper }
    }

    #[test]
    fn projection_hand_worked() {
        let b = unit_box();
        let x = [3.0, 0.0, 4.0, 0.5, -0.1, -0.3, 1.5, 0.0, 0.1];
        let p = project(&x, &b);
        assert_eq!(p, [0.6, 0.0, 0.8, 0.2, -0.1, -0.2, 1.0, 0.0, 0.1]);
        // A box that keeps z >= 0.5 : (1, 0, 0) goes to (√0.75, 0, 0.5).
        let mut b2 = b;
        b2.lower[2] = 0.5;
        let p = project(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], &b2);
        assert!(
            (p[0] - 0.75f64.sqrt()).abs() < 1e-12 && (p[2] - 0.5).abs() < 1e-12,
            "{p:?}"
        );
        assert!(violation(&p, &b2) < 1e-12);
        // Against the box: v = (0, 0, -1), z in [0.5, 1].
        let p = project(&[0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], &b2);
        assert!(violation(&p, &b2) < 1e-12, "{p:?}");
    }

    #[test]
    fn tiny_and_axis_directions_project_without_nan() {
        let mut b = unit_box();
        b.lower[2] = 0.5;
        for v in [[1e-200, 0.0, 0.0], [0.0, 0.0, -1e-12], [0.0, 1e-320, 0.0]] {
            let p = project(&[v[0], v[1], v[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], &b);
            assert!(violation(&p, &b) < 1e-12, "{v:?} -> {p:?}");
        }
    }

    proptest::proptest! {
        #[test]
        fn projection_is_always_feasible(
            v in proptest::array::uniform3(-2.0f64..2.0),
            lo in proptest::array::uniform3(-1.0f64..0.9),
            w in proptest::array::uniform3(0.05f64..2.0),
            scale in -300i32..3,
        ) {
            let mut b = unit_box();
            for i in 0..3 {
                b.lower[i] = lo[i];
                b.upper[i] = (lo[i] + w[i]).min(1.0);
            }
            proptest::prop_assume!(validate_bounds(&b).is_ok());
            let s = 10f64.powi(scale);
            let x = [v[0] * s, v[1] * s, v[2] * s, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
            let p = project(&x, &b);
            proptest::prop_assert!(violation(&p, &b) < 1e-12, "{:?} -> {:?}", x, p);
        }
    }

    #[test]
    fn bounds_are_checked() {
        let mut b = unit_box();
        assert!(validate_bounds(&b).is_ok());
        b.lower[4] = 0.3;
        assert!(matches!(
            validate_bounds(&b),
            Err(ControlError::InvertedBounds {
                attribute: "palm_centre_y",
                ..
            })
        ));
        let mut b = unit_box();
        for i in PALM_DIRECTION {
            b.lower[i] = 0.7;
        }
        assert!(matches!(
            validate_bounds(&b),
            Err(ControlError::InfeasibleBounds { .. })
        ));
        let mut b = unit_box();
        b.upper[0] = f64::NAN;
        assert!(matches!(
            validate_bounds(&b),
            Err(ControlError::NonFinite { .. })
        ));
    }

    #[test]
    fn linearised_projection_stays_on_tangent_plane() {
        let b = unit_box();
        let x = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0];
        let y = [0.3, 0.1, 2.0, 0.5, 0.0, 0.0, 0.5, 0.0, 0.0];
        let p = project_linearised(&y, &x, &b);
        assert!((p[2] - 1.0).abs() < 1e-9 && (p[0] - 0.3).abs() < 1e-12 && p[3] == 0.2);
    }
}
