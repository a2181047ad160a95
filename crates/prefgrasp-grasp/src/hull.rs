//! A convex hull in 6-D wrench space (quickhull), only as much of it as
//! grasp quality needs: the facets' hyperplanes.
//!
//! The point sets are small (8 friction-pyramid edges per contact, a few
//! contacts), so the hull keeps a flat list of simplicial facets and finds
//! the horizon by counting ridges: a ridge of a visible facet that no other
//! visible facet shares lies on the horizon. Points within `eps` of a
//! facet's plane count as on it (not outside), which keeps coplanar sets
//! (common for symmetric contacts) from creating slivers.

/// The dimension of wrench space.
pub(crate) const D: usize = 6;

/// A facet: its vertices (indices into the points) and its hyperplane
/// `normal · x = offset`, `normal` unit and pointing out of the hull.
#[derive(Debug, Clone)]
pub(crate) struct Facet {
    pub vertices: [usize; D],
    pub normal: [f64; D],
    pub offset: f64,
    outside: Vec<usize>,
}

fn dot(a: &[f64; D], b: &[f64; D]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn sub(a: &[f64; D], b: &[f64; D]) -> [f64; D] {
    let mut out = [0.0; D];
    for k in 0..D {
        out[k] = a[k] - b[k];
    }
    out
}

/// Takes from `d` its components along the orthonormal `basis`, in
/// order, and then once more (Gram-Schmidt with one reorthogonalisation:
/// the second pass removes what rounding left of the first).
fn orthogonalise(d: &mut [f64; D], basis: &[[f64; D]]) {
    for _ in 0..2 {
        for b in basis {
            let f = dot(d, b);
            for k in 0..D {
                d[k] -= f * b[k];
            }
        }
    }
}

/// Row-reduces `rows` (each of length D) in place with partial pivoting and
/// returns the rank found above `tol` (relative to the largest entry).
fn rank(rows: &mut [[f64; D]], tol: f64) -> usize {
    let scale = rows
        .iter()
        .flat_map(|r| r.iter())
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    if scale == 0.0 {
        return 0;
    }
    let mut r = 0;
    for c in 0..D {
        if r == rows.len() {
            break;
        }
        let Some(p) =
            (r..rows.len()).max_by(|&a, &b| rows[a][c].abs().total_cmp(&rows[b][c].abs()))
        else {
            break;
        };
        if rows[p][c].abs() <= tol * scale {
            continue;
        }
        rows.swap(r, p);
        let pivot = rows[r];
        for row in rows.iter_mut().skip(r + 1) {
            let f = row[c] / pivot[c];
            for (x, p) in row.iter_mut().zip(&pivot).skip(c) {
                *x -= f * p;
            }
        }
        r += 1;
    }
    r
}

/// The affine rank of a point set (the dimension of its affine hull).
pub(crate) fn affine_rank(points: &[[f64; D]], tol: f64) -> usize {
    let Some(first) = points.first() else {
        return 0;
    };
    let mut rows: Vec<[f64; D]> = points[1..].iter().map(|p| sub(p, first)).collect();
    rank(&mut rows, tol)
}

/// The unit normal of the hyperplane through `D` points (a vector orthogonal
/// to the `D - 1` differences), by Gram-Schmidt on the differences and then
/// on the unit vector that keeps the largest residual. `None` if the points
/// are affinely dependent.
fn plane_normal(points: &[[f64; D]], vertices: &[usize; D]) -> Option<[f64; D]> {
    let o = &points[vertices[0]];
    let mut store = [[0.0; D]; D - 1];
    let mut scale = 0.0_f64;
    for (m, &v) in vertices[1..].iter().enumerate() {
        let mut d = sub(&points[v], o);
        let len0 = dot(&d, &d).sqrt();
        scale = scale.max(len0);
        orthogonalise(&mut d, &store[..m]);
        let len = dot(&d, &d).sqrt();
        if len.is_nan() || len <= 1e-12 * scale.max(1e-300) {
            return None;
        }
        for x in &mut d {
            *x /= len;
        }
        store[m] = d;
    }
    let basis = &store;
    // the unit vector with the largest residual gives the normal: with an
    // orthonormal basis, the residual of axis k has squared length
    // 1 - sum_b b_k^2, so only that axis is projected
    let axis = (0..D)
        .map(|k| (k, basis.iter().map(|b| b[k] * b[k]).sum::<f64>()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)?;
    let mut n = [0.0; D];
    n[axis] = 1.0;
    orthogonalise(&mut n, basis);
    let len = dot(&n, &n).sqrt();
    if len.is_nan() || len <= 1e-9 {
        return None;
    }
    for x in &mut n {
        *x /= len;
    }
    Some(n)
}

/// A facet through `vertices`, oriented away from `interior`.
fn make_facet(points: &[[f64; D]], vertices: [usize; D], interior: &[f64; D]) -> Option<Facet> {
    let mut normal = plane_normal(points, &vertices)?;
    let mut offset = dot(&normal, &points[vertices[0]]);
    if dot(&normal, interior) > offset {
        for x in &mut normal {
            *x = -*x;
        }
        offset = -offset;
    }
    Some(Facet {
        vertices,
        normal,
        offset,
        outside: Vec::new(),
    })
}

/// The facets of the convex hull of `points`, or `None` when the points do
/// not span 6-D (their hull has no interior) or the construction meets a
/// numerically degenerate step.
///
/// `eps` is the distance within which a point counts as on a facet's plane.
#[cfg(test)]
pub(crate) fn hull_facets(points: &[[f64; D]], eps: f64) -> Option<Vec<Facet>> {
    quickhull(points, eps, false).map(|(facets, _)| facets)
}

/// When the origin is strictly inside the convex hull of `points`, the
/// smallest offset of a hull facet (the distance from the origin to the
/// hull's boundary); otherwise the offset of some facet the origin is
/// beyond or on (`<= 0`, not necessarily the smallest). `None` when the points do
/// not span 6-D or the construction meets a degenerate step.
///
/// Quickhull may expand the facets with outside points in any order; this
/// one always expands the facet of the smallest offset and stops as soon
/// as that facet has none. That facet is then a facet of the hull, and no
/// other is nearer: every other facet of the polytope built so far is at
/// least as far, and the hull contains that polytope, so (with the origin
/// inside it) the hull's boundary is no nearer than the polytope's; with
/// the origin beyond or on that facet, it is not strictly inside. Only
/// the facets near the origin are refined, which is what the Ferrari-Canny
/// ε needs (the idea of the expanding polytope algorithm).
pub(crate) fn nearest_facet_offset(points: &[[f64; D]], eps: f64) -> Option<f64> {
    quickhull(points, eps, true).map(|(_, nearest)| nearest)
}

/// Quickhull; with `nearest_first`, expands the facet of the smallest
/// offset and stops once it has no outside points (the facets returned are
/// then those built so far). Returns the facets and the smallest offset.
fn quickhull(points: &[[f64; D]], eps: f64, nearest_first: bool) -> Option<(Vec<Facet>, f64)> {
    if points.len() < D + 1 {
        return None;
    }
    // initial simplex: greedily the points farthest from the span so far
    let mut simplex: Vec<usize> = Vec::with_capacity(D + 1);
    let first = (0..points.len()).max_by(|&a, &b| points[a][0].total_cmp(&points[b][0]))?;
    simplex.push(first);
    let mut basis: Vec<[f64; D]> = Vec::new();
    for _ in 0..D {
        let o = &points[simplex[0]];
        let mut best: Option<(usize, f64, [f64; D])> = None;
        for (i, p) in points.iter().enumerate() {
            if simplex.contains(&i) {
                continue;
            }
            let mut d = sub(p, o);
            orthogonalise(&mut d, &basis);
            let len = dot(&d, &d).sqrt();
            if best.as_ref().is_none_or(|(_, l, _)| len > *l) {
                best = Some((i, len, d));
            }
        }
        let (i, len, mut d) = best?;
        if len.is_nan() || len <= eps {
            return None;
        }
        for x in &mut d {
            *x /= len;
        }
        basis.push(d);
        simplex.push(i);
    }
    let mut interior = [0.0; D];
    for &i in &simplex {
        for k in 0..D {
            interior[k] += points[i][k] / (D + 1) as f64;
        }
    }
    let mut facets: Vec<Facet> = Vec::new();
    for skip in 0..=D {
        let mut v = [0usize; D];
        let mut n = 0;
        for (j, &s) in simplex.iter().enumerate() {
            if j != skip {
                v[n] = s;
                n += 1;
            }
        }
        v.sort_unstable();
        facets.push(make_facet(points, v, &interior)?);
    }
    // outside sets
    for (i, p) in points.iter().enumerate() {
        if simplex.contains(&i) {
            continue;
        }
        assign(&mut facets, i, p, eps);
    }
    // expand
    let mut guard = 0usize;
    loop {
        let height = |f: &Facet, i: usize| dot(&f.normal, &points[i]) - f.offset;
        let apex = if nearest_first {
            // the nearest facet, and the point farthest above it among all
            // (a point above it may sit in another facet's outside set:
            // a facet without outside points is final only once no point
            // is above it)
            let f = facets.iter().min_by(|a, b| a.offset.total_cmp(&b.offset))?;
            let (apex, h) = (0..points.len())
                .map(|i| (i, height(f, i)))
                .max_by(|a, b| a.1.total_cmp(&b.1))?;
            if h <= eps {
                break;
            }
            apex
        } else {
            let Some(f) = facets.iter().find(|f| !f.outside.is_empty()) else {
                break;
            };
            *f.outside
                .iter()
                .max_by(|&&a, &&b| height(f, a).total_cmp(&height(f, b)))?
        };
        guard += 1;
        if guard > 100_000 {
            return None;
        }
        let p = &points[apex];
        let visible: Vec<usize> = (0..facets.len())
            .filter(|&k| dot(&facets[k].normal, p) - facets[k].offset > eps)
            .collect();
        // horizon ridges: those of visible facets that only one of them has
        let mut ridges: Vec<[usize; D - 1]> = Vec::new();
        for &k in &visible {
            let v = facets[k].vertices;
            for skip in 0..D {
                let mut r = [0usize; D - 1];
                let mut n = 0;
                for (j, &x) in v.iter().enumerate() {
                    if j != skip {
                        r[n] = x;
                        n += 1;
                    }
                }
                ridges.push(r);
            }
        }
        ridges.sort_unstable();
        let mut horizon: Vec<[usize; D - 1]> = Vec::new();
        let mut i = 0;
        while i < ridges.len() {
            let mut j = i + 1;
            while j < ridges.len() && ridges[j] == ridges[i] {
                j += 1;
            }
            if j - i == 1 {
                horizon.push(ridges[i]);
            }
            i = j;
        }
        let mut orphans: Vec<usize> = Vec::new();
        for &k in visible.iter().rev() {
            let f = facets.swap_remove(k);
            orphans.extend(f.outside.into_iter().filter(|&o| o != apex));
        }
        let start = facets.len();
        for r in horizon {
            let mut v = [0usize; D];
            v[..D - 1].copy_from_slice(&r);
            v[D - 1] = apex;
            v.sort_unstable();
            // a sliver (apex on the ridge's span) is dropped: its
            // neighbours cover it within eps
            if let Some(f) = make_facet(points, v, &interior) {
                facets.push(f);
            }
        }
        if facets.len() == start {
            return None;
        }
        for o in orphans {
            let q = &points[o];
            let mut best: Option<(usize, f64)> = None;
            for (k, f) in facets.iter().enumerate().skip(start) {
                let d = dot(&f.normal, q) - f.offset;
                if d > eps && best.is_none_or(|(_, b)| d > b) {
                    best = Some((k, d));
                }
            }
            if let Some((k, _)) = best {
                facets[k].outside.push(o);
            }
        }
    }
    let nearest = facets
        .iter()
        .map(|f| f.offset)
        .fold(f64::INFINITY, f64::min);
    Some((facets, nearest))
}

fn assign(facets: &mut [Facet], i: usize, p: &[f64; D], eps: f64) {
    let mut best: Option<(usize, f64)> = None;
    for (k, f) in facets.iter().enumerate() {
        let d = dot(&f.normal, p) - f.offset;
        if d > eps && best.is_none_or(|(_, b)| d > b) {
            best = Some((k, d));
        }
    }
    if let Some((k, _)) = best {
        facets[k].outside.push(i);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cross_polytope() -> Vec<[f64; D]> {
        let mut pts = Vec::new();
        for k in 0..D {
            for s in [-1.0, 1.0] {
                let mut p = [0.0; D];
                p[k] = s;
                pts.push(p);
            }
        }
        pts
    }

    #[test]
    fn cross_polytope_has_64_facets_at_distance_one_over_sqrt6() {
        let pts = cross_polytope();
        let facets = hull_facets(&pts, 1e-12).expect("full-dimensional");
        assert_eq!(facets.len(), 64);
        for f in &facets {
            assert!((f.offset - 1.0 / 6f64.sqrt()).abs() < 1e-12);
        }
    }

    #[test]
    fn interior_points_do_not_change_the_hull() {
        let mut pts = cross_polytope();
        pts.push([0.1, -0.1, 0.05, 0.0, 0.02, 0.0]);
        pts.push([0.0; D]);
        let facets = hull_facets(&pts, 1e-12).expect("full-dimensional");
        assert_eq!(facets.len(), 64);
    }

    /// The early-stopping search gives the full hull's smallest offset when
    /// the origin is inside, and a non-positive one when it is not, on
    /// random sets around the origin and beside it, some with coplanar
    /// groups.
    #[test]
    fn nearest_facet_is_the_full_hulls_nearest() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut inside, mut outside) = (0, 0);
        for case in 0..300 {
            let n = 7 + case % 30;
            let shift = if case % 3 == 0 { 0.8 } else { 0.0 };
            let mut pts: Vec<[f64; D]> = (0..n)
                .map(|_| {
                    let mut p = [0.0; D];
                    for x in &mut p {
                        *x = 2.0 * uniform() - 1.0;
                    }
                    p[0] += shift;
                    p
                })
                .collect();
            if case % 5 == 0 {
                // a coplanar group: copies with one coordinate pinned
                let extra: Vec<[f64; D]> = pts
                    .iter()
                    .take(6)
                    .map(|p| {
                        let mut q = *p;
                        q[2] = 1.0;
                        q
                    })
                    .collect();
                pts.extend(extra);
            }
            let full = hull_facets(&pts, 1e-12)
                .map(|f| f.iter().map(|f| f.offset).fold(f64::INFINITY, f64::min));
            let nearest = nearest_facet_offset(&pts, 1e-12);
            match (full, nearest) {
                (Some(a), Some(b)) if a > 1e-9 => {
                    assert!((a - b).abs() < 1e-9, "case {case}: {a} vs {b}");
                    inside += 1;
                }
                (Some(a), Some(b)) => {
                    // the origin outside: some facet it is beyond
                    assert!(a <= b + 1e-12 && b <= 1e-9, "case {case}: {a} vs {b}");
                    outside += 1;
                }
                (None, None) => {}
                other => panic!("case {case}: {other:?}"),
            }
        }
        assert!(
            inside > 50 && outside > 20,
            "{inside} sets with the origin inside, {outside} outside"
        );
    }

    #[test]
    fn flat_sets_have_no_hull() {
        let mut pts = cross_polytope();
        for p in &mut pts {
            p[5] = 0.0;
        }
        assert_eq!(affine_rank(&pts, 1e-12), 5);
        assert!(hull_facets(&pts, 1e-12).is_none());
    }
}
