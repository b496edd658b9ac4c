//! COCO instances files as scenes: one scene per image with its (non-crowd) annotations.
//!
//! The file is one JSON document whose annotations are not grouped by image, so what the
//! format forces is kept: per annotation its image, class and box (about 48 bytes), per image
//! its id, file name and size. The document itself is never held: it is deserialised from
//! a buffered reader straight into those records (segmentation polygons and other fields are
//! skipped as they stream past).

use std::collections::HashMap;
use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

#[derive(Deserialize)]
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
    image_id: Id,
    category_id: i64,
    bbox: [f64; 4],
    #[serde(default)]
    iscrowd: u8,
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

/// A COCO file, read: images in file order, each with its annotations.
pub struct Coco {
    images: Vec<Image>,
    /// (category, box) per annotation, grouped by image: image `k`'s are
    /// `boxes[starts[k]..starts[k + 1]]`.
    boxes: Vec<(i64, [f64; 4])>,
    starts: Vec<usize>,
    names: HashMap<i64, String>,
}

#[derive(Serialize)]
struct Line<'a> {
    id: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    image: Option<&'a str>,
    image_size: [f64; 2],
    box_format: &'static str,
    objects: Vec<Object<'a>>,
}

#[derive(Serialize)]
struct Object<'a> {
    label: &'a str,
    #[serde(rename = "box")]
    bbox: [f64; 4],
}

impl Coco {
    /// Reads a COCO instances file.
    pub fn read(path: &Path) -> Result<Coco> {
        let f = File::open(path)
            .map_err(|e| Error::Input(format!("cannot open {}: {e}", path.display())))?;
        let doc: CocoFile =
            serde_json::from_reader(BufReader::with_capacity(1 << 20, f)).map_err(|e| {
                Error::Input(format!(
                    "{} is not a COCO instances file (images, annotations, categories): {e}",
                    path.display()
                ))
            })?;
        let index: HashMap<String, usize> = doc
            .images
            .iter()
            .enumerate()
            .map(|(k, im)| (im.id.key(), k))
            .collect();
        let mut per: Vec<Vec<(i64, [f64; 4])>> = vec![Vec::new(); doc.images.len()];
        for a in doc.annotations {
            if a.iscrowd != 0 {
                continue;
            }
            if let Some(&k) = index.get(&a.image_id.key()) {
                per[k].push((a.category_id, a.bbox));
            }
        }
        let mut starts = Vec::with_capacity(per.len() + 1);
        let mut boxes = Vec::new();
        starts.push(0);
        for p in per {
            boxes.extend(p);
            starts.push(boxes.len());
        }
        Ok(Coco {
            images: doc.images,
            boxes,
            starts,
            names: doc.categories.into_iter().map(|c| (c.id, c.name)).collect(),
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

    /// Image `k` as one scene-file line; None when it has no (non-crowd) annotation.
    pub fn line(&self, k: usize) -> Option<String> {
        let im = self.images.get(k)?;
        let own = &self.boxes[self.starts[k]..self.starts[k + 1]];
        if own.is_empty() {
            return None;
        }
        let unknown: Vec<String> = own.iter().map(|(c, _)| c.to_string()).collect();
        let line = Line {
            id: im.id.key(),
            image: im.file_name.as_deref(),
            image_size: [im.width, im.height],
            box_format: "xywh",
            objects: own
                .iter()
                .zip(&unknown)
                .map(|((c, b), fallback)| Object {
                    label: self.names.get(c).map_or(fallback.as_str(), String::as_str),
                    bbox: *b,
                })
                .collect(),
        };
        serde_json::to_string(&line).ok()
    }
}
