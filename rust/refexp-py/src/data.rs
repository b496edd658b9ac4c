//! Datasets from Python: scene files, COCO, and annotating lines of scene JSON into Arrow
//! buffers (see `refexp.data`).

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use refexp::annotate::columns::{Columns, StrColumn};
use refexp::annotate::{self, Targets};
use refexp::io::coco::Coco;
use refexp::io::scene_file::{self, SceneDoc};

use crate::errors::{input, to_py};
use crate::model::PyModel;
use crate::options::PyOptions;

/// A scene file's fields: (boxes, labels, image_size, box_format, track_ids, depth, id, image,
/// object_ids); see `refexp.scene_file`.
type SceneFields = (
    Vec<[f32; 4]>,
    Vec<String>,
    Option<(f32, f32)>,
    &'static str,
    Option<Vec<i64>>,
    Option<Vec<f32>>,
    Option<String>,
    Option<String>,
    Option<Vec<String>>,
);

fn fields(d: SceneDoc) -> SceneFields {
    (
        d.boxes,
        d.labels,
        d.image_size,
        d.format_name,
        d.track_ids,
        d.depth,
        d.id,
        d.image,
        d.object_ids,
    )
}

/// Parses and checks the text of a scene file; see `refexp.scene_file`.
#[pyfunction]
pub fn parse_scene(text: &str) -> PyResult<SceneFields> {
    scene_file::parse(text).map(fields).map_err(to_py)
}

/// Reads and checks a scene file (bounded; errors name the file).
#[pyfunction]
pub fn read_scene(py: Python<'_>, path: PathBuf) -> PyResult<SceneFields> {
    py.detach(|| scene_file::read(&path))
        .map(fields)
        .map_err(to_py)
}

/// A string column as (data bytes, int32 offsets, validity or None when nothing is null) for
/// `pyarrow.StringArray.from_buffers`.
type StrBuffers<'py> = (
    Bound<'py, PyBytes>,
    Bound<'py, PyArray1<i32>>,
    Option<Bound<'py, PyArray1<bool>>>,
);

fn strings(py: Python<'_>, mut c: StrColumn) -> StrBuffers<'_> {
    if c.offsets.is_empty() {
        c.offsets.push(0);
    }
    let valid = c.has_nulls().then(|| PyArray1::from_vec(py, c.valid));
    (
        PyBytes::new(py, &c.data),
        PyArray1::from_vec(py, c.offsets),
        valid,
    )
}

/// What `annotate_lines` returns: the columns, and (line index, message) per bad line.
type Annotations<'py> = (Bound<'py, PyDict>, Vec<(usize, String)>);

/// Annotates lines of scene JSON: (columns, errors). Columns come as Arrow-ready buffers:
/// strings (scene_id, image, object_id, label, text, form, relation_values) as (bytes,
/// offsets, validity), relation_offsets (int32, per row into relation_values), image_size
/// (M x 2 float32) with image_size_valid, object (int32), box (M x 4 float32), reference
/// (int64, -1 for none), unique (bool), lead (float32, NaN for none), and method (one
/// string). Errors are (line index, message). See `refexp.annotate`.
#[pyfunction]
pub fn annotate_lines<'py>(
    py: Python<'py>,
    model: &PyModel,
    lines: Vec<String>,
    options: &PyOptions,
    targets: &str,
) -> PyResult<Annotations<'py>> {
    let opts = options.speaking()?;
    let targets = Targets::parse(targets).ok_or_else(|| {
        input(format!(
            "targets must be 'ambiguous' or 'all', got {targets:?}"
        ))
    })?;
    let m = &model.inner;
    let (cols, errors) = py
        .detach(|| {
            let results = annotate::annotate_lines(m, &lines, &opts, targets);
            let mut c = Columns::default();
            let mut errors = Vec::new();
            for (k, r) in results.into_iter().enumerate() {
                match r {
                    Err(e) => errors.push((k, e.to_string())),
                    Ok(a) => c.add(&a)?,
                }
            }
            Ok::<_, refexp::Error>((c, errors))
        })
        .map_err(to_py)?;
    let d = PyDict::new(py);
    let rows = cols.rows();
    d.set_item("rows", rows)?;
    d.set_item("scene_id", strings(py, cols.scene_id))?;
    d.set_item("image", strings(py, cols.image))?;
    d.set_item(
        "image_size",
        PyArray1::from_vec(py, cols.image_size).reshape([rows, 2])?,
    )?;
    d.set_item(
        "image_size_valid",
        PyArray1::from_vec(py, cols.image_size_valid),
    )?;
    d.set_item("object_id", strings(py, cols.object_id))?;
    d.set_item("label", strings(py, cols.label))?;
    d.set_item("text", strings(py, cols.text))?;
    d.set_item("form", strings(py, cols.form))?;
    d.set_item("relation_values", strings(py, cols.relation_values))?;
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
    d.set_item("lead", PyArray1::from_vec(py, cols.lead))?;
    d.set_item("method", opts.method.name())?;
    Ok((d, errors))
}

/// One COCO image's objects: (labels, `[x, y, w, h]` boxes, scores (NaN where none), ids).
type CocoObjects = (Vec<String>, Vec<[f64; 4]>, Vec<f64>, Vec<Option<String>>);

/// A COCO instances file, read by the one COCO reader; see `refexp.data.sources` and
/// `refexp.detect.from_coco`.
#[pyclass(frozen, name = "Coco", module = "refexp._refexp")]
pub struct PyCoco {
    inner: Coco,
}

#[pymethods]
impl PyCoco {
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<PyCoco> {
        let inner = py.detach(|| Coco::read(&path)).map_err(to_py)?;
        Ok(PyCoco { inner })
    }

    /// A COCO document given as JSON text.
    #[staticmethod]
    fn from_text(py: Python<'_>, text: &str) -> PyResult<PyCoco> {
        let inner = py.detach(|| Coco::parse(text)).map_err(to_py)?;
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

    /// The index of the image with id `id` (compared as text), or None.
    fn find(&self, id: &str) -> Option<usize> {
        self.inner.find(id)
    }

    /// The ids of every image, in file order.
    fn image_ids(&self) -> Vec<String> {
        (0..self.inner.len())
            .filter_map(|k| self.inner.image_id(k))
            .collect()
    }

    /// Image `k`'s (width, height) and file name.
    fn image(&self, k: usize) -> PyResult<((f64, f64), Option<String>)> {
        self.inner
            .image(k)
            .map(|(size, name)| (size, name.map(str::to_owned)))
            .ok_or_else(|| input(format!("image index {k} is out of range")))
    }

    /// Image `k`'s kept (non-crowd) objects.
    fn objects(&self, k: usize) -> CocoObjects {
        let own = self.inner.objects(k);
        let names = self.inner.names();
        (
            own.iter().map(|o| names[o.class].clone()).collect(),
            own.iter().map(|o| o.bbox).collect(),
            own.iter().map(|o| o.score.unwrap_or(f64::NAN)).collect(),
            own.iter().map(|o| o.id.clone()).collect(),
        )
    }
}
