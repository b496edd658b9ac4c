//! Annotating a dataset: lines of scene JSON in, one row per described object out.
//!
//! Each line is a scene file ([`crate::scene_file`]) with an `id`. The targets are every
//! object whose class appears more than once in its scene ([`Targets::Ambiguous`]) or every
//! object ([`Targets::All`]). Lines are parsed and described in parallel on refexp's pool
//! (when parallelism is on); a bad line gives its error and the others go on.

use rayon::prelude::*;

use crate::error::{input_err, Result};
use crate::model::Model;
use crate::realise::{Expression, Method};
use crate::scene::Scene;
use crate::select::Options;
use crate::{parallel, scene_file};

/// Which objects of a scene are described.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Targets {
    /// Objects that share their class with another object of the scene.
    Ambiguous,
    /// Every object.
    All,
}

impl Targets {
    /// Parses "ambiguous" or "all".
    pub fn parse(s: &str) -> Option<Targets> {
        match s {
            "ambiguous" => Some(Targets::Ambiguous),
            "all" => Some(Targets::All),
            _ => None,
        }
    }
}

/// One annotated scene.
#[derive(Clone, Debug)]
pub struct Annotated {
    pub id: String,
    /// Where the picture is, and its size, when the line says.
    pub image: Option<String>,
    pub image_size: Option<(f32, f32)>,
    /// The source's id of each object, when the line gives them.
    pub object_ids: Option<Vec<String>>,
    /// The scene (labels in display form).
    pub scene: Scene,
    /// The boxes as the line gave them (its units and format).
    pub boxes: Vec<[f32; 4]>,
    /// The expression of every target, in object order.
    pub expressions: Vec<Expression>,
}

/// Parses and describes one line.
pub fn annotate_line(
    model: &Model,
    line: &str,
    method: Method,
    opts: &Options,
    targets: Targets,
) -> Result<Annotated> {
    let doc = scene_file::parse(line)?;
    let id = doc
        .id
        .ok_or_else(|| input_err!("the scene has no 'id' (each line needs one)"))?;
    let mut scene = Scene::new(&doc.boxes, doc.box_format, doc.image_size, &doc.labels)?;
    if let Some(d) = &doc.depth {
        scene = scene.with_depth(d)?;
    }
    let mut count = vec![0u32; scene.names().len()];
    for &c in scene.classes() {
        count[c as usize] += 1;
    }
    let wanted = |o: usize| targets == Targets::All || count[scene.class(o) as usize] > 1;
    // describe_all shares the work between targets (per class, or all pairs).
    let expressions = crate::describe_all(model, &scene, method, opts)?
        .into_iter()
        .filter(|e| wanted(e.target))
        .collect();
    Ok(Annotated {
        id,
        image: doc.image,
        image_size: doc.image_size,
        object_ids: doc.object_ids,
        scene,
        boxes: doc.boxes,
        expressions,
    })
}

/// Every line annotated, in order; spread over refexp's pool when parallelism is on.
pub fn annotate_lines<S: AsRef<str> + Sync>(
    model: &Model,
    lines: &[S],
    method: Method,
    opts: &Options,
    targets: Targets,
) -> Vec<Result<Annotated>> {
    let one = |l: &S| annotate_line(model, l.as_ref(), method, opts, targets);
    if parallel::enabled() && lines.len() > 1 {
        parallel::install(|| lines.par_iter().map(one).collect())
    } else {
        lines.iter().map(one).collect()
    }
}

/// Strings laid out as Arrow lays them out: UTF-8 bytes, `len + 1` 32-bit offsets, and a
/// validity flag per row (false: null).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StrColumn {
    pub data: Vec<u8>,
    pub offsets: Vec<i32>,
    pub valid: Vec<bool>,
}

impl StrColumn {
    /// Appends a string, or a null; an error when the column's bytes would pass Arrow's
    /// 32-bit offsets (2 GiB).
    pub fn push(&mut self, s: Option<&str>) -> Result<()> {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        self.valid.push(s.is_some());
        let s = s.unwrap_or("");
        let end = i32::try_from(self.data.len() + s.len()).map_err(|_| {
            input_err!(
                "a column of the annotation would hold more than 2 GiB of text (Arrow's 32-bit \
                 offsets): annotate fewer lines per call"
            )
        })?;
        self.data.extend_from_slice(s.as_bytes());
        self.offsets.push(end);
        Ok(())
    }

    /// Whether any row is null.
    pub fn has_nulls(&self) -> bool {
        self.valid.iter().any(|v| !v)
    }
}

/// Annotated scenes' rows, column by column, laid out for Arrow (see `refexp.annotate`).
#[derive(Clone, Debug, PartialEq)]
pub struct Columns {
    pub scene_id: StrColumn,
    pub image: StrColumn,
    /// (width, height) per row, and whether the row has one.
    pub image_size: Vec<f32>,
    pub image_size_valid: Vec<bool>,
    pub object: Vec<i32>,
    pub object_id: StrColumn,
    pub label: StrColumn,
    pub boxes: Vec<f32>,
    pub text: StrColumn,
    pub form: StrColumn,
    pub relation_values: StrColumn,
    /// Per row, into `relation_values` (`rows + 1` entries).
    pub relation_offsets: Vec<i32>,
    /// The (first) reference's index, -1 for none.
    pub reference: Vec<i64>,
    pub unique: Vec<bool>,
    /// The soft listener's lead, NaN for none.
    pub margin: Vec<f32>,
}

impl Default for Columns {
    fn default() -> Self {
        Columns {
            scene_id: StrColumn::default(),
            image: StrColumn::default(),
            image_size: Vec::new(),
            image_size_valid: Vec::new(),
            object: Vec::new(),
            object_id: StrColumn::default(),
            label: StrColumn::default(),
            boxes: Vec::new(),
            text: StrColumn::default(),
            form: StrColumn::default(),
            relation_values: StrColumn::default(),
            relation_offsets: vec![0],
            reference: Vec::new(),
            unique: Vec::new(),
            margin: Vec::new(),
        }
    }
}

impl Columns {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.object.len()
    }

    /// Appends a scene's rows.
    pub fn add(&mut self, a: &Annotated) -> Result<()> {
        let too_many = || input_err!("too many rows for one annotation call (over 2^31)");
        for e in &a.expressions {
            self.scene_id.push(Some(&a.id))?;
            self.image.push(a.image.as_deref())?;
            let (w, h) = a.image_size.unwrap_or((f32::NAN, f32::NAN));
            self.image_size.extend([w, h]);
            self.image_size_valid.push(a.image_size.is_some());
            self.object
                .push(i32::try_from(e.target).map_err(|_| too_many())?);
            let oid = a.object_ids.as_ref().map(|ids| ids[e.target].as_str());
            self.object_id.push(oid)?;
            self.label.push(Some(a.scene.label(e.target)))?;
            self.boxes.extend_from_slice(&a.boxes[e.target]);
            self.text.push(Some(&e.text))?;
            self.form.push(Some(e.form.name()))?;
            for r in &e.relations {
                self.relation_values.push(Some(r.key()))?;
            }
            let said = self.relation_values.offsets.len().saturating_sub(1);
            self.relation_offsets
                .push(i32::try_from(said).map_err(|_| too_many())?);
            self.reference
                .push(e.reference.map_or(-1, |r| i64::try_from(r).unwrap_or(-1)));
            self.unique.push(e.unique);
            self.margin.push(e.margin.unwrap_or(f32::NAN));
        }
        Ok(())
    }
}
