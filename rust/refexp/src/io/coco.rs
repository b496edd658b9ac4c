//! COCO instances files as scenes: the one COCO reader, for `refexp scenes --from coco` and
//! for `refexp.detect.from_coco`.
//!
//! One rule: a scene is an image with its annotations, crowd annotations (`iscrowd` = 1:
//! a region of many objects, not one object) left out; an image with no annotation left is
//! no scene. Every annotation's `category_id` must be listed in `categories` (an unknown one
//! is an error that names it, not a number said as a label). Per object the scene keeps the
//! annotation's `id` (to join rows back to the source) and, in a results file, its `score`.
//!
//! The file is one JSON document whose annotations are not grouped by image, so what the
//! format forces is kept: per annotation its image, class, box, id and score (about 64
//! bytes), per image its id, file name and size. The document itself is never held: it is
//! deserialised from a buffered reader straight into those records (segmentation polygons
//! and other fields are skipped as they stream past).

use std::collections::HashMap;
use std::io::{BufReader, Read};
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

#[derive(Deserialize, Clone, PartialEq, Eq, Hash, Debug)]
#[serde(untagged)]
enum Id {
    Int(i64),
    Str(String),
}

impl Id {
    fn key(&self) -> String {
        match self {
            Id::Int(i) => i.to_string(),
            Id::Str(s) => s.clone(),
        }
    }
}

#[derive(Deserialize)]
struct Image {
    id: Id,
    #[serde(default)]
    file_name: Option<String>,
    width: f64,
    height: f64,
}

#[derive(Deserialize)]
struct Annotation {
    #[serde(default)]
    id: Option<Id>,
    image_id: Id,
    category_id: i64,
    bbox: [f64; 4],
    #[serde(default)]
    iscrowd: u8,
    #[serde(default)]
    score: Option<f64>,
}

#[derive(Deserialize)]
struct Category {
    id: i64,
    name: String,
}

#[derive(Deserialize)]
struct CocoFile {
    images: Vec<Image>,
    annotations: Vec<Annotation>,
    categories: Vec<Category>,
}

/// One kept annotation.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    /// Index into [`Coco::names`].
    pub class: usize,
    /// `[x, y, w, h]` in pixels, as COCO gives it.
    pub bbox: [f64; 4],
    /// The annotation's id, when it has one.
    pub id: Option<String>,
    /// The annotation's score (a results file), when it has one.
    pub score: Option<f64>,
}

/// A COCO file, read: images in file order, each with its non-crowd annotations.
pub struct Coco {
    images: Vec<Image>,
    /// Annotations grouped by image: image `k`'s are `objects[starts[k]..starts[k + 1]]`.
    objects: Vec<Object>,
    starts: Vec<usize>,
    names: Vec<String>,
}

#[derive(Serialize)]
struct Line<'a> {
    id: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    image: Option<&'a str>,
    image_size: [f64; 2],
    box_format: &'static str,
    objects: Vec<LineObject<'a>>,
}

#[derive(Serialize)]
struct LineObject<'a> {
    label: &'a str,
    #[serde(rename = "box")]
    bbox: [f64; 4],
    #[serde(skip_serializing_if = "Option::is_none")]
    id: Option<&'a str>,
}

impl Coco {
    /// Reads a COCO instances file (a regular file).
    pub fn read(path: &Path) -> Result<Coco> {
        let f = crate::io::open_regular(path, None)?;
        Self::from_reader(
            BufReader::with_capacity(1 << 20, f),
            &path.display().to_string(),
        )
    }

    /// Parses the text of a COCO instances document.
    pub fn parse(text: &str) -> Result<Coco> {
        Self::from_reader(text.as_bytes(), "the COCO document")
    }

    fn from_reader(reader: impl Read, what: &str) -> Result<Coco> {
        let doc: CocoFile = serde_json::from_reader(reader).map_err(|e| {
            Error::Input(format!(
                "{what} is not a COCO instances file (images, annotations, categories): {e}"
            ))
        })?;
        let names: Vec<String> = doc.categories.iter().map(|c| c.name.clone()).collect();
        let class_of: HashMap<i64, usize> = doc
            .categories
            .iter()
            .enumerate()
            .map(|(k, c)| (c.id, k))
            .collect();
        let index: HashMap<String, usize> = doc
            .images
            .iter()
            .enumerate()
            .map(|(k, im)| (im.id.key(), k))
            .collect();
        let mut per: Vec<Vec<Object>> = vec![Vec::new(); doc.images.len()];
        for (k, a) in doc.annotations.into_iter().enumerate() {
            if a.iscrowd != 0 {
                continue;
            }
            let Some(&class) = class_of.get(&a.category_id) else {
                let which = a.id.as_ref().map_or(format!("annotations[{k}]"), |i| {
                    format!("annotation {}", i.key())
                });
                return Err(Error::Input(format!(
                    "{what}: {which} (image {}) has category_id {}, which 'categories' does not list",
                    a.image_id.key(),
                    a.category_id
                )));
            };
            if let Some(&im) = index.get(&a.image_id.key()) {
                per[im].push(Object {
                    class,
                    bbox: a.bbox,
                    id: a.id.map(|i| i.key()),
                    score: a.score,
                });
            }
        }
        let mut starts = Vec::with_capacity(per.len() + 1);
        let mut objects = Vec::new();
        starts.push(0);
        for p in per {
            objects.extend(p);
            starts.push(objects.len());
        }
        Ok(Coco {
            images: doc.images,
            objects,
            starts,
            names,
        })
    }

    /// Number of images (with or without annotations).
    pub fn len(&self) -> usize {
        self.images.len()
    }

    /// True when the file has no images.
    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }

    /// The category names, by the index [`Object::class`] holds.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Image `k`'s id.
    pub fn image_id(&self, k: usize) -> Option<String> {
        self.images.get(k).map(|im| im.id.key())
    }

    /// The index of the image with id `id`.
    pub fn find(&self, id: &str) -> Option<usize> {
        self.images.iter().position(|im| im.id.key() == id)
    }

    /// Image `k`'s size (width, height) and file name.
    pub fn image(&self, k: usize) -> Option<((f64, f64), Option<&str>)> {
        self.images
            .get(k)
            .map(|im| ((im.width, im.height), im.file_name.as_deref()))
    }

    /// Image `k`'s kept annotations.
    pub fn objects(&self, k: usize) -> &[Object] {
        match (self.starts.get(k), self.starts.get(k + 1)) {
            (Some(&a), Some(&b)) => &self.objects[a..b],
            _ => &[],
        }
    }

    /// Image `k` as one scene-file line; None when it has no (non-crowd) annotation.
    pub fn line(&self, k: usize) -> Option<String> {
        let im = self.images.get(k)?;
        let own = self.objects(k);
        if own.is_empty() {
            return None;
        }
        let line = Line {
            id: im.id.key(),
            image: im.file_name.as_deref(),
            image_size: [im.width, im.height],
            box_format: "xywh",
            objects: own
                .iter()
                .map(|o| LineObject {
                    label: &self.names[o.class],
                    bbox: o.bbox,
                    id: o.id.as_deref(),
                })
                .collect(),
        };
        serde_json::to_string(&line).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = r#"{
        "images": [{"id": 1, "file_name": "a.jpg", "width": 100, "height": 50},
                   {"id": 2, "width": 10, "height": 10}],
        "annotations": [
            {"id": 11, "image_id": 1, "category_id": 3, "bbox": [1, 2, 3, 4]},
            {"id": 12, "image_id": 1, "category_id": 3, "bbox": [5, 6, 7, 8], "iscrowd": 1},
            {"id": 13, "image_id": 1, "category_id": 4, "bbox": [9, 9, 1, 1], "score": 0.5}],
        "categories": [{"id": 3, "name": "cup"}, {"id": 4, "name": "book"}]
    }"#;

    #[test]
    fn crowds_are_left_out_and_ids_kept() {
        let c = Coco::parse(DOC).unwrap();
        assert_eq!(c.len(), 2);
        let own = c.objects(0);
        assert_eq!(own.len(), 2);
        assert_eq!(own[0].id.as_deref(), Some("11"));
        assert_eq!(own[1].score, Some(0.5));
        assert_eq!(c.line(1), None);
        let line = c.line(0).unwrap();
        assert!(
            line.contains(r#""id":"11""#) && !line.contains("\"12\""),
            "{line}"
        );
        assert_eq!(c.find("2"), Some(1));
    }

    #[test]
    fn an_unknown_category_is_an_error_that_names_it() {
        let bad = DOC.replace(r#""category_id": 4"#, r#""category_id": 99"#);
        match Coco::parse(&bad) {
            Err(Error::Input(m)) => {
                assert!(m.contains("annotation 13") && m.contains("99"), "{m}")
            }
            other => panic!("{:?}", other.map(|c| c.len())),
        }
    }
}
