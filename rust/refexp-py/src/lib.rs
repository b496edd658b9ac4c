//! The only file that knows Python: extract inputs, release the GIL for the core, convert the
//! result, map [`Error`] onto the hierarchy defined once in `refexp/errors.py`.

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;

use numpy::{
    AllowTypeChange, PyArray1, PyArrayLikeDyn, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyString, PyTuple};

use crate::error::Error;
use crate::listen::{self as listeners, Axis, Clause, Heard, Position};
use crate::mlp::{Activation, Dense, Mlp};
use crate::model::Model;
use crate::realise::{Continuity, Expression, Form, Method, View};
use crate::relation::{Frame, Relation};
use crate::scene::{encode_boxes, BoxFormat, BoxXywh, Scene, MAX_OBJECTS};
use crate::select::{Options, DEFAULT_CHECK_MARGIN, DEFAULT_SIGMA};
use crate::stream::{Speaker, StreamOptions};

pyo3::import_exception!(refexp.errors, InputError);
pyo3::import_exception!(refexp.errors, ModelError);
pyo3::import_exception!(refexp.errors, SceneFileError);

fn to_py(e: Error) -> PyErr {
    match e {
        Error::Input(m) => InputError::new_err(m),
        Error::Model(m) => ModelError::new_err(m),
        Error::Scene(m) => SceneFileError::new_err(m),
    }
}

fn input(msg: String) -> PyErr {
    InputError::new_err(msg)
}

fn model_error(msg: String) -> PyErr {
    ModelError::new_err(msg)
}

/// Any array-like of shape (N, 4) → rows. An empty input gives no rows.
fn extract_boxes(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[f32; 4]>> {
    let arr: PyArrayLikeDyn<'_, f32, AllowTypeChange> = obj.extract().map_err(|e: PyErr| {
        input(format!(
            "{what} must be an array-like of numbers with shape (N, 4): {}",
            e.value(obj.py())
        ))
    })?;
    let shape = arr.shape().to_vec();
    if arr.len() == 0 {
        return Ok(Vec::new());
    }
    if shape.len() != 2 || shape[1] != 4 {
        return Err(input(format!(
            "{what} must have shape (N, 4), got shape {}",
            fmt_shape(&shape)
        )));
    }
    // as_slice accepts Fortran order too: only take the flat path for C order.
    if let (true, Ok(flat)) = (arr.is_c_contiguous(), arr.as_slice()) {
        return Ok(flat
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect());
    }
    let view = arr.as_array();
    Ok((0..shape[0])
        .map(|i| [view[[i, 0]], view[[i, 1]], view[[i, 2]], view[[i, 3]]])
        .collect())
}

fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// N strings, or N integers looked up in `names` (a dict or a sequence).
fn extract_labels(
    obj: &Bound<'_, PyAny>,
    names: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<String>> {
    if obj.is_instance_of::<PyString>() {
        return Err(input(
            "labels must be a sequence of N strings (or N integers with names=...), not one string"
                .into(),
        ));
    }
    let Some(names) = names else {
        return obj.extract::<Vec<String>>().map_err(|_| {
            if obj.extract::<Vec<i64>>().is_ok() {
                input("labels are integers: pass names=... (a dict or a sequence mapping each id to a class name)".into())
            } else {
                input("labels must be a sequence of N strings (or N integers with names=...)".into())
            }
        });
    };
    let ids: Vec<i64> = obj
        .extract()
        .map_err(|_| input("with names=..., labels must be a sequence of N integers".into()))?;
    let lookup: Box<dyn Fn(i64) -> Option<String>> = if let Ok(d) = names.cast::<PyDict>() {
        let map: HashMap<i64, String> = d.extract().map_err(|_| {
            input("names must map integer ids to strings (dict[int, str]) or be a sequence of strings".into())
        })?;
        Box::new(move |i| map.get(&i).cloned())
    } else {
        let seq: Vec<String> = names.extract().map_err(|_| {
            input("names must map integer ids to strings (dict[int, str]) or be a sequence of strings".into())
        })?;
        Box::new(move |i| usize::try_from(i).ok().and_then(|i| seq.get(i).cloned()))
    };
    ids.iter()
        .enumerate()
        .map(|(k, &i)| {
            lookup(i).ok_or_else(|| {
                input(format!(
                    "label {k} has id {i}, which names does not contain"
                ))
            })
        })
        .collect()
}

fn extract_image_size(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<(f32, f32)>> {
    let Some(obj) = obj else { return Ok(None) };
    if obj.is_none() {
        return Ok(None);
    }
    let v: Vec<f32> = obj
        .extract()
        .map_err(|_| input("image_size must be a pair (width, height) of numbers".into()))?;
    match v.as_slice() {
        [w, h] => Ok(Some((*w, *h))),
        _ => Err(input(format!(
            "image_size must be a pair (width, height), got {} numbers",
            v.len()
        ))),
    }
}

fn extract_index(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<usize> {
    if obj.is_instance_of::<PyBool>() {
        return Err(input(format!(
            "{what} must be an integer index, not a bool"
        )));
    }
    let i: i64 = obj
        .extract()
        .map_err(|_| input(format!("{what} must be an integer index")))?;
    usize::try_from(i).map_err(|_| input(format!("{what} must be a non-negative index, got {i}")))
}

fn parse_format(s: &str) -> PyResult<BoxFormat> {
    s.parse().map_err(to_py)
}

fn parse_method(s: &str) -> PyResult<Method> {
    Method::parse(s).ok_or_else(|| {
        input(format!(
            "method must be 'checked', 'learned' or 'krreg', got {s:?}"
        ))
    })
}

/// How every speaking function takes its settings from Python, in one tuple:
/// (method, threshold, sigma, margin, frame, personal).
type Say = (String, f32, f32, f32, String, bool);

/// The method and its options, from a [`Say`] tuple.
fn say_options(say: &Say) -> PyResult<(Method, Options)> {
    let (method, threshold, sigma, margin, frame, personal) = say;
    let method = parse_method(method)?;
    let opts = Options::new(*threshold)
        .and_then(|o| o.with_listener(*sigma, *margin))
        .map_err(to_py)?
        .with_view(View {
            frame: parse_frame(frame)?,
            personal: *personal,
        });
    Ok((method, opts))
}

fn parse_frame(s: &str) -> PyResult<Frame> {
    Frame::parse(s).ok_or_else(|| input(format!("frame must be 'camera' or 'facing', got {s:?}")))
}

/// The side a position is counted from, as the API names it.
fn position_side(p: Position) -> &'static str {
    match (p.axis, p.from_end) {
        (Axis::X, false) => "left",
        (Axis::X, true) => "right",
        (Axis::Y, false) => "top",
        (Axis::Y, true) => "bottom",
    }
}

/// A referring expression. Compare with `==`; `str()` gives the words.
#[pyclass(frozen, eq, name = "Expression", module = "refexp")]
#[derive(Clone, PartialEq)]
pub struct PyExpression {
    /// The words, e.g. "the cup to the left of the book"; "" when the method said nothing.
    #[pyo3(get)]
    text: String,
    /// Index of the described object.
    #[pyo3(get)]
    target: usize,
    /// Display label of the target.
    #[pyo3(get)]
    target_label: String,
    /// Key of the (first) relation said ("left_of", ...), or None.
    #[pyo3(get)]
    relation: Option<&'static str>,
    relations: Vec<&'static str>,
    /// Index of the reference object, or None.
    #[pyo3(get)]
    reference: Option<usize>,
    /// Display label of the reference, or None.
    #[pyo3(get)]
    reference_label: Option<String>,
    /// RPN presence p of the relation.
    #[pyo3(get)]
    presence: Option<f32>,
    /// RIN informativeness c of the relation (learned method only).
    #[pyo3(get)]
    informativeness: Option<f32>,
    /// The shape of the words: "type", "relation", "relations" or "position".
    #[pyo3(get)]
    form: &'static str,
    /// The soft listener's lead of the words, (best - second) / best (checked method).
    #[pyo3(get)]
    margin: Option<f32>,
    references: Vec<usize>,
    /// For a position form: the side counted from ("left", "right", "top", "bottom") and the
    /// rank (0 for "on the left", 1 for "the second ... from the left").
    #[pyo3(get)]
    position: Option<(&'static str, usize)>,
    /// What the method checked. checked: both listeners, using the speaking model, pick the
    /// target (the soft one with a lead above the margin). learned (the paper): no other object of the target's class
    /// has the relation said to the reference's class *as its own most informative
    /// reference for that relation*; another object may still fit the words. krreg: no
    /// other object of the target's class has every relation said to the landmark.
    #[pyo3(get)]
    unique: bool,
    /// False when the method produced no expression (KRREG can be silent).
    #[pyo3(get)]
    found: bool,
    /// "checked", "learned" or "krreg".
    #[pyo3(get)]
    method: &'static str,
    /// The frame the words are said in: "camera" or "facing" (a listener facing the camera).
    #[pyo3(get)]
    frame: &'static str,
    personal: bool,
    /// From a `Speaker`: "new" (the object's first words), "kept" (the previous frame's
    /// words), "replaced" (the old words became wrong or unclear) or "improved" (a much
    /// better expression held for several frames); None from a stateless call.
    #[pyo3(get)]
    continuity: Option<&'static str>,
}

impl PyExpression {
    fn new(e: Expression, scene: &Scene) -> PyExpression {
        PyExpression {
            target_label: scene.label(e.target).to_string(),
            reference_label: e.reference.map(|r| scene.label(r).to_string()),
            relation: e.relation().map(Relation::key),
            relations: e.relations.iter().map(|r| r.key()).collect(),
            text: e.text,
            target: e.target,
            reference: e.reference,
            presence: e.presence,
            informativeness: e.informativeness,
            unique: e.unique,
            found: e.found,
            method: e.method.name(),
            form: e.form.name(),
            margin: e.margin,
            references: e.references,
            position: e.position.map(|p| (position_side(p), p.rank)),
            frame: e.view.frame.name(),
            personal: e.view.personal,
            continuity: e.continuity.map(Continuity::name),
        }
    }
}

#[pymethods]
impl PyExpression {
    /// Keys of all relations said, in order (KRREG may combine several).
    #[getter]
    fn relations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, &self.relations)
    }

    /// Indices of every reference said, one per clause.
    #[getter]
    fn references<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, &self.references)
    }

    /// From a `Speaker`: True when the words are the previous frame's, False when they are
    /// new or changed; None from a stateless call.
    #[getter]
    fn kept(&self) -> Option<bool> {
        self.continuity.map(|c| c == "kept")
    }

    /// A plain dict of every field (JSON-ready).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("text", &self.text)?;
        d.set_item("target", self.target)?;
        d.set_item("target_label", &self.target_label)?;
        d.set_item("relation", self.relation)?;
        d.set_item("relations", self.relations(py)?)?;
        d.set_item("reference", self.reference)?;
        d.set_item("reference_label", &self.reference_label)?;
        d.set_item("presence", self.presence)?;
        d.set_item("informativeness", self.informativeness)?;
        d.set_item("unique", self.unique)?;
        d.set_item("found", self.found)?;
        d.set_item("method", self.method)?;
        d.set_item("form", self.form)?;
        d.set_item("margin", self.margin)?;
        d.set_item("references", self.references(py)?)?;
        d.set_item("position", self.position)?;
        d.set_item("frame", self.frame)?;
        d.set_item("continuity", self.continuity)?;
        Ok(d)
    }

    fn __str__(&self) -> &str {
        &self.text
    }

    /// Hash of every field, consistent with `==` (scores by their bits).
    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        (&self.text, self.target, &self.target_label, self.relation).hash(&mut h);
        (&self.relations, self.reference, &self.reference_label).hash(&mut h);
        for v in [self.presence, self.informativeness, self.margin] {
            v.map(f32::to_bits).hash(&mut h);
        }
        (self.unique, self.found, self.method, self.form).hash(&mut h);
        (&self.references, self.position).hash(&mut h);
        (self.frame, self.personal, self.continuity).hash(&mut h);
        h.finish()
    }

    /// Pickles as its fields (for multiprocessing workers and Ray).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (ExpressionState,))> {
        let e = slf.get();
        let rebuild = py.import("refexp._refexp")?.getattr("_expression")?;
        let state = (
            e.text.clone(),
            e.target,
            e.target_label.clone(),
            e.relations.iter().map(|r| r.to_string()).collect(),
            e.reference,
            e.reference_label.clone(),
            (e.presence, e.informativeness, e.margin),
            (e.unique, e.found),
            (e.method.to_string(), e.form.to_string()),
            e.references.clone(),
            e.position.map(|(side, rank)| (side.to_string(), rank)),
            (
                e.frame.to_string(),
                e.personal,
                e.continuity.map(str::to_string),
            ),
        );
        Ok((rebuild, (state,)))
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let text = PyString::new(py, &self.text).repr()?;
        let score = |v: Option<f32>| v.map_or("None".to_string(), |v| format!("{v:.3}"));
        Ok(format!(
            "Expression({text}, target={}, form='{}', relation={}, reference={}, presence={}, informativeness={}, margin={}, unique={}, method='{}')",
            self.target,
            self.form,
            self.relation.map_or("None".to_string(), |r| format!("'{r}'")),
            self.reference.map_or("None".to_string(), |r| r.to_string()),
            score(self.presence),
            score(self.informativeness),
            score(self.margin),
            if self.unique { "True" } else { "False" },
            self.method,
        ))
    }
}

/// An expression's fields as pickled by `Expression.__reduce__`.
type ExpressionState = (
    String,
    usize,
    String,
    Vec<String>,
    Option<usize>,
    Option<String>,
    (Option<f32>, Option<f32>, Option<f32>),
    (bool, bool),
    (String, String),
    Vec<usize>,
    Option<(String, usize)>,
    (String, bool, Option<String>),
);

/// Rebuilds a pickled expression (the names are checked against the known ones).
#[pyfunction]
fn _expression(state: ExpressionState) -> PyResult<PyExpression> {
    let (text, target, target_label, rels, reference, reference_label, scores, flags, kind) = (
        state.0, state.1, state.2, state.3, state.4, state.5, state.6, state.7, state.8,
    );
    let bad = |what: &str, v: &str| input(format!("cannot unpickle an Expression: {what} {v:?}"));
    let relations = rels
        .iter()
        .map(|k| {
            Relation::from_key(k)
                .map(Relation::key)
                .ok_or_else(|| bad("relation", k))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let method = Method::parse(&kind.0)
        .map(Method::name)
        .ok_or_else(|| bad("method", &kind.0))?;
    let form = [Form::Type, Form::Relation, Form::Relations, Form::Position]
        .into_iter()
        .map(Form::name)
        .find(|f| *f == kind.1)
        .ok_or_else(|| bad("form", &kind.1))?;
    let position = match state.10 {
        None => None,
        Some((side, rank)) => Some((
            ["left", "right", "top", "bottom"]
                .into_iter()
                .find(|s| *s == side)
                .ok_or_else(|| bad("side", &side))?,
            rank,
        )),
    };
    let (frame, personal, continuity) = state.11;
    let frame = Frame::parse(&frame)
        .map(Frame::name)
        .ok_or_else(|| bad("frame", &frame))?;
    let continuity = match continuity {
        None => None,
        Some(c) => Some(
            Continuity::parse(&c)
                .map(Continuity::name)
                .ok_or_else(|| bad("continuity", &c))?,
        ),
    };
    Ok(PyExpression {
        frame,
        personal,
        continuity,
        text,
        target,
        target_label,
        relation: relations.first().copied(),
        relations,
        reference,
        reference_label,
        presence: scores.0,
        informativeness: scores.1,
        margin: scores.2,
        unique: flags.0,
        found: flags.1,
        method,
        form,
        references: state.9,
        position,
    })
}

/// One dense layer as Python hands it over: weight (out, in), bias (out,), activation name.
type PyLayer<'py> = (
    PyReadonlyArray2<'py, f32>,
    PyReadonlyArray1<'py, f32>,
    String,
);

/// One dense layer as Python gets it back: weight (out, in), bias (out,), activation name.
type LayerOut<'py> = (Bound<'py, PyAny>, Bound<'py, PyArray1<f32>>, &'static str);

/// The RPN and RIN networks, immutable and safe to share across threads.
#[pyclass(frozen, name = "Model", module = "refexp._refexp")]
pub struct PyModel {
    inner: Model,
}

#[pymethods]
impl PyModel {
    /// Loads a weights file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyModel> {
        let inner = py.detach(|| Model::load(&path)).map_err(to_py)?;
        Ok(PyModel { inner })
    }

    /// Builds a model from layers `(weight (out, in) float32, bias (out,) float32, activation)`
    /// for RPN (8 -> ... -> 6, softmax last, or sigmoid with metadata `rpn_output=sigmoid`)
    /// and RIN (14 -> ... -> 1, sigmoid last).
    #[staticmethod]
    #[pyo3(signature = (rpn, rin, metadata=None))]
    fn from_layers(
        rpn: Vec<PyLayer<'_>>,
        rin: Vec<PyLayer<'_>>,
        metadata: Option<BTreeMap<String, String>>,
    ) -> PyResult<PyModel> {
        let net = |name: &str, layers: &[PyLayer<'_>]| {
            let dense = layers
                .iter()
                .enumerate()
                .map(|(k, (w, b, act))| {
                    let act = Activation::parse(act).ok_or_else(|| {
                        model_error(format!("{name} layer {k}: unknown activation {act:?}"))
                    })?;
                    let shape = w.shape();
                    let wv: Vec<f32> = w.as_array().iter().copied().collect();
                    let bv: Vec<f32> = b.as_array().iter().copied().collect();
                    Dense::from_row_major(shape[0], shape[1], &wv, &bv, act)
                        .map_err(|e| model_error(format!("{name} layer {k}: {e}")))
                })
                .collect::<PyResult<Vec<_>>>()?;
            Mlp::new(dense).map_err(|e| model_error(format!("{name}: {e}")))
        };
        let inner = Model::new(
            net("RPN", &rpn)?,
            net("RIN", &rin)?,
            metadata.unwrap_or_default(),
        )
        .map_err(to_py)?;
        Ok(PyModel { inner })
    }

    /// Parses the bytes of a weights file.
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: Vec<u8>) -> PyResult<PyModel> {
        let inner = py.detach(|| Model::from_bytes(&data)).map_err(to_py)?;
        Ok(PyModel { inner })
    }

    /// The weights file's bytes; `metadata` entries are added to the model's own.
    #[pyo3(signature = (metadata=None))]
    fn to_bytes<'py>(
        &self,
        py: Python<'py>,
        metadata: Option<BTreeMap<String, String>>,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let bytes = self
            .inner
            .to_bytes(&metadata.unwrap_or_default())
            .map_err(to_py)?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// The metadata stored in the weights file.
    #[getter]
    fn metadata(&self) -> BTreeMap<String, String> {
        self.inner.metadata().clone()
    }

    /// True when RPN is multi-label (one sigmoid per relation), False for a softmax.
    #[getter]
    fn multi_label(&self) -> bool {
        self.inner.multi_label()
    }

    /// True when the model declares mirror equivariance (checked when it was loaded).
    #[getter]
    fn mirror_equivariant(&self) -> bool {
        self.inner.mirror_equivariant()
    }

    /// Layer widths of each network, e.g. {"rpn": [8, 32, 16, 6], ...}.
    #[getter]
    fn layer_sizes(&self) -> BTreeMap<&'static str, Vec<usize>> {
        let sizes = |m: &Mlp| {
            let mut v = vec![m.inputs()];
            v.extend(m.layers().iter().map(|l| l.outputs()));
            v
        };
        BTreeMap::from([
            ("rpn", sizes(self.inner.rpn())),
            ("rin", sizes(self.inner.rin())),
        ])
    }

    /// The layers of `net` ("rpn" or "rin") as (weight (out, in), bias (out,), activation).
    fn layers<'py>(&self, py: Python<'py>, net: &str) -> PyResult<Vec<LayerOut<'py>>> {
        let mlp = match net {
            "rpn" => self.inner.rpn(),
            "rin" => self.inner.rin(),
            _ => return Err(input(format!("net must be 'rpn' or 'rin', got {net:?}"))),
        };
        mlp.layers()
            .iter()
            .map(|l| {
                let (o, i) = (l.outputs(), l.inputs());
                let mut w = vec![0.0f32; o * i];
                for c in 0..i {
                    for (r, v) in l.column(c).iter().enumerate() {
                        w[r * i + c] = *v;
                    }
                }
                let w = PyArray1::from_vec(py, w).reshape([o, i])?.into_any();
                Ok((w, PyArray1::from_slice(py, l.bias()), l.activation().name()))
            })
            .collect()
    }

    /// RPN presence (M, 6) for M (target, reference) box pairs.
    #[pyo3(signature = (target_boxes, reference_boxes, image_size=None, box_format="xyxy"))]
    fn presence<'py>(
        &self,
        py: Python<'py>,
        target_boxes: &Bound<'py, PyAny>,
        reference_boxes: &Bound<'py, PyAny>,
        image_size: Option<&Bound<'py, PyAny>>,
        box_format: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (t, r) = pair_boxes(target_boxes, reference_boxes, image_size, box_format)?;
        let m = &self.inner;
        let out: Vec<f32> = py.detach(|| m.presence(&t, &r).into_iter().flatten().collect());
        Ok(PyArray1::from_vec(py, out)
            .reshape([t.len(), 6])?
            .into_any())
    }

    /// RIN informativeness (M,) for M (target, reference, relation index) triples.
    #[pyo3(signature = (target_boxes, reference_boxes, relations, image_size=None, box_format="xyxy"))]
    fn informativeness<'py>(
        &self,
        py: Python<'py>,
        target_boxes: &Bound<'py, PyAny>,
        reference_boxes: &Bound<'py, PyAny>,
        relations: Vec<i64>,
        image_size: Option<&Bound<'py, PyAny>>,
        box_format: &str,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let (t, r) = pair_boxes(target_boxes, reference_boxes, image_size, box_format)?;
        if relations.len() != t.len() {
            return Err(input(format!(
                "got {} box pairs but {} relations: they must have the same length",
                t.len(),
                relations.len()
            )));
        }
        let rels = relations
            .iter()
            .map(|&i| {
                usize::try_from(i)
                    .ok()
                    .and_then(Relation::from_index)
                    .ok_or_else(|| input(format!("relation index {i} is out of range 0..6")))
            })
            .collect::<PyResult<Vec<_>>>()?;
        let m = &self.inner;
        let out: Vec<f32> = py.detach(|| m.informativeness(&t, &r, &rels));
        Ok(PyArray1::from_vec(py, out))
    }
}

fn pair_boxes(
    t: &Bound<'_, PyAny>,
    r: &Bound<'_, PyAny>,
    image_size: Option<&Bound<'_, PyAny>>,
    box_format: &str,
) -> PyResult<(Vec<BoxXywh>, Vec<BoxXywh>)> {
    let format = parse_format(box_format)?;
    let size = extract_image_size(image_size)?;
    let t = extract_boxes(t, "target_boxes")?;
    let r = extract_boxes(r, "reference_boxes")?;
    if t.len() != r.len() {
        return Err(input(format!(
            "got {} target boxes but {} reference boxes: they must have the same length",
            t.len(),
            r.len()
        )));
    }
    let t = encode_boxes(&t, format, size, "target box").map_err(to_py)?;
    let r = encode_boxes(&r, format, size, "reference box").map_err(to_py)?;
    Ok((t, r))
}

fn build_scene(
    boxes: &Bound<'_, PyAny>,
    labels: &Bound<'_, PyAny>,
    names: Option<&Bound<'_, PyAny>>,
    image_size: Option<&Bound<'_, PyAny>>,
    box_format: &str,
    depth: Option<&Bound<'_, PyAny>>,
) -> PyResult<Scene> {
    let format = parse_format(box_format)?;
    let size = extract_image_size(image_size)?;
    let raw = extract_boxes(boxes, "boxes")?;
    if raw.len() > MAX_OBJECTS {
        return Err(input(format!(
            "the scene has {} objects; at most {MAX_OBJECTS} are supported",
            raw.len()
        )));
    }
    let labels = extract_labels(labels, names)?;
    let scene = Scene::new(&raw, format, size, &labels).map_err(to_py)?;
    match depth.filter(|d| !d.is_none()) {
        None => Ok(scene),
        Some(d) => scene.with_depth(&extract_depth(d)?).map_err(to_py),
    }
}

/// N integer track ids: a sequence of ints or an integer array (floats are refused, not
/// rounded).
fn extract_track_ids(obj: &Bound<'_, PyAny>) -> PyResult<Vec<i64>> {
    if obj.is_instance_of::<PyString>() {
        return Err(input("track_ids must be N integers, not a string".into()));
    }
    obj.extract::<Vec<i64>>()
        .map_err(|_| input("track_ids must be N integers, one per object".into()))
}

/// Any array-like of shape (N,): the depth per object.
fn extract_depth(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f32>> {
    let arr: PyArrayLikeDyn<'_, f32, AllowTypeChange> = obj.extract().map_err(|e: PyErr| {
        input(format!(
            "depth must be an array-like of N numbers (metres): {}",
            e.value(obj.py())
        ))
    })?;
    if arr.shape().len() != 1 {
        return Err(input(format!(
            "depth must have shape (N,), got shape {}",
            fmt_shape(arr.shape())
        )));
    }
    Ok(arr.as_array().iter().copied().collect())
}

/// Describes object `target`; see `refexp.describe`.
#[pyfunction]
#[pyo3(signature = (model, boxes, labels, target, say, image_size=None, box_format="xyxy", names=None, depth=None))]
#[allow(clippy::too_many_arguments)]
fn describe(
    py: Python<'_>,
    model: &PyModel,
    boxes: &Bound<'_, PyAny>,
    labels: &Bound<'_, PyAny>,
    target: &Bound<'_, PyAny>,
    say: Say,
    image_size: Option<&Bound<'_, PyAny>>,
    box_format: &str,
    names: Option<&Bound<'_, PyAny>>,
    depth: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyExpression> {
    let scene = build_scene(boxes, labels, names, image_size, box_format, depth)?;
    describe_in(py, model, &scene, target, &say)
}

/// `describe` on a built scene: the one place a single target is described.
fn describe_in(
    py: Python<'_>,
    model: &PyModel,
    scene: &Scene,
    target: &Bound<'_, PyAny>,
    say: &Say,
) -> PyResult<PyExpression> {
    let (method, opts) = say_options(say)?;
    let t = extract_index(target, "target")?;
    let m = &model.inner;
    let e = py
        .detach(|| crate::describe(m, scene, t, method, &opts))
        .map_err(to_py)?;
    Ok(PyExpression::new(e, scene))
}

/// `describe_all` on a built scene.
fn describe_all_in(
    py: Python<'_>,
    model: &PyModel,
    scene: &Scene,
    say: &Say,
) -> PyResult<Vec<PyExpression>> {
    let (method, opts) = say_options(say)?;
    let m = &model.inner;
    let all = py.detach(|| crate::describe_all(m, scene, method, &opts));
    Ok(all
        .into_iter()
        .map(|e| PyExpression::new(e, scene))
        .collect())
}

/// Describes every object; see `refexp.describe_all`.
#[pyfunction]
#[pyo3(signature = (model, boxes, labels, say, image_size=None, box_format="xyxy", names=None, depth=None))]
#[allow(clippy::too_many_arguments)]
fn describe_all(
    py: Python<'_>,
    model: &PyModel,
    boxes: &Bound<'_, PyAny>,
    labels: &Bound<'_, PyAny>,
    say: Say,
    image_size: Option<&Bound<'_, PyAny>>,
    box_format: &str,
    names: Option<&Bound<'_, PyAny>>,
    depth: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<PyExpression>> {
    let scene = build_scene(boxes, labels, names, image_size, box_format, depth)?;
    describe_all_in(py, model, &scene, &say)
}

/// Describes many scenes in one call, in parallel; see `refexp.describe_batch`. Each item is
/// (boxes, labels, target) or (boxes, labels, target, depth).
#[pyfunction]
#[pyo3(signature = (model, scenes, say, image_size=None, box_format="xyxy", names=None))]
fn describe_batch(
    py: Python<'_>,
    model: &PyModel,
    scenes: &Bound<'_, PyAny>,
    say: Say,
    image_size: Option<&Bound<'_, PyAny>>,
    box_format: &str,
    names: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<PyExpression>> {
    let (method, opts) = say_options(&say)?;
    let shape = "scenes must be a sequence of (boxes, labels, target) tuples";
    if scenes.is_instance_of::<PyString>() || scenes.is_instance_of::<PyDict>() {
        return Err(input(shape.into()));
    }
    let mut items = Vec::new();
    for (k, item) in scenes
        .try_iter()
        .map_err(|_| input(shape.into()))?
        .enumerate()
    {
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
        let scene = build_scene(
            &parts[0],
            &parts[1],
            names,
            image_size,
            box_format,
            parts.get(3),
        )
        .map_err(at)?;
        let t = extract_index(&parts[2], "target").map_err(at)?;
        scene
            .check_target(t)
            .map_err(|e| input(format!("scenes[{k}]: {e}")))?;
        items.push((scene, t));
    }
    let m = &model.inner;
    let results = py.detach(|| crate::describe_batch(m, &items, method, &opts));
    results
        .into_iter()
        .zip(&items)
        .map(|(r, (scene, _))| r.map(|e| PyExpression::new(e, scene)).map_err(to_py))
        .collect()
}

/// A scene file's fields: (boxes, labels, image_size, box_format, track_ids, depth, id, image);
/// see `refexp.scene_file`.
type SceneFields = (
    Vec<[f32; 4]>,
    Vec<String>,
    Option<(f32, f32)>,
    &'static str,
    Option<Vec<i64>>,
    Option<Vec<f32>>,
    Option<String>,
    Option<String>,
);

/// Parses and checks the text of a scene file; see `refexp.scene_file`.
#[pyfunction]
fn parse_scene(text: &str) -> PyResult<SceneFields> {
    let d = crate::scene_file::parse(text).map_err(to_py)?;
    Ok((
        d.boxes,
        d.labels,
        d.image_size,
        d.format_name,
        d.track_ids,
        d.depth,
        d.id,
        d.image,
    ))
}

/// Strings laid out as Arrow lays them out: UTF-8 bytes and `len + 1` offsets.
#[derive(Default)]
struct StrColumn {
    data: Vec<u8>,
    offsets: Vec<i32>,
}

impl StrColumn {
    fn push(&mut self, s: &str) {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        self.data.extend_from_slice(s.as_bytes());
        self.offsets
            .push(i32::try_from(self.data.len()).unwrap_or(i32::MAX));
    }

    /// (data bytes, offsets int32 array) for `pyarrow.StringArray.from_buffers`.
    fn into_py<'py>(mut self, py: Python<'py>) -> (Bound<'py, PyBytes>, Bound<'py, PyArray1<i32>>) {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        (
            PyBytes::new(py, &self.data),
            PyArray1::from_vec(py, self.offsets),
        )
    }
}

/// What `annotate_lines` returns: the columns, and (line index, message) per bad line.
type Annotations<'py> = (Bound<'py, PyDict>, Vec<(usize, String)>);

/// Annotates lines of scene JSON: (columns, errors). Columns come as Arrow-ready buffers:
/// strings (scene_id, label, text, form, relation_values) as (bytes, offsets),
/// relation_offsets (int32, per row into relation_values), object (int32), box (M x 4
/// float32), reference (int64, -1 for none), unique (bool), margin (float32, NaN for none),
/// and method (one string). Errors are (line index, message). See `refexp.annotate`.
#[pyfunction]
fn annotate_lines<'py>(
    py: Python<'py>,
    model: &PyModel,
    lines: Vec<String>,
    say: Say,
    targets: &str,
) -> PyResult<Annotations<'py>> {
    let (method, opts) = say_options(&say)?;
    let targets = crate::annotate::Targets::parse(targets).ok_or_else(|| {
        input(format!(
            "targets must be 'ambiguous' or 'all', got {targets:?}"
        ))
    })?;
    let m = &model.inner;
    let (cols, errors) = py.detach(|| {
        let results = crate::annotate::annotate_lines(m, &lines, method, &opts, targets);
        let mut c = Columns {
            relation_offsets: vec![0],
            ..Columns::default()
        };
        let mut errors = Vec::new();
        for (k, r) in results.into_iter().enumerate() {
            match r {
                Err(e) => errors.push((k, e.to_string())),
                Ok(a) => c.add(&a),
            }
        }
        (c, errors)
    });
    let d = PyDict::new(py);
    let rows = cols.object.len();
    d.set_item("rows", rows)?;
    d.set_item("scene_id", cols.scene_id.into_py(py))?;
    d.set_item("label", cols.label.into_py(py))?;
    d.set_item("text", cols.text.into_py(py))?;
    d.set_item("form", cols.form.into_py(py))?;
    d.set_item("relation_values", cols.relation_values.into_py(py))?;
    d.set_item(
        "relation_offsets",
        PyArray1::from_vec(py, cols.relation_offsets),
    )?;
    d.set_item("object", PyArray1::from_vec(py, cols.object))?;
    d.set_item(
        "box",
        PyArray1::from_vec(py, cols.boxes).reshape([rows, 4])?,
    )?;
    d.set_item("reference", PyArray1::from_vec(py, cols.reference))?;
    d.set_item("unique", PyArray1::from_vec(py, cols.unique))?;
    d.set_item("margin", PyArray1::from_vec(py, cols.margin))?;
    d.set_item("method", method.name())?;
    Ok((d, errors))
}

/// The rows of annotated scenes, column by column.
#[derive(Default)]
struct Columns {
    scene_id: StrColumn,
    label: StrColumn,
    text: StrColumn,
    form: StrColumn,
    relation_values: StrColumn,
    relation_offsets: Vec<i32>,
    object: Vec<i32>,
    boxes: Vec<f32>,
    reference: Vec<i64>,
    unique: Vec<bool>,
    margin: Vec<f32>,
}

impl Columns {
    /// Appends a scene's rows (`relation_offsets` starts with its leading 0).
    fn add(&mut self, a: &crate::annotate::Annotated) {
        for e in &a.expressions {
            self.scene_id.push(&a.id);
            self.label.push(a.scene.label(e.target));
            self.text.push(&e.text);
            self.form.push(e.form.name());
            for r in &e.relations {
                self.relation_values.push(r.key());
            }
            let said = self.relation_values.offsets.len().saturating_sub(1);
            self.relation_offsets
                .push(i32::try_from(said).unwrap_or(i32::MAX));
            self.object
                .push(i32::try_from(e.target).unwrap_or(i32::MAX));
            self.boxes.extend_from_slice(&a.boxes[e.target]);
            self.reference
                .push(e.reference.map_or(-1, |r| i64::try_from(r).unwrap_or(-1)));
            self.unique.push(e.unique);
            self.margin.push(e.margin.unwrap_or(f32::NAN));
        }
    }
}

/// A COCO instances file, read; see `refexp.scenes`.
#[pyclass(frozen, name = "Coco", module = "refexp._refexp")]
pub struct PyCoco {
    inner: crate::coco::Coco,
}

#[pymethods]
impl PyCoco {
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<PyCoco> {
        let inner = py
            .detach(|| crate::coco::Coco::read(&path))
            .map_err(to_py)?;
        Ok(PyCoco { inner })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Scene-file lines of images `start .. start + count` (images without annotations are
    /// left out).
    fn lines(&self, py: Python<'_>, start: usize, count: usize) -> Vec<String> {
        let c = &self.inner;
        py.detach(|| {
            (start..start.saturating_add(count).min(c.len()))
                .filter_map(|k| c.line(k))
                .collect()
        })
    }
}

/// A scene checked and prepared once, for many calls; see `refexp.Scene`.
#[pyclass(frozen, name = "Scene", module = "refexp._refexp")]
pub struct PyScene {
    inner: Scene,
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
        let inner = build_scene(boxes, labels, names, image_size, box_format, depth)?;
        Ok(PyScene { inner })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// The display label of every object.
    #[getter]
    fn labels(&self) -> Vec<String> {
        (0..self.inner.len())
            .map(|i| self.inner.label(i).to_string())
            .collect()
    }

    /// Describes object `target`; see `refexp.Scene.describe`.
    fn describe(
        &self,
        py: Python<'_>,
        model: &PyModel,
        target: &Bound<'_, PyAny>,
        say: Say,
    ) -> PyResult<PyExpression> {
        describe_in(py, model, &self.inner, target, &say)
    }

    /// Describes every object; see `refexp.Scene.describe_all`.
    fn describe_all(
        &self,
        py: Python<'_>,
        model: &PyModel,
        say: Say,
    ) -> PyResult<Vec<PyExpression>> {
        describe_all_in(py, model, &self.inner, &say)
    }

    /// What a listener makes of words; see `hear`.
    #[allow(clippy::too_many_arguments)]
    fn listen(
        &self,
        py: Python<'_>,
        model: Option<&PyModel>,
        candidates: Vec<usize>,
        clauses: Vec<(Vec<String>, Vec<usize>)>,
        position: Option<(String, usize)>,
        sigma: f32,
        margin: f32,
        frame: &str,
    ) -> PyResult<ListenResult> {
        hear(
            py,
            model,
            &self.inner,
            candidates,
            clauses,
            position,
            sigma,
            margin,
            frame,
        )
    }
}

/// The stateful speaker's core; see `refexp.Speaker`. Thread-safe: calls take a lock.
#[pyclass(frozen, name = "Speaker", module = "refexp._refexp")]
pub struct PySpeaker {
    inner: std::sync::Mutex<Speaker>,
}

#[pymethods]
impl PySpeaker {
    #[new]
    fn new(
        hold_margin: f32,
        switch_after: u32,
        better_by: f32,
        min_iou: f32,
        memory: u32,
    ) -> PyResult<PySpeaker> {
        let opts = StreamOptions {
            hold_margin,
            switch_after,
            better_by,
            min_iou,
            memory,
        };
        Ok(PySpeaker {
            inner: std::sync::Mutex::new(Speaker::new(opts).map_err(to_py)?),
        })
    }

    /// Describes object `target` of one frame; see `refexp.Speaker.describe`.
    #[pyo3(signature = (model, boxes, labels, target, say, track_ids=None, image_size=None, box_format="xyxy", names=None, depth=None))]
    #[allow(clippy::too_many_arguments)]
    fn describe(
        &self,
        py: Python<'_>,
        model: &PyModel,
        boxes: &Bound<'_, PyAny>,
        labels: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        say: Say,
        track_ids: Option<&Bound<'_, PyAny>>,
        image_size: Option<&Bound<'_, PyAny>>,
        box_format: &str,
        names: Option<&Bound<'_, PyAny>>,
        depth: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyExpression> {
        let (method, opts) = say_options(&say)?;
        let scene = build_scene(boxes, labels, names, image_size, box_format, depth)?;
        let t = extract_index(target, "target")?;
        let track_ids = match track_ids.filter(|v| !v.is_none()) {
            None => None,
            Some(v) => Some(extract_track_ids(v)?),
        };
        let m = &model.inner;
        let inner = &self.inner;
        py.detach(|| {
            let mut sp = inner.lock().unwrap_or_else(|p| p.into_inner());
            let e = sp.describe(m, &scene, track_ids.as_deref(), t, method, &opts)?;
            // Labels from the scene the speaker spoke about (it may name remembered objects).
            Ok(PyExpression::new(e, sp.work_scene().unwrap_or(&scene)))
        })
        .map_err(to_py)
    }

    /// Track ids of the last frame's objects, then of the remembered ones.
    fn track_ids(&self) -> Vec<i64> {
        let sp = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        sp.track_ids().to_vec()
    }

    /// Forgets every track and every word said.
    fn reset(&self) {
        let mut sp = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        sp.reset();
    }
}

/// What a listener in `frame` makes of an expression's parts, looked up in `scene`:
/// `candidates` (the objects of the class said), `clauses` (relation keys and the objects of
/// the reference class, per clause) or a `position` (side, rank); with the soft listener
/// (`model` given) or the strict one. Returns (referent or None, best score, lead, scores
/// per candidate).
#[allow(clippy::too_many_arguments)]
fn hear(
    py: Python<'_>,
    model: Option<&PyModel>,
    scene: &Scene,
    candidates: Vec<usize>,
    clauses: Vec<(Vec<String>, Vec<usize>)>,
    position: Option<(String, usize)>,
    sigma: f32,
    margin: f32,
    frame: &str,
) -> PyResult<ListenResult> {
    Options::default()
        .with_listener(sigma, margin)
        .map_err(to_py)?;
    // The words are the listener's; the scene is the camera's.
    let frame = parse_frame(frame)?;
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
            Some(m) => listeners::soft_with(&m.inner, scene, &candidates, &heard, sigma),
            None => listeners::scores(scene, &candidates, &heard, sigma, true, |_, _| {
                [0.0; crate::relation::COUNT]
            }),
        };
        listeners::decide(scores, margin)
    });
    Ok((r.referent, r.score, r.lead, r.scores))
}

/// A listener's verdict on scores: the best candidate unless the runner-up reaches
/// (1 - margin) of its score; see `refexp.listen`.
#[pyfunction]
fn decide(scores: Vec<(usize, f32)>, margin: f32) -> PyResult<ListenResult> {
    Options::default()
        .with_listener(1.0, margin)
        .map_err(to_py)?;
    let r = listeners::decide(scores, margin);
    Ok((r.referent, r.score, r.lead, r.scores))
}

/// What `listen` returns to Python: (referent, best score, lead, scores per candidate).
type ListenResult = (Option<usize>, f32, f32, Vec<(usize, f32)>);

/// The paper's geometric rules: (M, 6) booleans, whether each relation's rule holds for
/// "target_boxes[k] REL reference_boxes[k]"; see `refexp.rule_relations`.
#[pyfunction]
#[pyo3(signature = (target_boxes, reference_boxes, image_size=None, box_format="xyxy"))]
fn rule_relations<'py>(
    py: Python<'py>,
    target_boxes: &Bound<'py, PyAny>,
    reference_boxes: &Bound<'py, PyAny>,
    image_size: Option<&Bound<'py, PyAny>>,
    box_format: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let (t, r) = pair_boxes(target_boxes, reference_boxes, image_size, box_format)?;
    let out: Vec<bool> = t
        .iter()
        .zip(&r)
        .flat_map(|(a, b)| Relation::ALL.map(|rel| rel.rule_holds(a, b)))
        .collect();
    Ok(PyArray1::from_vec(py, out)
        .reshape([t.len(), Relation::ALL.len()])?
        .into_any())
}

/// The instruction-set path the kernels use on this CPU: "avx512", "avx2" or "portable".
#[pyfunction]
fn simd_path() -> &'static str {
    crate::kernel::Isa::current().name()
}

/// Threads of refexp's pool (`REFEXP_NUM_THREADS`, else one per core).
#[pyfunction]
fn num_threads() -> usize {
    crate::parallel::threads()
}

/// Turns rayon parallelism on or off for this process (also: environment `REFEXP_PARALLEL=0`).
#[pyfunction]
fn set_parallel(enabled: bool) {
    crate::parallel::set_enabled(enabled);
}

/// Whether rayon parallelism is on.
#[pyfunction]
fn parallel_enabled() -> bool {
    crate::parallel::enabled()
}

#[pymodule]
#[pyo3(name = "_refexp")]
fn refexp_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<PyModel>()?;
    m.add_class::<PyExpression>()?;
    m.add_class::<PySpeaker>()?;
    m.add_class::<PyCoco>()?;
    m.add_class::<PyScene>()?;
    m.add_function(wrap_pyfunction!(describe, m)?)?;
    m.add_function(wrap_pyfunction!(describe_all, m)?)?;
    m.add_function(wrap_pyfunction!(describe_batch, m)?)?;
    m.add_function(wrap_pyfunction!(simd_path, m)?)?;
    m.add_function(wrap_pyfunction!(rule_relations, m)?)?;
    m.add_function(wrap_pyfunction!(decide, m)?)?;
    m.add_function(wrap_pyfunction!(_expression, m)?)?;
    m.add_function(wrap_pyfunction!(parse_scene, m)?)?;
    m.add_function(wrap_pyfunction!(annotate_lines, m)?)?;
    m.add_function(wrap_pyfunction!(num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(set_parallel, m)?)?;
    m.add_function(wrap_pyfunction!(parallel_enabled, m)?)?;
    m.add(
        "RELATIONS",
        PyTuple::new(py, Relation::ALL.map(Relation::key))?,
    )?;
    m.add(
        "MIRRORED",
        PyTuple::new(py, Relation::ALL.map(|r| r.mirrored().key()))?,
    )?;
    m.add(
        "PHRASES",
        PyTuple::new(py, Relation::ALL.map(Relation::phrase))?,
    )?;
    m.add("FORMAT_VERSION", crate::model::FORMAT_VERSION)?;
    m.add("MAX_OBJECTS", MAX_OBJECTS)?;
    m.add("COORD_TOLERANCE", crate::scene::COORD_TOLERANCE)?;
    m.add("DEFAULT_SIGMA", DEFAULT_SIGMA)?;
    m.add("DEFAULT_CHECK_MARGIN", DEFAULT_CHECK_MARGIN)?;
    m.add("POSITION_GAP", listeners::POSITION_GAP)?;
    m.add("DEPTH_GAP", crate::relation::DEPTH_GAP)?;
    Ok(())
}
