//! 4x4 homogeneous matrices and poses, without Python: the binding and
//! the Rust reference (python/examples/reference.rs, which includes this
//! file) convert the same way, so both assist on the same command to the bit.

use prefgrasp::kinematics::parry3d_f64::math::Matrix;
use prefgrasp::kinematics::{Pose, Rotation, Vector};

/// The pose of a row-major 4x4 matrix; the reason when it is not one.
///
/// # Errors
/// A message for a last row other than `[0, 0, 0, 1]` or a 3x3 part that is
/// not a rotation.
pub fn pose_from_rows(m: &[f64]) -> std::result::Result<Pose, String> {
    if m.len() != 16 {
        return Err(format!("expected 16 values, got {}", m.len()));
    }
    if m[12..16] != [0.0, 0.0, 0.0, 1.0] {
        return Err(format!(
            "the last row of a 4x4 pose must be [0, 0, 0, 1], got {:?}",
            &m[12..16]
        ));
    }
    let col = |j: usize| Vector::new(m[j], m[4 + j], m[8 + j]);
    let r = Matrix::from_cols(col(0), col(1), col(2));
    let off = (r.transpose() * r - Matrix::IDENTITY)
        .to_cols_array()
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()));
    if off > 1e-6 || r.determinant() <= 0.0 {
        return Err(format!(
            "the upper-left 3x3 block of a 4x4 pose must be a rotation (orthonormal, determinant +1); \
             max |R^T R - I| = {off:.3e}, det = {:.6}",
            r.determinant()
        ));
    }
    let rotation = Rotation::from_mat3(&r).normalize();
    Ok(Pose::from_parts(Vector::new(m[3], m[7], m[11]), rotation))
}

/// The row-major 4x4 matrix of a pose.
pub fn pose_rows(p: &Pose) -> [f64; 16] {
    let r = Matrix::from_quat(p.rotation);
    let t = p.translation;
    let c = r.to_cols_array();
    // c is column-major: c[3 * j + i] is row i, column j.
    [
        c[0], c[3], c[6], t.x, c[1], c[4], c[7], t.y, c[2], c[5], c[8], t.z, 0.0, 0.0, 0.0, 1.0,
    ]
}
