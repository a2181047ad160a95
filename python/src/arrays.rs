//! numpy in and out: every array argument is checked here, and a bad one
//! raises a `ValueError` naming the argument and the shape it wanted (wrong
//! shape, a non-finite value, a dtype that is not real numbers).

use numpy::ndarray::{Array2, Array3};
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayDyn, PyUntypedArray};
use prefgrasp::kinematics::{Pose, Vector};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{Result, value_error};
pub use crate::pose::{pose_from_rows, pose_rows};

/// A wanted shape: `None` is any length on that axis.
#[derive(Debug, Clone, Copy)]
pub struct Shape<'a>(pub &'a [Option<usize>]);

impl std::fmt::Display for Shape<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let axes: Vec<String> = self
            .0
            .iter()
            .map(|a| a.map_or_else(|| "n".to_owned(), |n| n.to_string()))
            .collect();
        if axes.len() == 1 {
            write!(f, "({},)", axes[0])
        } else {
            write!(f, "({})", axes.join(", "))
        }
    }
}

/// Reads `obj` (a numpy array or anything `numpy.asarray` takes) as a
/// finite float64 array of shape `want`, in C order; returns the values and
/// the shape found.
///
/// # Errors
/// `ValueError` naming `name` and `want` for a dtype other than integers or
/// floats, a wrong shape or a NaN or infinity.
pub fn floats(
    obj: &Bound<'_, PyAny>,
    name: &str,
    want: Shape<'_>,
) -> Result<(Vec<f64>, Vec<usize>)> {
    // Fast path: already float64.
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        let r = a.readonly();
        let view = r.as_array();
        check_shape(view.shape(), name, want)?;
        let values: Vec<f64> = view.iter().copied().collect();
        check_finite(&values, name, want)?;
        return Ok((values, view.shape().to_vec()));
    }
    let py = obj.py();
    let converted = if let Ok(a) = obj.cast::<PyUntypedArray>() {
        let dtype = a.dtype();
        if !matches!(dtype.kind(), b'i' | b'u' | b'f') {
            return Err(value_error(format!(
                "{name}: expected a float array of shape {want}, got dtype {}",
                dtype
                    .str()
                    .map_or_else(|_| "?".to_owned(), |s| s.to_string())
            )));
        }
        obj.call_method1("astype", ("float64",))?
    } else {
        let kwargs = PyDict::new(py);
        kwargs.set_item("dtype", "float64")?;
        let asarray = py.import("numpy")?.getattr("asarray")?;
        match asarray.call((obj,), Some(&kwargs)) {
            Ok(a) => a,
            Err(e) => {
                return Err(value_error(format!(
                    "{name}: expected a float array of shape {want}, got a {} that is not one ({})",
                    obj.get_type()
                        .name()
                        .map_or_else(|_| "?".to_owned(), |s| s.to_string()),
                    e.value(py)
                )));
            }
        }
    };
    let a = converted
        .cast::<PyArrayDyn<f64>>()
        .map_err(|_| value_error(format!("{name}: expected a float array of shape {want}")))?;
    let r = a.readonly();
    let view = r.as_array();
    check_shape(view.shape(), name, want)?;
    let values: Vec<f64> = view.iter().copied().collect();
    check_finite(&values, name, want)?;
    Ok((values, view.shape().to_vec()))
}

fn check_shape(found: &[usize], name: &str, want: Shape<'_>) -> Result<()> {
    let fits = found.len() == want.0.len()
        && found
            .iter()
            .zip(want.0)
            .all(|(&n, w)| w.is_none_or(|w| w == n));
    if fits {
        Ok(())
    } else {
        Err(value_error(format!(
            "{name}: expected an array of shape {want}, got shape {found:?}"
        )))
    }
}

fn check_finite(values: &[f64], name: &str, want: Shape<'_>) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(value_error(format!(
            "{name}: expected finite values in an array of shape {want}, element {i} (flat, C order) is {}",
            values[i]
        ))),
    }
}

/// A vector of exactly `n` finite floats (`n` = `None`: any length).
///
/// # Errors
/// As [`floats`].
pub fn vector(obj: &Bound<'_, PyAny>, name: &str, n: Option<usize>) -> Result<Vec<f64>> {
    Ok(floats(obj, name, Shape(&[n]))?.0)
}

/// A rigid transform from a 4x4 homogeneous matrix (row-major, rotation in
/// the upper-left 3x3, translation in the last column, last row 0 0 0 1).
///
/// # Errors
/// `ValueError` naming `name` when the array is not 4x4 and finite, the
/// last row is not `[0, 0, 0, 1]` or the 3x3 part is not a rotation
/// (orthonormal within 1e-6, determinant +1).
pub fn pose(obj: &Bound<'_, PyAny>, name: &str) -> Result<Pose> {
    let (m, _) = floats(obj, name, Shape(&[Some(4), Some(4)]))?;
    pose_from_rows(&m).map_err(|reason| value_error(format!("{name}: {reason}")))
}

/// A `(4, 4)` float64 array of a pose.
pub fn pose_array<'py>(py: Python<'py>, p: &Pose) -> Bound<'py, PyArray2<f64>> {
    let rows = pose_rows(p);
    let a = Array2::from_shape_fn((4, 4), |(i, j)| rows[4 * i + j]);
    PyArray2::from_owned_array(py, a)
}

/// An `(n, 4, 4)` float64 array of poses.
pub fn poses_array<'py>(py: Python<'py>, poses: &[Pose]) -> Bound<'py, PyArray3<f64>> {
    let mut flat = Vec::with_capacity(16 * poses.len());
    for p in poses {
        flat.extend_from_slice(&pose_rows(p));
    }
    let a = Array3::from_shape_vec((poses.len(), 4, 4), flat)
        .unwrap_or_else(|_| Array3::zeros((0, 4, 4)));
    PyArray3::from_owned_array(py, a)
}

/// An `(n, 3)` float64 array of vectors.
pub fn points_array<'py>(py: Python<'py>, points: &[Vector]) -> Bound<'py, PyArray2<f64>> {
    let a = Array2::from_shape_fn((points.len(), 3), |(i, j)| points[i].to_array()[j]);
    PyArray2::from_owned_array(py, a)
}

/// A float64 vector.
pub fn vec_array<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}
