//! The call of a robot loop, read without Python code: `refexp.describe` and
//! `Scene.describe` with the settings as keywords alone (or one `Options`), on the bundled
//! model or a given one. The Python functions hand every call here first; for any other call
//! (scene keywords, an old or unknown name, settings beside `options`, a model that is not a
//! `refexp.Model`, input that is not a list or an array) this says None, and the Python
//! function looks at it in full. Both ways give the same answers and the same errors.
//!
//! The learned method on the bundled networks warns once per process
//! (`refexp.LearnedMethodWarning`, given by `python/refexp/model.py`): this reads the
//! learned method only once that warning was given, or for networks marked as not the
//! bundled ones, and leaves the rest to Python.

use std::sync::atomic::{AtomicBool, Ordering};

use numpy::PyUntypedArray;
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList, PyString};
use refexp::options::Method;

use crate::convert::interned_index;
use crate::model::PyModel;
use crate::options::{PyOptions, NAMES};

/// Whether the learned method's warning for the bundled networks was given in this process.
static LEARNED_WARNED: AtomicBool = AtomicBool::new(false);

/// Whether `refexp.LearnedMethodWarning` was given in this process.
#[pyfunction]
pub fn learned_warned() -> bool {
    LEARNED_WARNED.load(Ordering::Relaxed)
}

/// Records that `refexp.LearnedMethodWarning` was given (or, with False, that it was not).
#[pyfunction]
pub fn set_learned_warned(given: bool) {
    LEARNED_WARNED.store(given, Ordering::Relaxed);
}

/// The compiled networks and the options of a call whose settings are keywords alone, or
/// `options` alone; None where the Python function must look (see the module's docs). A bad
/// setting raises as `Options.replace` does.
pub fn settings<'py>(
    model: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyAny>>,
    settings: &Bound<'py, PyDict>,
) -> PyResult<Option<(Bound<'py, PyModel>, PyOptions)>> {
    let py = model.py();
    // `refexp.Model` holds its compiled networks as `_core` (None: the bundled model, not yet
    // loaded, which the Python function loads).
    if model.is_none() {
        return Ok(None);
    }
    let Ok(core) = model.getattr(intern!(py, "_core")) else {
        return Ok(None);
    };
    let Ok(core) = core.cast_into::<PyModel>() else {
        return Ok(None);
    };
    let opts = match options {
        Some(o) if !o.is_none() => match o.cast::<PyOptions>() {
            Ok(o) if settings.is_empty() => *o.get(),
            _ => return Ok(None),
        },
        _ => {
            let mut o = PyOptions::default();
            for (k, v) in settings.iter() {
                let Ok(k) = k.cast::<PyString>() else {
                    return Ok(None);
                };
                let Some(k) = name_of(k)? else {
                    return Ok(None);
                };
                o = o.set(k, &v)?;
            }
            o.checked()?
        }
    };
    if opts.method_of() == Method::Learned && !(learned_warned() || core.get().not_bundled()) {
        return Ok(None);
    }
    Ok(Some((core, opts)))
}

/// A setting's name (None: not one): by its interned `str` object
/// ([`crate::convert::interned_index`]), else by its text.
fn name_of(k: &Bound<'_, PyString>) -> PyResult<Option<&'static str>> {
    static INTERNED: PyOnceLock<Vec<Py<PyString>>> = PyOnceLock::new();
    if let Some(at) = interned_index(k.as_any(), &INTERNED, &NAMES) {
        return Ok(NAMES.get(at).copied());
    }
    let k = k.to_cow()?;
    Ok(NAMES.iter().find(|n| **n == k.as_ref()).copied())
}

/// Whether `boxes` is read here: a list or a numpy array, exactly (the Python function takes
/// any array-like, detections and tensors).
pub fn boxes(boxes: &Bound<'_, PyAny>) -> bool {
    boxes.is_exact_instance_of::<PyList>() || boxes.is_exact_instance_of::<PyUntypedArray>()
}
