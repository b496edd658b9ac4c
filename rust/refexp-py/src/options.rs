//! `refexp.Options`: every setting of a call in one frozen, validated value.

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyString, PyTuple};
use refexp::grammar::Layout;
use refexp::options::{
    Method, Options, View, DEFAULT_LISTEN_LEAD, DEFAULT_MIN_LEAD, DEFAULT_SIGMA, DEFAULT_THRESHOLD,
};
use refexp::relation::Frame;

use crate::convert::{arg_bool, arg_f32, arg_str, decimal, interned_index};
use crate::errors::{input, to_py};

/// The names of the settings, in order.
pub const NAMES: [&str; 7] = [
    "method",
    "threshold",
    "sigma",
    "min_lead",
    "frame",
    "personal",
    "view",
];

/// The method `v` names when it is the interned `str` of a method's name
/// ([`interned_index`]); None otherwise.
fn interned_method(v: &Bound<'_, PyAny>) -> Option<Method> {
    const METHODS: [Method; 3] = [Method::Checked, Method::Learned, Method::Krreg];
    static INTERNED: PyOnceLock<Vec<Py<PyString>>> = PyOnceLock::new();
    let names = METHODS.map(Method::name);
    interned_index(v, &INTERNED, &names).and_then(|at| METHODS.get(at).copied())
}

/// The settings of a call (see `refexp.Options`). `min_lead` None means the role's default:
/// the speaker's `DEFAULT_MIN_LEAD`, the listener's `DEFAULT_LISTEN_LEAD`.
#[pyclass(frozen, eq, name = "Options", module = "refexp")]
#[derive(Clone, Copy, PartialEq)]
pub struct PyOptions {
    method: Method,
    threshold: f32,
    sigma: f32,
    min_lead: Option<f32>,
    frame: Frame,
    personal: bool,
    layout: Layout,
}

impl Default for PyOptions {
    fn default() -> Self {
        PyOptions {
            method: Method::Checked,
            threshold: DEFAULT_THRESHOLD,
            sigma: DEFAULT_SIGMA,
            min_lead: None,
            frame: Frame::Camera,
            personal: false,
            layout: Layout::Image,
        }
    }
}

impl PyOptions {
    /// These options with `name` set to `v` (checked, by name).
    pub fn set(mut self, name: &str, v: &Bound<'_, PyAny>) -> PyResult<PyOptions> {
        if v.is_none() && name != "min_lead" {
            return Ok(self);
        }
        match name {
            "method" => {
                self.method = match interned_method(v) {
                    Some(m) => m,
                    None => {
                        let s = arg_str(v, "method")?;
                        Method::parse(&s).ok_or_else(|| {
                            input(format!(
                                "method must be 'checked', 'learned' or 'krreg', got {s:?}"
                            ))
                        })?
                    }
                };
            }
            "threshold" => self.threshold = arg_f32(v, "threshold")?,
            "sigma" => self.sigma = arg_f32(v, "sigma")?,
            "min_lead" => {
                self.min_lead = if v.is_none() {
                    None
                } else {
                    Some(arg_f32(v, "min_lead")?)
                }
            }
            "frame" => {
                let s = arg_str(v, "frame")?;
                self.frame = Frame::parse(&s).ok_or_else(|| {
                    input(format!("frame must be 'camera' or 'facing', got {s:?}"))
                })?;
            }
            "personal" => self.personal = arg_bool(v, "personal")?,
            "view" => {
                let s = arg_str(v, "view")?;
                self.layout = Layout::parse(&s)
                    .ok_or_else(|| input(format!("view must be 'image' or 'table', got {s:?}")))?;
            }
            other => {
                return Err(input(format!(
                    "unknown option {other:?}; the options are {}",
                    NAMES.join(", ")
                )))
            }
        }
        Ok(self)
    }

    /// Checks the ranges by asking the core (both roles' leads).
    pub fn checked(self) -> PyResult<PyOptions> {
        self.speaking()?;
        self.listening()?;
        Ok(self)
    }

    fn core(self, lead: f32) -> PyResult<Options> {
        Options {
            method: self.method,
            threshold: self.threshold,
            sigma: self.sigma,
            min_lead: self.min_lead.unwrap_or(lead),
            view: View {
                frame: self.frame,
                personal: self.personal,
                layout: self.layout,
            },
        }
        .checked()
        .map_err(to_py)
    }

    /// The method these options speak with.
    pub fn method_of(self) -> Method {
        self.method
    }

    /// The core options a speaker uses.
    pub fn speaking(self) -> PyResult<Options> {
        self.core(DEFAULT_MIN_LEAD)
    }

    /// The core options a listener uses (its own default lead).
    pub fn listening(self) -> PyResult<Options> {
        self.core(DEFAULT_LISTEN_LEAD)
    }
}

#[pymethods]
impl PyOptions {
    #[new]
    #[pyo3(signature = (*, method=None, threshold=None, sigma=None, min_lead=None, frame=None, personal=None, view=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        method: Option<&Bound<'_, PyAny>>,
        threshold: Option<&Bound<'_, PyAny>>,
        sigma: Option<&Bound<'_, PyAny>>,
        min_lead: Option<&Bound<'_, PyAny>>,
        frame: Option<&Bound<'_, PyAny>>,
        personal: Option<&Bound<'_, PyAny>>,
        view: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyOptions> {
        let mut o = PyOptions::default();
        let given = [method, threshold, sigma, min_lead, frame, personal, view];
        for (name, v) in NAMES.iter().zip(given) {
            if let Some(v) = v {
                o = o.set(name, v)?;
            }
        }
        o.checked()
    }

    /// A copy with some settings changed (checked by name), e.g. `o.replace(min_lead=0.3)`.
    #[pyo3(signature = (**changes))]
    fn replace(&self, changes: Option<&Bound<'_, PyDict>>) -> PyResult<PyOptions> {
        let mut o = *self;
        if let Some(changes) = changes {
            for (k, v) in changes.iter() {
                o = o.set(&arg_str(&k, "an option's name")?, &v)?;
            }
        }
        o.checked()
    }

    #[getter]
    fn method(&self) -> &'static str {
        self.method.name()
    }

    #[getter]
    fn threshold(&self) -> f64 {
        decimal(self.threshold)
    }

    #[getter]
    fn sigma(&self) -> f64 {
        decimal(self.sigma)
    }

    #[getter]
    fn min_lead(&self) -> Option<f64> {
        self.min_lead.map(decimal)
    }

    #[getter]
    fn frame(&self) -> &'static str {
        self.frame.name()
    }

    #[getter]
    fn personal(&self) -> bool {
        self.personal
    }

    /// What the image's vertical axis means: "image" (up is "on top of") or "table" (up is
    /// farther away: "behind").
    #[getter]
    fn view(&self) -> &'static str {
        self.layout.name()
    }

    /// The settings as a dict (`Options(**o.to_dict()) == o`).
    #[allow(clippy::wrong_self_convention)]
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("method", self.method())?;
        d.set_item("threshold", self.threshold())?;
        d.set_item("sigma", self.sigma())?;
        d.set_item("min_lead", self.min_lead())?;
        d.set_item("frame", self.frame())?;
        d.set_item("personal", self.personal)?;
        d.set_item("view", self.view())?;
        Ok(d)
    }

    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        (self.method, self.frame, self.personal, self.layout).hash(&mut h);
        (
            self.threshold.to_bits(),
            self.sigma.to_bits(),
            self.min_lead.map(f32::to_bits),
        )
            .hash(&mut h);
        h.finish()
    }

    fn __repr__(&self) -> String {
        format!(
            "Options(method='{}', threshold={}, sigma={}, min_lead={}, frame='{}', personal={}, view='{}')",
            self.method(),
            self.threshold(),
            self.sigma(),
            self.min_lead()
                .map_or("None".to_string(), |v| v.to_string()),
            self.frame(),
            if self.personal { "True" } else { "False" },
            self.view()
        )
    }

    /// Pickles as its settings.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let rebuild = py.import("refexp._refexp")?.getattr("_options")?;
        let args = PyTuple::new(py, [slf.get().to_dict(py)?])?;
        Ok((rebuild, args))
    }
}

/// Rebuilds pickled options.
#[pyfunction]
pub fn _options(settings: &Bound<'_, PyDict>) -> PyResult<PyOptions> {
    PyOptions::default().replace(Some(settings))
}
