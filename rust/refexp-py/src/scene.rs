//! Scenes from Python: `refexp._refexp.Scene` (checked and prepared once, the one way a
//! scene enters the core), what is said of it and heard in it, and `describe_batch`.

use numpy::PyUntypedArray;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyInt, PyList, PyMapping, PyString, PyTuple};
use refexp::grammar::parse::parse;
use refexp::grammar::spelling::closest_label;
use refexp::grammar::{label, render};
use refexp::listen::{self, Ear, Hearing, Voice};
use refexp::scene::Scene;

use crate::convert::{build_scene, extract_index, list_or_tuple, SceneArgs};
use crate::errors::{input, to_py};
use crate::expression::PyExpression;
use crate::model::PyModel;
use crate::options::PyOptions;
use crate::plain;

/// Describes many scenes in one call, in parallel; see `refexp.describe_batch`. Each item is
/// a tuple or list (boxes, labels, target) or (boxes, labels, target, depth). A value that is
/// not a numpy array, list, tuple, int or None (a torch tensor, say) is given to `convert`
/// first (`refexp._convert.as_array`).
///
/// The scenes are built, described and wrapped [`CHUNK`] per thread at a time, so that each
/// scene's memory is still in the core's cache when it is described and its result wrapped.
/// The result is the same as building every scene first: a malformed item raises when it is
/// reached, and an error of the description (a scene over the pair budget) only once every
/// item has been read, the first such item's.
#[pyfunction]
#[pyo3(signature = (model, scenes, options, image_size=None, box_format="xyxy", names=None, convert=None))]
#[allow(clippy::too_many_arguments)]
pub fn describe_batch(
    py: Python<'_>,
    model: &PyModel,
    scenes: &Bound<'_, PyAny>,
    options: &PyOptions,
    image_size: Option<&Bound<'_, PyAny>>,
    box_format: &str,
    names: Option<&Bound<'_, PyAny>>,
    convert: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<PyExpression>> {
    let opts = options.speaking()?;
    let shape = "scenes must be a sequence of (boxes, labels, target) tuples";
    if scenes.is_instance_of::<PyString>()
        || scenes.is_instance_of::<PyBytes>()
        || scenes.cast::<PyMapping>().is_ok()
    {
        return Err(input(shape));
    }
    let m = &model.inner;
    let threads = if refexp::parallel::enabled() {
        refexp::parallel::threads()
    } else {
        1
    };
    let chunk = CHUNK * threads.max(1);
    let mut items: Vec<(Scene, usize)> = Vec::with_capacity(chunk);
    let mut out: Vec<PyExpression> = Vec::new();
    let mut failed: Option<PyErr> = None;
    let mut flush = |items: &mut Vec<(Scene, usize)>, out: &mut Vec<PyExpression>| {
        if failed.is_some() {
            // The call raises: the items after are only read (and checked).
            items.clear();
            return;
        }
        let results = py.detach(|| refexp::describe_batch(m, items, &opts));
        for (r, (scene, _)) in results.into_iter().zip(items.drain(..)) {
            match r {
                Ok(e) if failed.is_none() => out.push(PyExpression::new(e, &scene)),
                Ok(_) => {}
                Err(e) => {
                    failed.get_or_insert_with(|| to_py(e));
                }
            }
        }
    };
    for (k, item) in scenes.try_iter().map_err(|_| input(shape))?.enumerate() {
        let item = item?;
        let parts = item_parts(&item, convert).ok_or_else(|| {
            input(format!(
                "scenes[{k}] must be a (boxes, labels, target) or (boxes, labels, target, depth) tuple"
            ))
        })?;
        let parts = parts?;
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
        if items.len() == chunk {
            flush(&mut items, &mut out);
        }
    }
    flush(&mut items, &mut out);
    match failed {
        Some(e) => Err(e),
        None => Ok(out),
    }
}

/// Scenes built, described and wrapped at a time per thread by `describe_batch`.
const CHUNK: usize = 32;

/// An item's three or four values (None: not a tuple or list of that length), each but the
/// target given to `convert` unless it is a numpy array, list, tuple, int or None.
fn item_parts<'py>(
    item: &Bound<'py, PyAny>,
    convert: Option<&Bound<'py, PyAny>>,
) -> Option<PyResult<Vec<Bound<'py, PyAny>>>> {
    let parts = list_or_tuple(item)?;
    if parts.len() != 3 && parts.len() != 4 {
        return None;
    }
    let Some(convert) = convert else {
        return Some(Ok(parts));
    };
    let plain = |v: &Bound<'py, PyAny>| {
        v.is_none()
            || v.is_exact_instance_of::<PyUntypedArray>()
            || v.is_exact_instance_of::<PyList>()
            || v.is_exact_instance_of::<PyTuple>()
            || v.is_exact_instance_of::<PyInt>()
    };
    Some(
        parts
            .into_iter()
            .enumerate()
            .map(|(k, v)| {
                if k == 2 || plain(&v) {
                    Ok(v)
                } else {
                    convert.call1((v,))
                }
            })
            .collect(),
    )
}

/// Builds the scene and describes `target` in one call: `refexp.describe` (the same as
/// `Scene(...).describe(...)`, without the scene object).
#[pyfunction]
#[pyo3(signature = (model, boxes, labels, target, options, image_size=None, box_format="xyxy", names=None, depth=None))]
#[allow(clippy::too_many_arguments)]
pub fn describe(
    py: Python<'_>,
    model: &PyModel,
    boxes: &Bound<'_, PyAny>,
    labels: &Bound<'_, PyAny>,
    target: &Bound<'_, PyAny>,
    options: &PyOptions,
    image_size: Option<&Bound<'_, PyAny>>,
    box_format: &str,
    names: Option<&Bound<'_, PyAny>>,
    depth: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyExpression> {
    let scene = PyScene::new(boxes, labels, image_size, box_format, names, depth)?.inner;
    let opts = options.speaking()?;
    let t = extract_index(target, "target")?;
    let m = &model.inner;
    let e = py
        .detach(|| refexp::describe(m, &scene, t, &opts))
        .map_err(to_py)?;
    Ok(PyExpression::new(e, &scene))
}

/// `refexp.describe` for the call of a robot loop (boxes a list or an array, labels a list,
/// the settings as keywords alone or one `Options`; [`crate::plain`]): None where the Python
/// function must look at the call.
#[pyfunction]
pub fn describe_plain(
    py: Python<'_>,
    model: &Bound<'_, PyAny>,
    options: Option<&Bound<'_, PyAny>>,
    boxes: &Bound<'_, PyAny>,
    labels: &Bound<'_, PyAny>,
    target: &Bound<'_, PyAny>,
    settings: &Bound<'_, PyDict>,
) -> PyResult<Option<PyExpression>> {
    if target.is_none() || !labels.is_exact_instance_of::<PyList>() || !plain::boxes(boxes) {
        return Ok(None);
    }
    let Some((core, opts)) = plain::settings(model, options, settings)? else {
        return Ok(None);
    };
    let m = core.get();
    describe(
        py, m, boxes, labels, target, &opts, None, "xyxy", None, None,
    )
    .map(Some)
}

/// What `decide` returns to Python: (referent, best score, lead, scores per candidate,
/// whether anything fits).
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

    /// `Scene.describe` for the call of a robot loop ([`crate::plain`]): None where the
    /// Python method must look at the call.
    fn describe_plain(
        &self,
        py: Python<'_>,
        model: &Bound<'_, PyAny>,
        options: Option<&Bound<'_, PyAny>>,
        target: &Bound<'_, PyAny>,
        settings: &Bound<'_, PyDict>,
    ) -> PyResult<Option<PyExpression>> {
        let Some((core, opts)) = plain::settings(model, options, settings)? else {
            return Ok(None);
        };
        self.describe(py, core.get(), target, &opts).map(Some)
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

    /// What a listener makes of `words`: a person's words (a string; bytes are decoded,
    /// bad bytes replaced) or the robot's (an `Expression`, or `voice="robot"`); with the
    /// soft listener (`model` given) or the strict one; see `refexp.resolve`.
    #[pyo3(signature = (model, words, options, voice=None))]
    fn resolve<'py>(
        &self,
        py: Python<'py>,
        model: Option<&PyModel>,
        words: &Bound<'py, PyAny>,
        options: &PyOptions,
        voice: Option<&str>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let opts = options.listening()?;
        let (text, robot) = if let Ok(e) = words.cast::<PyExpression>() {
            (e.get().inner.text.clone(), true)
        } else if let Ok(b) = words.cast::<PyBytes>() {
            (String::from_utf8_lossy(b.as_bytes()).into_owned(), false)
        } else if words.is_instance_of::<PyString>() {
            (words.extract::<String>()?, false)
        } else {
            return Err(input(format!(
                "words must be a string or a refexp.Expression, got {}",
                words
                    .get_type()
                    .name()
                    .map_or("?".into(), |n| n.to_string())
            )));
        };
        let voice = match voice {
            None if robot => Voice::Robot,
            None | Some("person") => Voice::Person,
            Some("robot") => Voice::Robot,
            Some(other) => {
                return Err(input(format!(
                    "said_by must be 'person' or 'robot', got {other:?}"
                )))
            }
        };
        let scene = &self.inner;
        let hearing = Hearing {
            sigma: opts.sigma,
            min_lead: opts.min_lead,
            frame: opts.view.frame,
            layout: opts.view.layout,
            voice,
        };
        let keys: Vec<&str> = (0..scene.names().len() as u32)
            .map(|c| scene.class_key(c))
            .collect();
        let (parsed, answer, suggestion, said) = py.detach(|| {
            let parsed = parse(&text, &keys);
            let answer = match model {
                Some(m) => Ear::new(Some(&m.inner), scene, hearing).answer(&parsed, false),
                None => Ear::<refexp::Model>::new(None, scene, hearing).answer(&parsed, true),
            };
            let suggestion = answer
                .missing
                .as_deref()
                .and_then(|m| closest_label(m, &keys))
                .map(str::to_owned);
            let display = |k: Option<&str>| match k {
                None => "one".to_string(),
                Some(k) => scene
                    .class_of_key(k)
                    .map_or_else(|| k.to_string(), |c| scene.names()[c as usize].to_string()),
            };
            let said = render::phrase(&parsed.phrase, &display, opts.view.layout);
            (parsed, answer, suggestion, said)
        });
        let d = PyDict::new(py);
        let r = &answer.resolution;
        d.set_item("referent", r.referent)?;
        d.set_item("score", r.score)?;
        d.set_item("lead", r.lead)?;
        d.set_item("scores", r.scores.clone())?;
        d.set_item("reason", answer.reason.map(|x| x.name()))?;
        d.set_item("missing", answer.missing.clone())?;
        d.set_item("suggestion", suggestion)?;
        d.set_item("ignored", parsed.ignored.clone())?;
        d.set_item("truncated", parsed.truncated)?;
        d.set_item("phrase", phrase_json(&parsed.phrase)?)?;
        d.set_item("said", said)?;
        Ok(d)
    }
}

/// A phrase as JSON text (for `refexp.listen.Parsed`).
fn phrase_json(p: &refexp::grammar::Phrase) -> PyResult<String> {
    serde_json::to_string(p).map_err(|e| input(format!("cannot describe the phrase: {e}")))
}

/// What a listener understands of `text` for a scene of classes `keys`, as JSON: the phrase
/// (class, plural, qualifiers), whether the noun is known, the ignored words.
#[pyfunction]
pub fn parse_words(
    text: &str,
    keys: Vec<String>,
) -> PyResult<(String, bool, bool, Vec<String>, bool)> {
    let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
    let p = parse(text, &keys);
    Ok((
        phrase_json(&p.phrase)?,
        p.known,
        p.heard_object,
        p.ignored,
        p.truncated,
    ))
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

/// Every word and wording the listener knows, by what it means: a dict of category -> list of
/// wordings (see `docs/grammar.md`).
#[pyfunction]
pub fn lexicon(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use refexp::grammar::lexicon as lx;
    use refexp::grammar::lexicon::Meaning;
    let d = PyDict::new(py);
    let mut by: std::collections::BTreeMap<String, Vec<&str>> = Default::default();
    for (w, m) in lx::WORDINGS {
        let kind = match m {
            Meaning::Relation(r) => r.key().to_string(),
            Meaning::Nearest => "nearest".into(),
            Meaning::Farthest => "farthest".into(),
            Meaning::Between => "between".into(),
            Meaning::Place(_, _, None, _) => "middle".into(),
            Meaning::Place(..) => "position".into(),
            Meaning::From(..) => "from".into(),
        };
        by.entry(kind).or_default().push(w);
    }
    for (w, _, _, rank) in lx::PLACE_WORDS {
        let kind = if rank.is_some() {
            "before the label: position"
        } else {
            "before the label: middle"
        };
        by.entry(kind.into()).or_default().push(w);
    }
    let before = lx::RANK_WORDS
        .iter()
        .map(|w| w.0)
        .chain(lx::LAST.iter().copied());
    by.entry("before the label: ordinal".into())
        .or_default()
        .extend(before);
    by.entry("before the label: nearest".into())
        .or_default()
        .extend(lx::NEAR_WORDS);
    by.entry("before the label: farthest".into())
        .or_default()
        .extend(lx::FAR_WORDS);
    by.entry("any class".into()).or_default().extend(lx::ANY);
    by.entry("people".into())
        .or_default()
        .extend(lx::PEOPLE.iter().map(|p| p.0));
    by.entry("fillers".into()).or_default().extend(lx::FILLERS);
    for (k, v) in by {
        d.set_item(k, v)?;
    }
    Ok(d)
}
