//! Scenes from Python: `refexp._refexp.Scene` (checked and prepared once, the one way a
//! scene enters the core), what is said of it and heard in it, and `describe_batch`.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use refexp::grammar::label;
use refexp::grammar::{Axis, Position};
use refexp::listen::{self, Clause, Heard};
use refexp::relation::Relation;
use refexp::scene::Scene;

use crate::convert::{build_scene, extract_index, SceneArgs};
use crate::errors::{input, to_py};
use crate::expression::PyExpression;
use crate::model::PyModel;
use crate::options::PyOptions;

/// Describes many scenes in one call, in parallel; see `refexp.describe_batch`. Each item is
/// (boxes, labels, target) or (boxes, labels, target, depth).
#[pyfunction]
#[pyo3(signature = (model, scenes, options, image_size=None, box_format="xyxy", names=None))]
pub fn describe_batch(
    py: Python<'_>,
    model: &PyModel,
    scenes: &Bound<'_, PyAny>,
    options: &PyOptions,
    image_size: Option<&Bound<'_, PyAny>>,
    box_format: &str,
    names: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<PyExpression>> {
    let opts = options.speaking()?;
    let shape = "scenes must be a sequence of (boxes, labels, target) tuples";
    if scenes.is_instance_of::<PyString>() || scenes.is_instance_of::<PyDict>() {
        return Err(input(shape));
    }
    let mut items = Vec::new();
    for (k, item) in scenes.try_iter().map_err(|_| input(shape))?.enumerate() {
        let item = item?;
        let parts: Vec<Bound<'_, PyAny>> = item
            .extract()
            .ok()
            .filter(|p: &Vec<Bound<'_, PyAny>>| p.len() == 3 || p.len() == 4)
            .ok_or_else(|| {
                input(format!(
                    "scenes[{k}] must be a (boxes, labels, target) or (boxes, labels, target, depth) tuple"
                ))
            })?;
        let at = |e: PyErr| input(format!("scenes[{k}]: {}", e.value(py)));
        let scene = build_scene(&SceneArgs {
            boxes: &parts[0],
            labels: &parts[1],
            names,
            image_size,
            box_format,
            depth: parts.get(3),
        })
        .map_err(at)?;
        let t = extract_index(&parts[2], "target").map_err(at)?;
        scene
            .check_target(t)
            .map_err(|e| input(format!("scenes[{k}]: {e}")))?;
        items.push((scene, t));
    }
    let m = &model.inner;
    let results = py.detach(|| refexp::describe_batch(m, &items, &opts));
    results
        .into_iter()
        .zip(&items)
        .map(|(r, (scene, _))| r.map(|e| PyExpression::new(e, scene)).map_err(to_py))
        .collect()
}

/// What `listen` returns to Python: (referent, best score, lead, scores per candidate, whether
/// anything fits).
type ListenResult = (Option<usize>, f32, f32, Vec<(usize, f32)>, bool);

/// A scene checked and prepared once, for many calls; see `refexp.Scene`.
#[pyclass(frozen, name = "Scene", module = "refexp._refexp")]
pub struct PyScene {
    pub inner: Scene,
}

#[pymethods]
impl PyScene {
    #[new]
    #[pyo3(signature = (boxes, labels, image_size=None, box_format="xyxy", names=None, depth=None))]
    fn new(
        boxes: &Bound<'_, PyAny>,
        labels: &Bound<'_, PyAny>,
        image_size: Option<&Bound<'_, PyAny>>,
        box_format: &str,
        names: Option<&Bound<'_, PyAny>>,
        depth: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyScene> {
        let inner = build_scene(&SceneArgs {
            boxes,
            labels,
            names,
            image_size,
            box_format,
            depth,
        })?;
        Ok(PyScene { inner })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Every object's label as said (its own spelling, in display form).
    #[getter]
    fn labels(&self) -> Vec<String> {
        (0..self.inner.len())
            .map(|i| self.inner.label(i).to_string())
            .collect()
    }

    /// Every object's class key (`refexp.label_key`): objects of one class share it.
    #[getter]
    fn keys(&self) -> Vec<String> {
        (0..self.inner.len())
            .map(|i| self.inner.class_key(self.inner.class(i)).to_string())
            .collect()
    }

    /// Describes object `target`; see `refexp.describe`.
    fn describe(
        &self,
        py: Python<'_>,
        model: &PyModel,
        target: &Bound<'_, PyAny>,
        options: &PyOptions,
    ) -> PyResult<PyExpression> {
        let opts = options.speaking()?;
        let t = extract_index(target, "target")?;
        let (m, scene) = (&model.inner, &self.inner);
        let e = py
            .detach(|| refexp::describe(m, scene, t, &opts))
            .map_err(to_py)?;
        Ok(PyExpression::new(e, scene))
    }

    /// Describes every object; see `refexp.describe_all`.
    fn describe_all(
        &self,
        py: Python<'_>,
        model: &PyModel,
        options: &PyOptions,
    ) -> PyResult<Vec<PyExpression>> {
        let opts = options.speaking()?;
        let (m, scene) = (&model.inner, &self.inner);
        let all = py
            .detach(|| refexp::describe_all(m, scene, &opts))
            .map_err(to_py)?;
        Ok(all
            .into_iter()
            .map(|e| PyExpression::new(e, scene))
            .collect())
    }

    /// What a listener in `options.frame` makes of an expression's parts: `candidates` (the
    /// objects of the class said), `clauses` (relation keys and the objects of the reference
    /// class, per clause) or a `position` (side, rank); with the soft listener (`model`
    /// given) or the strict one.
    fn listen(
        &self,
        py: Python<'_>,
        model: Option<&PyModel>,
        candidates: Vec<usize>,
        clauses: Vec<(Vec<String>, Vec<usize>)>,
        position: Option<(String, usize)>,
        options: &PyOptions,
    ) -> PyResult<ListenResult> {
        let opts = options.listening()?;
        let scene = &self.inner;
        // The words are the listener's; the scene is the camera's.
        let frame = opts.view.frame;
        let n = scene.len();
        if let Some(&bad) = candidates
            .iter()
            .chain(clauses.iter().flat_map(|c| &c.1))
            .find(|&&i| i >= n)
        {
            return Err(input(format!(
                "object index {bad} is out of range for {n} objects"
            )));
        }
        let heard = match position {
            Some((side, rank)) => {
                let (axis, from_end) = match side.as_str() {
                    "left" => (Axis::X, false),
                    "right" => (Axis::X, true),
                    "top" => (Axis::Y, false),
                    "bottom" => (Axis::Y, true),
                    other => {
                        return Err(input(format!(
                            "position side must be left, right, top or bottom, got {other:?}"
                        )))
                    }
                };
                Heard::Position(
                    Position {
                        axis,
                        from_end,
                        rank,
                    }
                    .in_frame(frame),
                )
            }
            None if clauses.is_empty() => Heard::Type,
            None => Heard::Clauses(
                clauses
                    .into_iter()
                    .map(|(keys, references)| {
                        let relations = keys
                            .iter()
                            .map(|k| {
                                Relation::from_key(k)
                                    .map(|r| r.in_frame(frame))
                                    .ok_or_else(|| input(format!("unknown relation {k:?}")))
                            })
                            .collect::<PyResult<Vec<_>>>()?;
                        Ok(Clause {
                            relations,
                            references,
                        })
                    })
                    .collect::<PyResult<Vec<_>>>()?,
            ),
        };
        let r = py.detach(|| {
            let scores = match model {
                Some(m) => listen::soft_with(&m.inner, scene, &candidates, &heard, opts.sigma),
                None => listen::scores(scene, &candidates, &heard, opts.sigma, true, |_, _| {
                    [0.0; refexp::relation::COUNT]
                }),
            };
            listen::decide(scores, opts.min_lead)
        });
        Ok((r.referent, r.score, r.lead, r.scores, r.fits))
    }
}

/// A listener's verdict on scores: the best candidate unless the runner-up reaches
/// (1 - min_lead) of its score, or nothing scores; see `refexp.listen`.
#[pyfunction]
pub fn decide(scores: Vec<(usize, f32)>, min_lead: f32) -> PyResult<ListenResult> {
    if !(min_lead.is_finite() && (0.0..1.0).contains(&min_lead)) {
        return Err(input(format!(
            "min_lead must be a number in [0, 1), got {min_lead}"
        )));
    }
    let r = listen::decide(scores, min_lead);
    Ok((r.referent, r.score, r.lead, r.scores, r.fits))
}

/// The class key of a label: labels with equal keys name one class (Unicode case folding,
/// white space and underscores folded); see `refexp.label_key`.
#[pyfunction]
pub fn label_key(label: &str) -> String {
    label::key(label).into_owned()
}

/// Text normalised as labels are (for finding a label's key in it).
#[pyfunction]
pub fn normalise_text(text: &str) -> String {
    label::normalise_text(text)
}
