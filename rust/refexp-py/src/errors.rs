//! The core's errors as the Python hierarchy defined once in `refexp/errors.py`.

use pyo3::prelude::*;
use refexp::Error;

pyo3::import_exception!(refexp.errors, InputError);
pyo3::import_exception!(refexp.errors, ModelError);
pyo3::import_exception!(refexp.errors, SceneFileError);

/// The Python exception for a core error.
pub fn to_py(e: Error) -> PyErr {
    match e {
        Error::Input(m) => InputError::new_err(m),
        Error::Model(m) => ModelError::new_err(m),
        Error::Scene(m) => SceneFileError::new_err(m),
    }
}

/// An `InputError` with `msg`.
pub fn input(msg: impl Into<String>) -> PyErr {
    InputError::new_err(msg.into())
}

/// A `ModelError` with `msg`.
pub fn model_error(msg: impl Into<String>) -> PyErr {
    ModelError::new_err(msg.into())
}
