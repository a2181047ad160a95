//! One Python exception class per Rust error family, all subclasses of
//! `prefgrasp.PrefgraspError`, each carrying the Rust message; and
//! [`detached`], which runs Rust work without the GIL and turns a panic
//! into a `PrefgraspError` instead of letting it reach Python.

use std::panic::{AssertUnwindSafe, catch_unwind};

use prefgrasp::AssistError;
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyOSError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    prefgrasp,
    PrefgraspError,
    PyException,
    "Base class of every prefgrasp error."
);
create_exception!(
    prefgrasp,
    KinematicsError,
    PrefgraspError,
    "Hands: URDF and descriptions, forward kinematics, joint limits."
);
create_exception!(
    prefgrasp,
    GeometryError,
    PrefgraspError,
    "Shapes, contacts, clearance, depth rendering."
);
create_exception!(
    prefgrasp,
    GraspError,
    PrefgraspError,
    "Executing a grasp on the object, grasp quality."
);
create_exception!(
    prefgrasp,
    ControlError,
    PrefgraspError,
    "Intent, task models, strategies and their solver."
);
create_exception!(
    prefgrasp,
    FeatureError,
    PrefgraspError,
    "The preference features O1-O5."
);
create_exception!(
    prefgrasp,
    ModelError,
    PrefgraspError,
    "The preference network, its training and metrics."
);
create_exception!(
    prefgrasp,
    AssistantError,
    PrefgraspError,
    "The assistant's set-up, model files, feedback and operator profiles."
);
create_exception!(
    prefgrasp,
    StudyError,
    PrefgraspError,
    "Trial files, the simulated study and the experiments."
);
create_exception!(
    prefgrasp,
    TransferError,
    PrefgraspError,
    "Knowledge transfer between hands and refining."
);
create_exception!(
    prefgrasp,
    VizError,
    PrefgraspError,
    "Pictures and glTF scene files."
);

/// Adds the exception classes to the module.
///
/// # Errors
/// Python's, if an attribute cannot be set.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PrefgraspError", py.get_type::<PrefgraspError>())?;
    m.add("KinematicsError", py.get_type::<KinematicsError>())?;
    m.add("GeometryError", py.get_type::<GeometryError>())?;
    m.add("GraspError", py.get_type::<GraspError>())?;
    m.add("ControlError", py.get_type::<ControlError>())?;
    m.add("FeatureError", py.get_type::<FeatureError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("AssistantError", py.get_type::<AssistantError>())?;
    m.add("StudyError", py.get_type::<StudyError>())?;
    m.add("TransferError", py.get_type::<TransferError>())?;
    m.add("VizError", py.get_type::<VizError>())?;
    Ok(())
}

/// A Python exception on its way out of a binding: `?` turns every Rust
/// error family into its class.
#[derive(Debug)]
pub struct Error(pub PyErr);

impl From<Error> for PyErr {
    fn from(e: Error) -> Self {
        e.0
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Self(e)
    }
}

/// The result type of the bindings.
pub type Result<T> = std::result::Result<T, Error>;

/// A `ValueError` with `message` (a bad argument).
pub fn value_error(message: impl Into<String>) -> Error {
    Error(PyValueError::new_err(message.into()))
}

/// An `OSError` for `path`.
pub fn io_error(path: &std::path::Path, e: &std::io::Error) -> Error {
    Error(PyOSError::new_err(format!(
        "cannot write {}: {e}",
        path.display()
    )))
}

macro_rules! family {
    ($rust:ty, $py:ident) => {
        impl From<$rust> for Error {
            fn from(e: $rust) -> Self {
                Self($py::new_err(e.to_string()))
            }
        }
    };
}

family!(prefgrasp::kinematics::Error, KinematicsError);
family!(prefgrasp::geometry::GeometryError, GeometryError);
family!(prefgrasp::grasp::GraspError, GraspError);
family!(prefgrasp::control::ControlError, ControlError);
family!(prefgrasp::features::FeatureError, FeatureError);
family!(prefgrasp::model::ModelError, ModelError);
family!(prefgrasp::study::StudyError, StudyError);
family!(prefgrasp::transfer::TransferError, TransferError);
family!(prefgrasp::viz::VizError, VizError);

impl From<AssistError> for Error {
    /// The family of the error inside (a kinematics error of the command is
    /// a `KinematicsError`); the assistant's own as `AssistantError`.
    fn from(e: AssistError) -> Self {
        match e {
            AssistError::Kinematics(e) => e.into(),
            AssistError::Geometry(e) => e.into(),
            AssistError::Grasp(e) => e.into(),
            AssistError::Control(e) => e.into(),
            AssistError::Features(e) => e.into(),
            AssistError::Model(e) => e.into(),
            other => Self(AssistantError::new_err(other.to_string())),
        }
    }
}

/// Runs `f` with the GIL released (other Python threads run meanwhile) and
/// turns a panic into a `PrefgraspError` naming it as a bug.
///
/// # Errors
/// `f`'s, and `PrefgraspError` if `f` panicked.
pub fn detached<T, F>(py: Python<'_>, f: F) -> Result<T>
where
    F: FnOnce() -> Result<T> + Send,
    T: Send,
{
    let outcome = py.detach(move || catch_unwind(AssertUnwindSafe(f)).map_err(panic_message));
    match outcome {
        Ok(r) => r,
        Err(message) => Err(Error(PrefgraspError::new_err(format!(
            "internal error (a bug in prefgrasp, please report it): {message}"
        )))),
    }
}

/// Like [`detached`] for work that returns a Rust error family.
///
/// # Errors
/// As [`detached`].
pub fn detached_rs<T, E, F>(py: Python<'_>, f: F) -> Result<T>
where
    F: FnOnce() -> std::result::Result<T, E> + Send,
    T: Send,
    E: Into<Error> + Send,
{
    let outcome = py.detach(move || catch_unwind(AssertUnwindSafe(f)).map_err(panic_message));
    match outcome {
        Ok(r) => r.map_err(Into::into),
        Err(message) => Err(Error(PrefgraspError::new_err(format!(
            "internal error (a bug in prefgrasp, please report it): {message}"
        )))),
    }
}

fn panic_message(payload: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_owned()
    }
}
