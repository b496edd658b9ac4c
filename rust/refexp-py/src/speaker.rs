//! `refexp._refexp.Speaker`: the stateful speaker behind `refexp.Speaker`. Thread-safe: calls
//! take a lock, always with the GIL released (so a long call stalls no other Python thread).

use std::sync::{Mutex, MutexGuard};

use pyo3::prelude::*;
use refexp::speaker::{Speaker, StreamOptions, Target};

use crate::convert::{arg_f32, arg_int, extract_index, extract_track_ids};
use crate::errors::{input, to_py};
use crate::expression::PyExpression;
use crate::model::PyModel;
use crate::options::PyOptions;
use crate::scene::PyScene;

#[pyclass(frozen, name = "Speaker", module = "refexp._refexp")]
pub struct PySpeaker {
    inner: Mutex<Speaker>,
}

impl PySpeaker {
    /// The speaker, locked; the caller has released the GIL.
    fn lock(&self) -> MutexGuard<'_, Speaker> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl PySpeaker {
    #[new]
    fn new(
        hold_lead: &Bound<'_, PyAny>,
        switch_after: &Bound<'_, PyAny>,
        better_by: &Bound<'_, PyAny>,
        min_iou: &Bound<'_, PyAny>,
        memory: &Bound<'_, PyAny>,
    ) -> PyResult<PySpeaker> {
        let frames = |v, name| arg_int(v, name, 0, i64::from(u32::MAX)).map(|x| x as u32);
        let opts = StreamOptions {
            hold_lead: arg_f32(hold_lead, "hold_lead")?,
            switch_after: frames(switch_after, "switch_after")?,
            better_by: arg_f32(better_by, "better_by")?,
            min_iou: arg_f32(min_iou, "min_iou")?,
            memory: frames(memory, "memory")?,
        };
        Ok(PySpeaker {
            inner: Mutex::new(Speaker::new(opts).map_err(to_py)?),
        })
    }

    /// Describes `target` (an index) or `target_track` of one frame (a prepared scene); see
    /// `refexp.Speaker.describe`.
    #[pyo3(signature = (model, scene, target, options, track_ids=None, frame_id=None, target_track=None))]
    #[allow(clippy::too_many_arguments)]
    fn describe(
        &self,
        py: Python<'_>,
        model: &PyModel,
        scene: &PyScene,
        target: Option<&Bound<'_, PyAny>>,
        options: &PyOptions,
        track_ids: Option<&Bound<'_, PyAny>>,
        frame_id: Option<String>,
        target_track: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyExpression> {
        let opts = options.speaking()?;
        let scene = &scene.inner;
        let target = match (target.filter(|t| !t.is_none()), target_track) {
            (Some(t), None) => Target::Index(extract_index(t, "target")?),
            (None, Some(id)) => Target::Track(arg_int(id, "target_track", i64::MIN, i64::MAX)?),
            (Some(_), Some(_)) => {
                return Err(input("give the target or target_track, not both"));
            }
            (None, None) => return Err(input("describe needs the target (or target_track)")),
        };
        let track_ids = match track_ids.filter(|v| !v.is_none()) {
            None => None,
            Some(v) => Some(extract_track_ids(v)?),
        };
        let m = &model.inner;
        py.detach(|| {
            let mut sp = self.lock();
            let e = sp.describe(
                m,
                scene,
                track_ids.as_deref(),
                frame_id.as_deref(),
                target,
                &opts,
            )?;
            // Labels from the scene the speaker spoke about (it may name remembered objects).
            Ok(PyExpression::new(e, sp.work_scene().unwrap_or(scene)))
        })
        .map_err(to_py)
    }

    /// Track ids of the last frame's objects, then of the remembered ones.
    fn track_ids(&self, py: Python<'_>) -> Vec<i64> {
        py.detach(|| self.lock().track_ids().to_vec())
    }

    /// Forgets every track and every word said.
    fn reset(&self, py: Python<'_>) {
        py.detach(|| self.lock().reset());
    }
}
