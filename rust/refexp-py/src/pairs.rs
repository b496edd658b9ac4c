//! `refexp._refexp.Pairs`: (target, reference) box pairs, checked and encoded once, for the
//! raw networks (`Model.presence`, `Model.informativeness`) and the paper's rules
//! (`refexp.rule_relations`).

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use refexp::geom::{encode_boxes, BoxXywh};
use refexp::relation::Relation;

use crate::convert::{extract_boxes, extract_image_size, parse_format};
use crate::errors::{input, to_py};

#[pyclass(frozen, name = "Pairs", module = "refexp._refexp")]
pub struct PyPairs {
    pub targets: Vec<BoxXywh>,
    pub references: Vec<BoxXywh>,
}

#[pymethods]
impl PyPairs {
    #[new]
    #[pyo3(signature = (target_boxes, reference_boxes, image_size=None, box_format="xyxy"))]
    fn new(
        target_boxes: &Bound<'_, PyAny>,
        reference_boxes: &Bound<'_, PyAny>,
        image_size: Option<&Bound<'_, PyAny>>,
        box_format: &str,
    ) -> PyResult<PyPairs> {
        let format = parse_format(box_format)?;
        let size = extract_image_size(image_size)?;
        let t = extract_boxes(target_boxes, "target_boxes")?;
        let r = extract_boxes(reference_boxes, "reference_boxes")?;
        if t.len() != r.len() {
            return Err(input(format!(
                "got {} target boxes but {} reference boxes: they must have the same length",
                t.len(),
                r.len()
            )));
        }
        Ok(PyPairs {
            targets: encode_boxes(&t, format, size, "target box").map_err(to_py)?,
            references: encode_boxes(&r, format, size, "reference box").map_err(to_py)?,
        })
    }

    fn __len__(&self) -> usize {
        self.targets.len()
    }

    /// The paper's geometric rules: (M, 6) booleans, whether each relation's rule holds for
    /// "target REL reference"; see `refexp.rule_relations`.
    fn rule_relations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let out: Vec<bool> = self
            .targets
            .iter()
            .zip(&self.references)
            .flat_map(|(a, b)| Relation::ALL.map(|rel| rel.rule_holds(a, b)))
            .collect();
        Ok(PyArray1::from_vec(py, out)
            .reshape([self.targets.len(), Relation::ALL.len()])?
            .into_any())
    }
}
