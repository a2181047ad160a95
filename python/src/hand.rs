//! `prefgrasp.Hand`: a robot or human hand (URDF + description), its
//! joints and limits, and forward kinematics.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyArray3};
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::kinematics::{Hand, HandConfiguration, LimitMode, Pose};
use pyo3::prelude::*;

use crate::arrays;
use crate::errors::{Result, value_error};

/// A hand: its kinematic tree from URDF and its description (fingers,
/// palm, closures). Build one with `Hand.builtin(name)` or
/// `Hand.from_files(urdf, description)`.
#[pyclass(name = "Hand", module = "prefgrasp", frozen)]
#[derive(Clone)]
pub struct PyHand {
    /// The Rust hand.
    pub inner: Arc<Hand>,
}

impl PyHand {
    /// The configuration of `joints` (checked to be `dof` finite values) at
    /// `base` (a 4x4 pose, identity when `None`).
    ///
    /// # Errors
    /// `ValueError` naming the argument.
    pub fn configuration(
        &self,
        base: Option<&Bound<'_, PyAny>>,
        base_name: &str,
        joints: &Bound<'_, PyAny>,
        joints_name: &str,
    ) -> Result<HandConfiguration> {
        let base = match base {
            Some(b) if !b.is_none() => arrays::pose(b, base_name)?,
            _ => Pose::IDENTITY,
        };
        let joints = arrays::vector(joints, joints_name, Some(self.inner.model.dof()))?;
        Ok(HandConfiguration { base, joints })
    }
}

fn limit_mode(clamp: bool) -> LimitMode {
    if clamp {
        LimitMode::Clamp
    } else {
        LimitMode::Strict
    }
}

#[pymethods]
impl PyHand {
    /// A built-in hand: `"three_finger"`, `"two_finger"` (the robot hands)
    /// or `"human"` (the operator's right hand).
    #[staticmethod]
    fn builtin(name: &str) -> Result<Self> {
        let which = BuiltinHand::ALL
            .into_iter()
            .find(|b| b.id() == name)
            .ok_or_else(|| {
                value_error(format!(
                    "name: no built-in hand `{name}`; the built-in hands are {:?}",
                    BuiltinHand::ALL.map(BuiltinHand::id)
                ))
            })?;
        Ok(Self {
            inner: Arc::new(which.load()?),
        })
    }

    /// A hand from a URDF file and a description (TOML) file.
    #[staticmethod]
    fn from_files(urdf: PathBuf, description: PathBuf) -> Result<Self> {
        Ok(Self {
            inner: Arc::new(Hand::from_files(urdf, description)?),
        })
    }

    /// A hand from URDF text and description (TOML) text.
    #[staticmethod]
    fn from_strings(urdf: &str, description: &str) -> Result<Self> {
        Ok(Self {
            inner: Arc::new(Hand::from_strs(urdf, description)?),
        })
    }

    /// The hand's name (from its description).
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_owned()
    }

    /// The number of independent joints (the length of a joint array).
    #[getter]
    fn dof(&self) -> usize {
        self.inner.model.dof()
    }

    /// The independent joints' names, in joint-array order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner
            .model
            .joint_names()
            .into_iter()
            .map(str::to_owned)
            .collect()
    }

    /// The independent joints' limits as a `(dof, 2)` array of
    /// `[lower, upper]` (radians or metres; infinite for unlimited joints).
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let limits = self.inner.model.dof_limits();
        let a = Array2::from_shape_fn((limits.len(), 2), |(i, j)| {
            if j == 0 {
                limits[i].lower
            } else {
                limits[i].upper
            }
        });
        PyArray2::from_owned_array(py, a)
    }

    /// The links' names, in the order of `fk`'s poses.
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.inner
            .model
            .links()
            .iter()
            .map(|l| l.name.clone())
            .collect()
    }

    /// The fingers' names, in description order.
    #[getter]
    fn finger_names(&self) -> Vec<String> {
        self.inner.fingers.iter().map(|f| f.name.clone()).collect()
    }

    /// The neutral joint array (every joint at 0, clamped into its limits).
    fn neutral<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::vec_array(py, &self.inner.model.neutral_configuration())
    }

    /// The joint array of the three role closures (thumb, index, middle),
    /// each in [0, 1] (0 open, 1 closed).
    fn joints_from_closures<'py>(
        &self,
        py: Python<'py>,
        closures: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let c = arrays::vector(closures, "closures", Some(3))?;
        Ok(arrays::vec_array(
            py,
            &self.inner.joints_from_closures([c[0], c[1], c[2]]),
        ))
    }

    /// Forward kinematics: every link's pose in the object frame as an
    /// `(n_links, 4, 4)` array (order of `link_names`), for the joint array
    /// `q` with the hand's root at `base` (a 4x4 pose; identity by
    /// default). Joints outside their limits raise `KinematicsError`, or are
    /// clamped with `clamp=True`.
    #[pyo3(signature = (q, base=None, *, clamp=false))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: Option<&Bound<'py, PyAny>>,
        clamp: bool,
    ) -> Result<Bound<'py, PyArray3<f64>>> {
        let config = self.configuration(base, "base", q, "q")?;
        let poses = self.inner.link_poses(&config, limit_mode(clamp))?;
        Ok(arrays::poses_array(py, &poses.poses))
    }

    /// The fingertips (object frame) as an `(n_fingers, 3)` array.
    #[pyo3(signature = (q, base=None))]
    fn fingertips<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: Option<&Bound<'py, PyAny>>,
    ) -> Result<Bound<'py, PyArray2<f64>>> {
        let config = self.configuration(base, "base", q, "q")?;
        Ok(arrays::points_array(py, &self.inner.fingertips(&config)?))
    }

    fn __repr__(&self) -> String {
        format!(
            "Hand('{}', dof={}, fingers={}, links={})",
            self.inner.name(),
            self.inner.model.dof(),
            self.inner.fingers.len(),
            self.inner.model.links().len()
        )
    }
}
