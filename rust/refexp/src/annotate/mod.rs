//! Annotating a dataset: lines of scene JSON in, one row per described object out.
//!
//! Each line is a scene file ([`crate::io::scene_file`]) with an `id`. The targets are every
//! object whose class appears more than once in its scene ([`Targets::Ambiguous`]) or every
//! object ([`Targets::All`]). Lines are parsed and described in parallel on refexp's pool
//! (when parallelism is on); a bad line gives its error and the others go on. The rows
//! become Arrow-ready columns in [`columns`].

pub mod columns;

use rayon::prelude::*;

use crate::error::{input_err, Result};
use crate::expression::Expression;
use crate::io::scene_file;
use crate::nets::model::Model;
use crate::options::Options;
use crate::parallel;
use crate::scene::Scene;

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
    let expressions = crate::describe_all(model, &scene, opts)?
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
    opts: &Options,
    targets: Targets,
) -> Vec<Result<Annotated>> {
    let one = |l: &S| annotate_line(model, l.as_ref(), opts, targets);
    if parallel::enabled() && lines.len() > 1 {
        parallel::install(|| lines.par_iter().map(one).collect())
    } else {
        lines.iter().map(one).collect()
    }
}
