//! `refexp.Expression`: the core's expression, with the labels of the scene it was said in.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};
use refexp::expression::{Continuity, Expression};
use refexp::grammar::render;
use refexp::relation::Relation;
use refexp::scene::Scene;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

use crate::errors::input;

/// A referring expression. Compare with `==`; `str()` gives the words.
#[pyclass(frozen, eq, name = "Expression", module = "refexp")]
#[derive(Clone, PartialEq, Serialize, Deserialize)]
pub struct PyExpression {
    pub inner: Expression,
    /// The labels, shared with the scene's.
    target_label: Arc<str>,
    reference_label: Option<Arc<str>>,
}

impl PyExpression {
    /// The expression, with its labels looked up in the scene it was said about.
    pub fn new(e: Expression, scene: &Scene) -> PyExpression {
        PyExpression {
            target_label: Arc::clone(scene.shared_label(e.target)),
            reference_label: e.reference.map(|r| Arc::clone(scene.shared_label(r))),
            inner: e,
        }
    }
}

fn keys(rels: &[Relation]) -> Vec<&'static str> {
    rels.iter().map(|r| r.key()).collect()
}

#[pymethods]
impl PyExpression {
    /// The words, e.g. "the cup to the left of the book"; "" when the method said nothing.
    #[getter]
    fn text(&self) -> &str {
        &self.inner.text
    }

    /// Index of the described object.
    #[getter]
    fn target(&self) -> usize {
        self.inner.target
    }

    /// The target's label as said (its own spelling, in display form).
    #[getter]
    fn target_label(&self) -> &str {
        &self.target_label
    }

    /// Key of the (first) relation said ("left_of", ...), or None.
    #[getter]
    fn relation(&self) -> Option<&'static str> {
        self.inner.relation().map(Relation::key)
    }

    /// Keys of all relations said, in order (KRREG may combine several).
    #[getter]
    fn relations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, keys(&self.inner.relations))
    }

    /// Index of the (first) reference object, or None.
    #[getter]
    fn reference(&self) -> Option<usize> {
        self.inner.reference
    }

    /// The reference's label as said, or None.
    #[getter]
    fn reference_label(&self) -> Option<&str> {
        self.reference_label.as_deref()
    }

    /// Indices of every reference said, one per clause.
    #[getter]
    fn references<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, &self.inner.references)
    }

    /// RPN presence p of the relation.
    #[getter]
    fn presence(&self) -> Option<f32> {
        self.inner.presence
    }

    /// RIN informativeness c of the relation (learned method only).
    #[getter]
    fn informativeness(&self) -> Option<f32> {
        self.inner.informativeness
    }

    /// The shape of the words: "type", "relation", "relations" or "position".
    #[getter]
    fn form(&self) -> &'static str {
        self.inner.form.name()
    }

    /// The soft listener's lead of the words, (best - second) / best (checked method).
    #[getter]
    fn lead(&self) -> Option<f32> {
        self.inner.lead
    }

    /// The old name of `lead` (deprecated: it warns).
    #[getter]
    fn margin(&self, py: Python<'_>) -> PyResult<Option<f32>> {
        let warning = py.get_type::<pyo3::exceptions::PyDeprecationWarning>();
        PyErr::warn(
            py,
            &warning,
            c"Expression.margin is deprecated; use Expression.lead (the same number)",
            1,
        )?;
        Ok(self.inner.lead)
    }

    /// For a position form: the side counted from ("left", "right", "top", "bottom") and the
    /// rank (0 for "on the left", 1 for "the second ... from the left").
    #[getter]
    fn position(&self) -> Option<(&'static str, usize)> {
        self.inner
            .position
            .map(|p| (render::side(p, self.inner.view), p.rank))
    }

    /// What the method checked. checked: both listeners, using the speaking model, pick the
    /// target (the soft one with a lead of at least `min_lead`). learned (the paper): no
    /// other object of the target's class has the relation said to the reference's class *as
    /// its own most informative reference for that relation*; another object may still fit
    /// the words. krreg: no other object of the target's class has every relation said to
    /// the landmark.
    #[getter]
    fn unique(&self) -> bool {
        self.inner.unique
    }

    /// False when the method produced no expression (KRREG can be silent).
    #[getter]
    fn found(&self) -> bool {
        self.inner.found
    }

    /// "checked", "learned" or "krreg".
    #[getter]
    fn method(&self) -> &'static str {
        self.inner.method.name()
    }

    /// The frame the words are said in: "camera" or "facing" (a listener facing the camera).
    #[getter]
    fn frame(&self) -> &'static str {
        self.inner.view.frame.name()
    }

    /// Whether positions name the listener's own sides ("on your left").
    #[getter]
    fn personal(&self) -> bool {
        self.inner.view.personal
    }

    /// What the image's vertical axis meant to the words: "image" or "table".
    #[getter]
    fn view(&self) -> &'static str {
        self.inner.view.layout.name()
    }

    /// From a `Speaker`: "new" (the object's first words), "kept" (the previous frame's
    /// words), "replaced" (the old words became wrong or unclear) or "improved" (a much
    /// better expression held for several frames); None from a stateless call.
    #[getter]
    fn continuity(&self) -> Option<&'static str> {
        self.inner.continuity.map(Continuity::name)
    }

    /// From a `Speaker`: True when the words are the previous frame's, False when they are
    /// new or changed; None from a stateless call.
    #[getter]
    fn kept(&self) -> Option<bool> {
        self.inner.continuity.map(|c| c == Continuity::Kept)
    }

    /// A plain dict of every field (JSON-ready).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("text", self.text())?;
        d.set_item("target", self.target())?;
        d.set_item("target_label", self.target_label())?;
        d.set_item("relation", self.relation())?;
        d.set_item("relations", self.relations(py)?)?;
        d.set_item("reference", self.reference())?;
        d.set_item("reference_label", self.reference_label())?;
        d.set_item("references", self.references(py)?)?;
        d.set_item("presence", self.presence())?;
        d.set_item("informativeness", self.informativeness())?;
        d.set_item("lead", self.lead())?;
        d.set_item("unique", self.unique())?;
        d.set_item("found", self.found())?;
        d.set_item("method", self.method())?;
        d.set_item("form", self.form())?;
        d.set_item("position", self.position())?;
        d.set_item("frame", self.frame())?;
        d.set_item("personal", self.personal())?;
        d.set_item("view", self.view())?;
        d.set_item("continuity", self.continuity())?;
        Ok(d)
    }

    fn __str__(&self) -> &str {
        &self.inner.text
    }

    /// Hash of every field, consistent with `==` (scores by their bits).
    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        let e = &self.inner;
        (&e.text, e.target, &self.target_label, &self.reference_label).hash(&mut h);
        (&e.relations, e.reference, &e.references, e.position, e.form).hash(&mut h);
        for v in [e.presence, e.informativeness, e.lead] {
            v.map(f32::to_bits).hash(&mut h);
        }
        (e.unique, e.found, e.method, e.view, e.continuity).hash(&mut h);
        h.finish()
    }

    /// Pickles as its fields (for multiprocessing workers and Ray).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let rebuild = py.import("refexp._refexp")?.getattr("_expression")?;
        let state = serde_json::to_string(slf.get())
            .map_err(|e| input(format!("cannot pickle an Expression: {e}")))?;
        Ok((rebuild, (state,)))
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let text = PyString::new(py, &self.inner.text).repr()?;
        let score = |v: Option<f32>| v.map_or("None".to_string(), |v| format!("{v:.3}"));
        Ok(format!(
            "Expression({text}, target={}, form='{}', relation={}, reference={}, presence={}, informativeness={}, lead={}, unique={}, method='{}')",
            self.inner.target,
            self.form(),
            self.relation().map_or("None".to_string(), |r| format!("'{r}'")),
            self.inner.reference.map_or("None".to_string(), |r| r.to_string()),
            score(self.inner.presence),
            score(self.inner.informativeness),
            score(self.inner.lead),
            if self.inner.unique { "True" } else { "False" },
            self.method(),
        ))
    }
}

/// Rebuilds a pickled expression (the names are checked by deserialising them).
#[pyfunction]
pub fn _expression(state: &str) -> PyResult<PyExpression> {
    serde_json::from_str(state).map_err(|e| input(format!("cannot unpickle an Expression: {e}")))
}
