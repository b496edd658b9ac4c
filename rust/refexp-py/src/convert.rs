//! Python values into the core's types, once, with errors that name the argument.

use std::collections::HashMap;

use numpy::{AllowTypeChange, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use refexp::geom::BoxFormat;
use refexp::grammar::label::Label;
use refexp::scene::{Scene, MAX_OBJECTS};

use crate::errors::{input, to_py};
use crate::labels::label_of;

/// The Python type name of `v`, for messages.
fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map_or_else(|_| "?".to_string(), |n| n.to_string())
}

/// A number (int or float, not bool) as f32.
pub fn arg_f32(v: &Bound<'_, PyAny>, name: &str) -> PyResult<f32> {
    let number = (v.is_instance_of::<PyFloat>() || v.is_instance_of::<PyInt>())
        && !v.is_instance_of::<PyBool>();
    let x: Option<f64> = if number {
        v.extract().ok()
    } else {
        // numpy scalars and other objects with __float__, but never strings or bools
        (!v.is_instance_of::<PyString>()
            && !v.is_instance_of::<PyBool>()
            && v.hasattr("__float__")?)
        .then(|| v.extract().ok())
        .flatten()
    };
    x.map(|x| x as f32).ok_or_else(|| {
        input(format!(
            "{name} must be a number, got {} {}",
            type_name(v),
            repr(v)
        ))
    })
}

/// A bool (not an int).
pub fn arg_bool(v: &Bound<'_, PyAny>, name: &str) -> PyResult<bool> {
    if v.is_instance_of::<PyBool>() {
        return v.extract();
    }
    Err(input(format!(
        "{name} must be True or False, got {} {}",
        type_name(v),
        repr(v)
    )))
}

/// Which of `words` the object `v` is when it is that word's interned `str` (as a keyword's
/// name and a string literal in Python code are), found by identity, so that no text is made
/// of it (under the stable ABI reading a `str`'s text makes a bytes object); None otherwise.
/// `table` holds the interned words, made on first use.
pub fn interned_index(
    v: &Bound<'_, PyAny>,
    table: &'static PyOnceLock<Vec<Py<PyString>>>,
    words: &[&str],
) -> Option<usize> {
    let py = v.py();
    let interned = table.get_or_init(py, || {
        words
            .iter()
            .map(|w| PyString::intern(py, w).unbind())
            .collect()
    });
    interned.iter().position(|w| w.as_ptr() == v.as_ptr())
}

/// A str.
pub fn arg_str(v: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    if v.is_instance_of::<PyString>() {
        return v.extract();
    }
    Err(input(format!(
        "{name} must be a string, got {} {}",
        type_name(v),
        repr(v)
    )))
}

/// An integer (not a bool, not a float) in `lo..=hi`.
pub fn arg_int(v: &Bound<'_, PyAny>, name: &str, lo: i64, hi: i64) -> PyResult<i64> {
    let int = v.is_instance_of::<PyInt>() && !v.is_instance_of::<PyBool>();
    let x: Option<i64> = if int { v.extract().ok() } else { None };
    match x {
        Some(x) if (lo..=hi).contains(&x) => Ok(x),
        Some(_) | None if int => Err(input(format!(
            "{name} must be an integer in [{lo}, {hi}], got {}",
            repr(v)
        ))),
        _ => Err(input(format!(
            "{name} must be an integer, got {} {}",
            type_name(v),
            repr(v)
        ))),
    }
}

/// `repr(v)`, shortened.
pub fn repr(v: &Bound<'_, PyAny>) -> String {
    let r = v.repr().map_or_else(|_| "?".to_string(), |r| r.to_string());
    if r.chars().count() > 60 {
        format!("{}...", r.chars().take(57).collect::<String>())
    } else {
        r
    }
}

/// Any array-like of shape (N, 4) → rows. An empty input gives no rows.
pub fn extract_boxes(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[f32; 4]>> {
    with_boxes(obj, what, |rows| Ok(rows.to_vec()))
}

/// `f` of the rows of an array-like of shape (N, 4) (none when it is empty): a C-ordered
/// float32 array's own memory, without a copy; a list or tuple of rows of plain numbers read
/// straight ([`plain_rows`]); any other input converted by numpy first.
pub fn with_boxes<R>(
    obj: &Bound<'_, PyAny>,
    what: &str,
    f: impl FnOnce(&[[f32; 4]]) -> PyResult<R>,
) -> PyResult<R> {
    if let Some(rows) = plain_rows(obj) {
        return f(&rows);
    }
    let arr: PyArrayLikeDyn<'_, f32, AllowTypeChange> = obj.extract().map_err(|e: PyErr| {
        input(format!(
            "{what} must be an array-like of numbers with shape (N, 4): {}",
            e.value(obj.py())
        ))
    })?;
    let shape = arr.shape().to_vec();
    if arr.len() == 0 {
        return f(&[]);
    }
    if shape.len() != 2 || shape[1] != 4 {
        return Err(input(format!(
            "{what} must have shape (N, 4), got shape {}",
            fmt_shape(&shape)
        )));
    }
    // as_slice accepts Fortran order too: only take the flat path for C order.
    if let (true, Ok(flat)) = (arr.is_c_contiguous(), arr.as_slice()) {
        return f(flat.as_chunks::<4>().0);
    }
    let view = arr.as_array();
    let rows: Vec<[f32; 4]> = (0..shape[0])
        .map(|i| [view[[i, 0]], view[[i, 1]], view[[i, 2]], view[[i, 3]]])
        .collect();
    f(&rows)
}

/// Calls `f` on each item of a list or a tuple, in order, until it gives None; the number of
/// items, or None for anything else (or when `f` gave None). Reading them runs no Python code.
fn for_items<'py>(
    obj: &Bound<'py, PyAny>,
    mut f: impl FnMut(&Bound<'py, PyAny>) -> Option<()>,
) -> Option<usize> {
    if let Ok(l) = obj.cast::<PyList>() {
        l.iter().try_for_each(|x| f(&x))?;
        Some(l.len())
    } else if let Ok(t) = obj.cast::<PyTuple>() {
        t.iter().try_for_each(|x| f(&x))?;
        Some(t.len())
    } else {
        None
    }
}

/// The rows of a non-empty list or tuple of lists or tuples of four numbers that are exactly
/// Python `float`s or `int`s, each the float32 numpy's conversion gives (the nearest, as
/// `np.asarray(obj, np.float32)` rounds it), read without numpy (for 20 boxes about a fifth
/// of the 5.3 µs numpy's conversion took). None for anything else, which numpy converts (and whose errors it
/// words) as before: another type of row or number (bool, numpy scalars, objects with
/// `__float__`), a row of another length, an int beyond 2^24 (where float32 is not exact),
/// or a finite float beyond float32's range (numpy warns of its overflow).
fn plain_rows(obj: &Bound<'_, PyAny>) -> Option<Vec<[f32; 4]>> {
    let mut rows = Vec::new();
    let n = for_items(obj, |row| {
        let (mut b, mut k) = ([0.0f32; 4], 0);
        for_items(row, |v| {
            *b.get_mut(k)? = plain_number(v)?;
            k += 1;
            Some(())
        })?;
        (k == 4).then(|| rows.push(b))
    })?;
    (n > 0).then_some(rows)
}

/// An exact Python `float`, or an exact `int` of at most 2^24 in size, as float32 ([`plain_rows`]).
fn plain_number(v: &Bound<'_, PyAny>) -> Option<f32> {
    if let Ok(f) = v.cast_exact::<PyFloat>() {
        let x = f.value();
        let y = x as f32;
        return (y.is_finite() || !x.is_finite()).then_some(y);
    }
    if v.is_exact_instance_of::<PyInt>() {
        let i: i64 = v.extract().ok()?;
        return (i.unsigned_abs() <= 1 << 24).then_some(i as f32);
    }
    None
}

pub fn fmt_shape(shape: &[usize]) -> String {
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

/// Distinct label objects up to which [`distinct_labels`] looks each up once.
const DISTINCT_LABELS: usize = 32;

/// The items of a list or a tuple (None for anything else), without Python code run.
pub fn list_or_tuple<'py>(obj: &Bound<'py, PyAny>) -> Option<Vec<Bound<'py, PyAny>>> {
    if let Ok(l) = obj.cast::<PyList>() {
        Some(l.iter().collect())
    } else if let Ok(t) = obj.cast::<PyTuple>() {
        Some(t.iter().collect())
    } else {
        None
    }
}

/// The labels of a list or tuple of `str` (no `names`): each distinct string object looked up
/// once ([`label_of`]), and each object's index into them. A detector's labels repeat the
/// same few `str` objects. None for anything else ([`extract_labels`] then converts, or says
/// what is wrong).
fn distinct_labels(
    obj: &Bound<'_, PyAny>,
    names: Option<&Bound<'_, PyAny>>,
) -> Option<(Vec<Label>, Vec<usize>)> {
    if names.is_some_and(|n| !n.is_none()) {
        return None;
    }
    let items = list_or_tuple(obj)?;
    // `items` holds every object for the whole call, so no address is reused meanwhile.
    // Looked up by a scan: with more distinct objects than [`DISTINCT_LABELS`], None (and the
    // plain conversion).
    let mut seen: Vec<*mut pyo3::ffi::PyObject> = Vec::with_capacity(8);
    let mut labels: Vec<Label> = Vec::with_capacity(8);
    let mut of = Vec::with_capacity(items.len());
    for item in &items {
        let p = item.as_ptr();
        let k = match seen.iter().position(|&q| q == p) {
            Some(k) => k,
            None if seen.len() < DISTINCT_LABELS => {
                labels.push(label_of(item.cast::<PyString>().ok()?)?);
                seen.push(p);
                seen.len() - 1
            }
            None => return None,
        };
        of.push(k);
    }
    Some((labels, of))
}

/// N strings, or N integers looked up in `names` (a dict or a sequence).
pub fn extract_labels(
    obj: &Bound<'_, PyAny>,
    names: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<String>> {
    if obj.is_instance_of::<PyString>() {
        return Err(input(
            "labels must be a sequence of N strings (or N integers with names=...), not one string",
        ));
    }
    let Some(names) = names.filter(|n| !n.is_none()) else {
        return obj.extract::<Vec<String>>().map_err(|_| {
            if obj.extract::<Vec<i64>>().is_ok() {
                input("labels are integers: pass names=... (a dict or a sequence mapping each id to a class name)")
            } else {
                input("labels must be a sequence of N strings (or N integers with names=...)")
            }
        });
    };
    let ids: Vec<i64> = obj
        .extract()
        .map_err(|_| input("with names=..., labels must be a sequence of N integers"))?;
    let bad_names = || {
        input("names must map integer ids to strings (dict[int, str]) or be a sequence of strings")
    };
    let lookup: Box<dyn Fn(i64) -> Option<String>> = if let Ok(d) = names.cast::<PyDict>() {
        let map: HashMap<i64, String> = d.extract().map_err(|_| bad_names())?;
        Box::new(move |i| map.get(&i).cloned())
    } else {
        if names.is_instance_of::<PyString>() {
            return Err(bad_names());
        }
        let seq: Vec<String> = names.extract().map_err(|_| bad_names())?;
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

pub fn extract_image_size(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<(f32, f32)>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    if obj.is_instance_of::<PyString>() {
        return Err(input(
            "image_size must be a pair (width, height) of numbers, not a string",
        ));
    }
    let v: Vec<f32> = obj
        .extract()
        .map_err(|_| input("image_size must be a pair (width, height) of numbers"))?;
    match v.as_slice() {
        [w, h] => Ok(Some((*w, *h))),
        _ => Err(input(format!(
            "image_size must be a pair (width, height), got {} numbers",
            v.len()
        ))),
    }
}

/// A non-negative integer index (not a bool, not a float).
pub fn extract_index(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<usize> {
    if obj.is_instance_of::<PyBool>() {
        return Err(input(format!(
            "{what} must be an integer index, not a bool"
        )));
    }
    let i: i64 = obj.extract().map_err(|_| {
        input(format!(
            "{what} must be an integer index, got {}",
            repr(obj)
        ))
    })?;
    usize::try_from(i).map_err(|_| input(format!("{what} must be a non-negative index, got {i}")))
}

pub fn parse_format(s: &str) -> PyResult<BoxFormat> {
    s.parse().map_err(to_py)
}

/// N integer track ids: a sequence of ints or an integer array (floats are refused, not
/// rounded).
pub fn extract_track_ids(obj: &Bound<'_, PyAny>) -> PyResult<Vec<i64>> {
    if obj.is_instance_of::<PyString>() {
        return Err(input("track_ids must be N integers, not a string"));
    }
    obj.extract::<Vec<i64>>()
        .map_err(|_| input("track_ids must be N integers, one per object"))
}

/// Any array-like of shape (N,): the depth per object.
pub fn extract_depth(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f32>> {
    // A list or tuple of plain numbers read straight, as boxes are ([`plain_number`]).
    let mut plain = Vec::new();
    if for_items(obj, |v| {
        plain.push(plain_number(v)?);
        Some(())
    })
    .is_some_and(|n| n > 0)
    {
        return Ok(plain);
    }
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

/// The inputs that make a scene, as every function takes them.
pub struct SceneArgs<'a, 'py> {
    pub boxes: &'a Bound<'py, PyAny>,
    pub labels: &'a Bound<'py, PyAny>,
    pub names: Option<&'a Bound<'py, PyAny>>,
    pub image_size: Option<&'a Bound<'py, PyAny>>,
    pub box_format: &'a str,
    pub depth: Option<&'a Bound<'py, PyAny>>,
}

/// The scene of `args`, checked.
pub fn build_scene(args: &SceneArgs<'_, '_>) -> PyResult<Scene> {
    let format = parse_format(args.box_format)?;
    let size = extract_image_size(args.image_size)?;
    // Labels that are a list or tuple of `str`: the boxes read in place. Nothing else runs
    // while they are (no Python code, so the array cannot change under the scene's build).
    // `Scene::from_labels` refuses too many objects.
    let scene = match distinct_labels(args.labels, args.names) {
        Some((labels, of)) => with_boxes(args.boxes, "boxes", |raw| {
            Scene::from_labels(raw, format, size, &labels, &of).map_err(to_py)
        })?,
        // Any other labels may run Python code to be read: the boxes are copied first, and
        // too many refused before the labels are read.
        None => {
            let raw = extract_boxes(args.boxes, "boxes")?;
            if raw.len() > MAX_OBJECTS {
                return Err(input(format!(
                    "the scene has {} objects; at most {MAX_OBJECTS} are supported",
                    raw.len()
                )));
            }
            let labels = extract_labels(args.labels, args.names)?;
            Scene::new(&raw, format, size, &labels).map_err(to_py)?
        }
    };
    match args.depth.filter(|d| !d.is_none()) {
        None => Ok(scene),
        Some(d) => scene.with_depth(&extract_depth(d)?).map_err(to_py),
    }
}

/// An f32 constant as the Python float of its shortest decimal (0.2, not 0.20000000298...).
pub fn decimal(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(f64::from(v))
}
