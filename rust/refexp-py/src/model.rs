//! `refexp._refexp.Model`: the RPN and RIN networks (the Python `refexp.Model` wraps it).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyBytes, PyMemoryView};
use refexp::nets::mlp::{Activation, Dense, Mlp};
use refexp::relation::Relation;
use refexp::Model;

use crate::errors::{input, model_error, to_py};
use crate::pairs::PyPairs;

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
    pub inner: Model,
    /// Marked by `python/refexp/model.py` once it found these networks to be other than the
    /// bundled ones: the learned method speaks with them without a warning ([`crate::plain`]).
    not_bundled: AtomicBool,
}

impl PyModel {
    fn new(inner: Model) -> PyModel {
        PyModel {
            inner,
            not_bundled: AtomicBool::new(false),
        }
    }

    /// Whether these networks were marked as other than the bundled ones.
    pub fn not_bundled(&self) -> bool {
        self.not_bundled.load(Ordering::Relaxed)
    }
}

#[pymethods]
impl PyModel {
    /// Marks these networks as other than the bundled ones (their content hash differs): the
    /// learned method's warning is not for them.
    fn mark_not_bundled(&self) {
        self.not_bundled.store(true, Ordering::Relaxed);
    }

    /// Loads a weights file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyModel> {
        let inner = py.detach(|| Model::load(&path)).map_err(to_py)?;
        Ok(PyModel::new(inner))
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
        Ok(PyModel::new(inner))
    }

    /// Parses the bytes of a weights file (bytes, bytearray or memoryview).
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: &Bound<'_, PyAny>) -> PyResult<PyModel> {
        let bytes: Vec<u8> = if data.is_instance_of::<PyBytes>()
            || data.is_instance_of::<PyByteArray>()
            || data.is_instance_of::<PyMemoryView>()
        {
            data.extract().or_else(|_| {
                data.call_method0("tobytes")
                    .and_then(|b| b.extract())
                    .map_err(|_| input("data must be bytes, a bytearray or a memoryview"))
            })?
        } else {
            return Err(input(format!(
                "data must be the bytes of a weights file (bytes, bytearray or memoryview), \
                 got {}",
                data.get_type().name().map_or("?".into(), |n| n.to_string())
            )));
        };
        let inner = py.detach(|| Model::from_bytes(&bytes)).map_err(to_py)?;
        Ok(PyModel::new(inner))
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
    fn presence<'py>(&self, py: Python<'py>, pairs: &PyPairs) -> PyResult<Bound<'py, PyAny>> {
        let (m, t, r) = (&self.inner, &pairs.targets, &pairs.references);
        let out: Vec<f32> = py.detach(|| m.presence(t, r).into_iter().flatten().collect());
        Ok(PyArray1::from_vec(py, out)
            .reshape([t.len(), 6])?
            .into_any())
    }

    /// RIN informativeness (M,) for M (target, reference, relation index) triples.
    fn informativeness<'py>(
        &self,
        py: Python<'py>,
        pairs: &PyPairs,
        relations: Vec<i64>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let (m, t, r) = (&self.inner, &pairs.targets, &pairs.references);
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
        let out: Vec<f32> = py.detach(|| m.informativeness(t, r, &rels));
        Ok(PyArray1::from_vec(py, out))
    }
}
