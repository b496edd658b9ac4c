//! Scene files: the JSON description of one scene that the CLI reads, and, one per line, the
//! scene streams that `refexp annotate` reads. The one reader of the schema (Python's
//! `refexp.scene_file` calls it):
//!
//! ```text
//! {
//!   "id": "000000397133",          optional: the scene's id (a string or an integer)
//!   "image": "val2017/0397133.jpg", optional: where the picture is
//!   "image_size": [640, 576],      optional: (width, height) when boxes are pixels
//!   "box_format": "xyxy",          optional: "xyxy" (default), "xywh" or "cxcywh"
//!   "objects": [                   at least one
//!     {"label": "cup", "box": [437, 110, 527, 205], "track": 3, "depth": 1.2, "id": 7},
//!     ...
//!   ]
//! }
//! ```
//!
//! `track` (an integer), `depth` (metres) and `id` (the source's annotation id, a string or an
//! integer) are optional, on every object or on none. A scene's text has at most
//! [`crate::io::MAX_SCENE_BYTES`] bytes.
//! Unknown keys are errors (a typo must not pass silently), except keys starting with `_`
//! (comments, provenance, a detector's `_score`).

use serde_json::{Map, Value};

use crate::error::{Error, Result};
use crate::geom::BoxFormat;

/// A scene file, checked against the schema (the boxes are not yet checked against the
/// image: that is [`crate::scene::Scene::new`]'s job).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneDoc {
    pub id: Option<String>,
    pub image: Option<String>,
    pub image_size: Option<(f32, f32)>,
    pub box_format: BoxFormat,
    pub format_name: &'static str,
    pub labels: Vec<String>,
    pub boxes: Vec<[f32; 4]>,
    pub track_ids: Option<Vec<i64>>,
    pub depth: Option<Vec<f32>>,
    /// The source's id of each object (e.g. the COCO annotation id).
    pub object_ids: Option<Vec<String>>,
}

const TOP: [&str; 5] = ["id", "image", "image_size", "box_format", "objects"];
const OBJ: [&str; 5] = ["label", "box", "track", "depth", "id"];

/// Reads and checks a scene file (a regular file of at most [`crate::io::MAX_SCENE_BYTES`]
/// bytes of UTF-8); errors name the file.
pub fn read(path: &std::path::Path) -> Result<SceneDoc> {
    let text = crate::io::read_text(path, crate::io::MAX_SCENE_BYTES)
        .map_err(|e| fail(format!("cannot read scene file: {e}")))?;
    parse(&text).map_err(|e| fail(format!("{}: {e}", path.display())))
}

/// A string or an integer id, as a string.
fn id_of(v: &Value) -> Option<String> {
    match v {
        Value::String(s) => Some(s.clone()),
        Value::Number(n) if n.is_i64() || n.is_u64() => Some(n.to_string()),
        _ => None,
    }
}

fn fail(msg: impl Into<String>) -> Error {
    Error::Scene(msg.into())
}

/// A JSON number that fits a finite f32.
fn number(v: &Value) -> Option<f32> {
    let f = v.as_f64()?;
    let x = f as f32;
    x.is_finite().then_some(x)
}

fn unknown(map: &Map<String, Value>, known: &[&str]) -> Vec<String> {
    let mut extra: Vec<String> = map
        .keys()
        .filter(|k| !known.contains(&k.as_str()) && !k.starts_with('_'))
        .map(|k| format!("{k:?}"))
        .collect();
    extra.sort();
    extra
}

/// Parses and checks the text of one scene.
pub fn parse(text: &str) -> Result<SceneDoc> {
    if text.len() as u64 > crate::io::MAX_SCENE_BYTES {
        return Err(fail(format!(
            "the scene has {} bytes; at most {} are accepted",
            text.len(),
            crate::io::MAX_SCENE_BYTES
        )));
    }
    let doc: Value =
        serde_json::from_str(text).map_err(|e| fail(format!("not valid JSON: {e}")))?;
    let Value::Object(doc) = doc else {
        return Err(fail(
            "the top level must be a JSON object with an 'objects' list",
        ));
    };
    let extra = unknown(&doc, &TOP);
    if !extra.is_empty() {
        return Err(fail(format!(
            "unknown keys [{}]; allowed: {}",
            extra.join(", "),
            TOP.join(", ")
        )));
    }
    let id = match doc.get("id") {
        None | Some(Value::Null) => None,
        Some(v) => Some(id_of(v).ok_or_else(|| fail("'id' must be a string or an integer"))?),
    };
    let image = match doc.get("image") {
        None | Some(Value::Null) => None,
        Some(Value::String(s)) => Some(s.clone()),
        Some(_) => return Err(fail("'image' must be a string (a path or URL)")),
    };
    let objects = match doc.get("objects") {
        Some(Value::Array(a)) if !a.is_empty() => a,
        _ => {
            return Err(fail(
                "'objects' must be a non-empty list of {'label': str, 'box': [4 numbers]}",
            ))
        }
    };
    let image_size = match doc.get("image_size") {
        None | Some(Value::Null) => None,
        Some(Value::Array(a)) if a.len() == 2 => match (number(&a[0]), number(&a[1])) {
            (Some(w), Some(h)) => Some((w, h)),
            _ => return Err(fail("'image_size' must be [width, height]")),
        },
        Some(_) => return Err(fail("'image_size' must be [width, height]")),
    };
    let (box_format, format_name) = match doc.get("box_format") {
        None => (BoxFormat::Xyxy, "xyxy"),
        Some(Value::String(s)) => match s.as_str() {
            "xyxy" => (BoxFormat::Xyxy, "xyxy"),
            "xywh" => (BoxFormat::Xywh, "xywh"),
            "cxcywh" => (BoxFormat::Cxcywh, "cxcywh"),
            other => {
                return Err(fail(format!(
                    "'box_format' must be 'xyxy', 'xywh' or 'cxcywh', got {other:?}"
                )))
            }
        },
        Some(other) => {
            return Err(fail(format!(
                "'box_format' must be 'xyxy', 'xywh' or 'cxcywh', got {other}"
            )))
        }
    };
    let n = objects.len();
    let mut labels = Vec::with_capacity(n);
    let mut boxes = Vec::with_capacity(n);
    let mut tracks = Vec::with_capacity(n);
    let mut depths = Vec::with_capacity(n);
    let mut ids = Vec::with_capacity(n);
    for (i, o) in objects.iter().enumerate() {
        let Value::Object(o) = o else {
            return Err(fail(format!(
                "objects[{i}] must be an object with 'label' and 'box'"
            )));
        };
        let extra = unknown(o, &OBJ);
        if !extra.is_empty() {
            return Err(fail(format!(
                "objects[{i}] has unknown keys [{}]",
                extra.join(", ")
            )));
        }
        match o.get("label") {
            Some(Value::String(s)) if !s.trim().is_empty() => labels.push(s.clone()),
            _ => {
                return Err(fail(format!(
                    "objects[{i}].label must be a non-empty string"
                )))
            }
        }
        let b = match o.get("box") {
            Some(Value::Array(a)) if a.len() == 4 => {
                let v: Option<Vec<f32>> = a.iter().map(number).collect();
                v.map(|v| [v[0], v[1], v[2], v[3]])
            }
            _ => None,
        };
        boxes.push(b.ok_or_else(|| fail(format!("objects[{i}].box must be a list of 4 numbers")))?);
        tracks.push(match o.get("track") {
            None | Some(Value::Null) => None,
            Some(v) => {
                Some(v.as_i64().ok_or_else(|| {
                    fail(format!("objects[{i}].track must be an integer track id"))
                })?)
            }
        });
        ids.push(match o.get("id") {
            None | Some(Value::Null) => None,
            Some(v) => {
                Some(id_of(v).ok_or_else(|| {
                    fail(format!("objects[{i}].id must be a string or an integer"))
                })?)
            }
        });
        depths.push(match o.get("depth") {
            None | Some(Value::Null) => None,
            Some(v) => Some(
                number(v)
                    .ok_or_else(|| fail(format!("objects[{i}].depth must be a number (metres)")))?,
            ),
        });
    }
    Ok(SceneDoc {
        id,
        image,
        image_size,
        box_format,
        format_name,
        labels,
        boxes,
        track_ids: all_or_none(tracks, "track")?,
        depth: all_or_none(depths, "depth")?,
        object_ids: all_or_none(ids, "id")?,
    })
}

fn all_or_none<T>(values: Vec<Option<T>>, key: &str) -> Result<Option<Vec<T>>> {
    let given = values.iter().filter(|v| v.is_some()).count();
    if given == 0 {
        return Ok(None);
    }
    if given < values.len() {
        return Err(fail(format!(
            "'{key}' must be given on every object or on none"
        )));
    }
    Ok(values.into_iter().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        match parse(text) {
            Err(Error::Scene(m)) => m,
            other => panic!("expected an error, got {other:?}"),
        }
    }

    #[test]
    fn a_scene_parses() {
        let s = parse(
            r#"{"id": 7, "image_size": [640, 480], "box_format": "xywh",
                "objects": [{"label": "cup", "box": [1, 2, 3, 4], "track": 5, "_score": 0.9}]}"#,
        )
        .unwrap();
        assert_eq!(s.id.as_deref(), Some("7"));
        assert_eq!(s.image_size, Some((640.0, 480.0)));
        assert_eq!(s.box_format, BoxFormat::Xywh);
        assert_eq!(s.boxes, vec![[1.0, 2.0, 3.0, 4.0]]);
        assert_eq!(s.track_ids, Some(vec![5]));
        assert_eq!(s.depth, None);
        assert_eq!(s.object_ids, None);
        let ids = parse(
            r#"{"objects": [{"label": "a", "box": [0,0,1,1], "id": 11},
                                        {"label": "b", "box": [0,0,1,1], "id": "x"}]}"#,
        )
        .unwrap();
        assert_eq!(
            ids.object_ids,
            Some(vec!["11".to_string(), "x".to_string()])
        );
    }

    #[test]
    fn schema_errors_name_the_problem() {
        assert!(err("[]").contains("top level"));
        assert!(err("{").contains("not valid JSON"));
        assert!(err(r#"{"objects": []}"#).contains("non-empty"));
        assert!(
            err(r#"{"objects": [{"label": "a", "box": [0,0,1,1]}], "imagesize": 1}"#)
                .contains("unknown keys")
        );
        assert!(err(r#"{"objects": [{"label": "a", "box": [0,0,1e39,1]}]}"#).contains("box"));
        assert!(
            err(r#"{"objects": [{"label": "a", "box": [0,0,1,1], "track": 1.5}]}"#)
                .contains("track")
        );
        assert!(err(
            r#"{"objects": [{"label": "a", "box": [0,0,1,1], "depth": 1},
                            {"label": "b", "box": [0,0,1,1]}]}"#
        )
        .contains("every object or on none"));
        assert!(
            err(r#"{"id": [1], "objects": [{"label": "a", "box": [0,0,1,1]}]}"#).contains("'id'")
        );
    }
}
