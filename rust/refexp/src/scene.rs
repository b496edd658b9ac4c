//! A validated scene: boxes in the networks' encoding ([`crate::geom`]) plus class ids, class
//! keys and each object's own spelling ([`crate::grammar::label`]), and optional depth.

use nalgebra::Point2;
use rustc_hash::FxHashMap;
use std::sync::Arc;

use crate::error::{input_err, Result};
use crate::geom::{encode_boxes, BoxFormat, BoxXywh};
use crate::grammar::label::Label;
use crate::relation::{Relation, COUNT};

/// The largest scene accepted. `describe_all` is quadratic in N; beyond this a call is refused.
pub const MAX_OBJECTS: usize = 10_000;

/// Distinct labels up to which they are interned by a linear scan (faster than hashing).
const LINEAR_CLASSES: usize = 32;

/// Distinct strings in order of first appearance, looked up by a linear scan while they are
/// few and by hashing beyond [`LINEAR_CLASSES`]. The strings are shared with the labels they
/// came from.
#[derive(Clone, Debug, Default, PartialEq)]
struct Interner {
    items: Vec<Arc<str>>,
    map: FxHashMap<Arc<str>, u32>,
}

impl Interner {
    fn with_capacity(n: usize) -> Interner {
        Interner {
            items: Vec::with_capacity(n),
            map: FxHashMap::default(),
        }
    }

    fn find(&self, s: &str) -> Option<u32> {
        if self.items.len() < LINEAR_CLASSES {
            self.items.iter().position(|v| **v == *s).map(|k| k as u32)
        } else {
            self.map.get(s).copied()
        }
    }

    fn push(&mut self, s: &Arc<str>) -> u32 {
        let k = self.items.len() as u32;
        if self.items.len() + 1 >= LINEAR_CLASSES {
            if self.map.is_empty() {
                self.map.extend(self.items.iter().cloned().zip(0u32..));
            }
            self.map.insert(Arc::clone(s), k);
        }
        self.items.push(Arc::clone(s));
        k
    }
}

/// Validated boxes, class ids and class names. Classes are identified by their label's key
/// ([`crate::grammar::label::key`]): `"sports_ball"`, `"Sports Ball"` and `"sports ball"` are one
/// class. Each object keeps its own spelling for the words said about it.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    boxes: Vec<BoxXywh>,
    classes: Vec<u32>,
    /// The class keys, by class id.
    keys: Interner,
    /// The first spelling (display form) seen of each class, by class id.
    names: Vec<Arc<str>>,
    /// Distinct spellings (display forms), each object's spelling, and each spelling's class.
    spellings: Interner,
    spelling: Vec<u32>,
    spelling_class: Vec<u32>,
    /// Measured depth per object (metres from the camera), when given.
    depth: Option<Vec<f32>>,
    /// Each class's objects.
    by_class: ByClass,
}

/// The objects of each class: `objects` grouped by class id, in increasing order within
/// each; class c's are `objects[ends[c - 1]..ends[c]]` (from 0 for the first class).
#[derive(Clone, Debug, PartialEq)]
struct ByClass {
    objects: Vec<usize>,
    ends: Vec<usize>,
}

impl ByClass {
    fn of(classes: &[u32], count: usize) -> ByClass {
        let mut ends = vec![0usize; count];
        for &c in classes {
            ends[c as usize] += 1;
        }
        let mut total = 0;
        for e in &mut ends {
            total += *e;
            *e = total;
        }
        // Filled from the last object back: each class's objects end up in increasing
        // order, and each class's entry of `ends` at its start; moved back to its end
        // below.
        let mut objects = vec![0usize; classes.len()];
        for (o, &c) in classes.iter().enumerate().rev() {
            let e = &mut ends[c as usize];
            *e -= 1;
            objects[*e] = o;
        }
        // Now ends[c] is class c's start, so its end is the next class's start.
        ends.rotate_left(1);
        if let Some(last) = ends.last_mut() {
            *last = classes.len();
        }
        ByClass { objects, ends }
    }

    fn class(&self, c: u32) -> &[usize] {
        let c = c as usize;
        let Some(&end) = self.ends.get(c) else {
            return &[];
        };
        let start = if c == 0 { 0 } else { self.ends[c - 1] };
        &self.objects[start..end]
    }
}

/// Refuses a scene of `n` boxes and `labels` labels: empty, too large, or the two counts
/// apart.
fn check_counts(n: usize, labels: usize) -> Result<()> {
    if n == 0 {
        return Err(input_err!(
            "the scene is empty: boxes must have shape (N, 4) with N >= 1"
        ));
    }
    if n > MAX_OBJECTS {
        return Err(input_err!(
            "the scene has {n} objects; at most {MAX_OBJECTS} are supported"
        ));
    }
    if labels != n {
        return Err(input_err!(
            "got {n} boxes but {labels} labels: boxes and labels must have the same length"
        ));
    }
    Ok(())
}

impl Scene {
    /// Builds a scene from raw boxes in `format`. Without `image_size` the boxes must already be
    /// normalised; with `image_size = (width, height)` they are pixels and get divided.
    pub fn new<S: AsRef<str>>(
        raw: &[[f32; 4]],
        format: BoxFormat,
        image_size: Option<(f32, f32)>,
        labels: &[S],
    ) -> Result<Scene> {
        check_counts(raw.len(), labels.len())?;
        // A text given again (the usual case: a few classes, many objects) is made into a
        // label once. A small scan; past LINEAR_CLASSES distinct texts, each is made anew.
        let mut made: Vec<Label> = Vec::new();
        let mut of = Vec::with_capacity(labels.len());
        for l in labels {
            let text = l.as_ref();
            let seen = made
                .iter()
                .take(LINEAR_CLASSES)
                .position(|m| m.given() == text);
            of.push(seen.unwrap_or_else(|| {
                made.push(Label::new(text));
                made.len() - 1
            }));
        }
        Scene::from_labels(raw, format, image_size, &made, &of)
    }

    /// [`Scene::new`] from labels made before ([`Label::new`]): object i's label is
    /// `labels[of[i]]`. No text is put in display form or keyed again, and each label is
    /// looked at once however many objects it names (a detector's few classes).
    pub fn from_labels(
        raw: &[[f32; 4]],
        format: BoxFormat,
        image_size: Option<(f32, f32)>,
        labels: &[Label],
        of: &[usize],
    ) -> Result<Scene> {
        let n = raw.len();
        check_counts(n, of.len())?;
        let boxes = encode_boxes(raw, format, image_size, "box")?;
        // Room for the classes of most scenes (no list grown while they are read).
        let few = n.min(2 * LINEAR_CLASSES);
        let mut keys = Interner::with_capacity(few);
        let mut names: Vec<Arc<str>> = Vec::with_capacity(few);
        let mut spellings = Interner::with_capacity(few);
        let mut spelling_class: Vec<u32> = Vec::with_capacity(few);
        let mut spelling = Vec::with_capacity(n);
        let mut classes = Vec::with_capacity(n);
        // Each label's spelling, once the first object it names is reached.
        let mut spelling_of: Vec<Option<u32>> = vec![None; labels.len()];
        for (i, &k) in of.iter().enumerate() {
            let Some(slot) = spelling_of.get_mut(k) else {
                return Err(input_err!(
                    "object {i} names label {k}, but there are {} labels",
                    labels.len()
                ));
            };
            let s = match *slot {
                Some(s) => s,
                None => {
                    let l = &labels[k];
                    if l.shown().is_empty() {
                        return Err(input_err!("label {i} ({:?}) is empty", l.given()));
                    }
                    let s = match spellings.find(l.shown()) {
                        Some(s) => s,
                        None => {
                            let class = match keys.find(l.key()) {
                                Some(c) => c,
                                None => {
                                    names.push(Arc::clone(l.shown()));
                                    keys.push(l.key())
                                }
                            };
                            spelling_class.push(class);
                            spellings.push(l.shown())
                        }
                    };
                    *slot = Some(s);
                    s
                }
            };
            spelling.push(s);
            classes.push(spelling_class[s as usize]);
        }
        Ok(Scene {
            by_class: ByClass::of(&classes, names.len()),
            boxes,
            classes,
            keys,
            names,
            spellings,
            spelling,
            spelling_class,
            depth: None,
        })
    }

    /// The scene with a measured depth per object (metres from the camera, e.g. the median
    /// depth inside each box from an RGB-D camera): then in front of / behind come from
    /// depth ([`Relation::depth_rule_holds`]). Each must be finite and positive (0 is what
    /// many RGB-D drivers report for "no reading", so it is refused rather than read as
    /// touching the lens).
    pub fn with_depth(mut self, depth: &[f32]) -> Result<Scene> {
        if depth.len() != self.len() {
            return Err(input_err!(
                "got {} boxes but {} depths: depth must have one value per object",
                self.len(),
                depth.len()
            ));
        }
        if let Some((i, d)) = depth
            .iter()
            .enumerate()
            .find(|(_, d)| !(d.is_finite() && **d > 0.0))
        {
            return Err(input_err!(
                "depth {i} = {d} is not a positive finite distance in metres (NaN, infinite, zero or negative)"
            ));
        }
        self.depth = Some(depth.to_vec());
        Ok(self)
    }

    /// The measured depths, when the scene has them.
    pub fn depth(&self) -> Option<&[f32]> {
        self.depth.as_deref()
    }

    /// Whether "object `o` `r` object `v`" holds by rule: the paper's geometric rule, except
    /// in front of / behind when the scene has depth.
    pub fn rule_holds(&self, r: Relation, o: usize, v: usize) -> bool {
        let b = &self.boxes;
        self.depth
            .as_ref()
            .and_then(|d| r.depth_rule_holds(&b[o], &b[v], d[o], d[v]))
            .unwrap_or_else(|| r.rule_holds(&b[o], &b[v]))
    }

    /// Replaces the networks' in front of / behind presence for the pair `(o, v)` by the
    /// depth rule (1 or 0) when the scene has depth; otherwise leaves `p` as it is.
    pub fn apply_depth(&self, o: usize, v: usize, p: &mut [f32; COUNT]) {
        if self.depth.is_some() {
            for r in [Relation::InFrontOf, Relation::Behind] {
                p[r.index()] = f32::from(u8::from(self.rule_holds(r, o, v)));
            }
        }
    }

    /// Number of objects.
    pub fn len(&self) -> usize {
        self.boxes.len()
    }

    /// Always false: a scene has at least one object.
    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty()
    }

    /// Encoded boxes.
    pub fn boxes(&self) -> &[BoxXywh] {
        &self.boxes
    }

    /// Class id per object (an index into [`Scene::names`]).
    pub fn classes(&self) -> &[u32] {
        &self.classes
    }

    /// Class id of object `i`.
    pub fn class(&self, i: usize) -> u32 {
        self.classes[i]
    }

    /// Object `i`'s label as said: its own spelling, in display form.
    pub fn label(&self, i: usize) -> &str {
        self.shared_label(i)
    }

    /// [`Scene::label`], shared: the string every object of this spelling holds.
    pub fn shared_label(&self, i: usize) -> &Arc<str> {
        &self.spellings.items[self.spelling[i] as usize]
    }

    /// Distinct class names (each class's first spelling), in order of first appearance;
    /// class id `c` is `names()[c]`.
    pub fn names(&self) -> &[Arc<str>] {
        &self.names
    }

    /// The objects of class `c`, in increasing order (none for a class the scene does not
    /// have).
    pub fn members(&self, c: u32) -> &[usize] {
        self.by_class.class(c)
    }

    /// The key ([`crate::grammar::label::key`]) of class `c`.
    pub fn class_key(&self, c: u32) -> &str {
        &self.keys.items[c as usize]
    }

    /// The class whose key is `key`, if the scene has it.
    pub fn class_of_key(&self, key: &str) -> Option<u32> {
        self.keys.find(key)
    }

    /// Checks that `t` names an object of this scene.
    pub fn check_target(&self, t: usize) -> Result<()> {
        // A scene is never empty (`Scene::new` refuses that), so `len() - 1` is valid.
        if t < self.len() {
            Ok(())
        } else {
            Err(input_err!(
                "target index {t} is out of range for a scene of {} objects (valid: 0..{})",
                self.len(),
                self.len() - 1
            ))
        }
    }

    /// Centre of object `i`'s box.
    pub fn centre(&self, i: usize) -> Point2<f32> {
        let b = &self.boxes[i];
        Point2::new(b[0] + 0.5 * b[2], b[1] + 0.5 * b[3])
    }

    /// Normalised area `w * h` of object `i`.
    pub fn area(&self, i: usize) -> f32 {
        self.boxes[i][2] * self.boxes[i][3]
    }
}

impl crate::grammar::render::Labels for Scene {
    fn label(&self, i: usize) -> &str {
        Scene::label(self, i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;
    use crate::grammar::label;

    fn err(r: Result<Scene>) -> String {
        match r {
            Err(Error::Input(m)) => m,
            other => panic!("expected an input error, got {other:?}"),
        }
    }

    #[test]
    fn labels_made_before_name_their_objects_by_index() {
        let b = [[0.1, 0.1, 0.2, 0.2]; 4];
        let made = [Label::new("Cup"), Label::new("book"), Label::new("cup")];
        let build = |labels: &[Label], of: &[usize]| {
            Scene::from_labels(&b, BoxFormat::Xywh, None, labels, of)
        };
        let s = build(&made, &[1, 0, 1, 2]).unwrap();
        // One class for both spellings of cup, each object keeping its own; classes in the
        // order their first object comes.
        assert_eq!(s.classes(), &[0, 1, 0, 1]);
        assert_eq!((s.label(1), s.label(3)), ("Cup", "cup"));
        assert_eq!(
            s,
            Scene::new(&b, BoxFormat::Xywh, None, &["book", "Cup", "book", "cup"]).unwrap()
        );
        let e = err(build(&made, &[0, 1, 3, 0]));
        assert!(e.contains("object 2 names label 3"), "{e}");
        let e = err(build(&made, &[0, 1]));
        assert!(e.contains("got 4 boxes but 2 labels"), "{e}");
        let e = err(build(&[Label::new("cup"), Label::new("")], &[0, 0, 1, 1]));
        assert!(e.contains("label 2"), "{e}");
    }

    #[test]
    fn formats_encode_to_the_same_box() {
        let size = Some((200.0, 100.0));
        let xyxy =
            Scene::new(&[[20.0, 10.0, 60.0, 50.0]], BoxFormat::Xyxy, size, &["cup"]).unwrap();
        let xywh =
            Scene::new(&[[20.0, 10.0, 40.0, 40.0]], BoxFormat::Xywh, size, &["cup"]).unwrap();
        let cxcy = Scene::new(
            &[[40.0, 30.0, 40.0, 40.0]],
            BoxFormat::Cxcywh,
            size,
            &["cup"],
        )
        .unwrap();
        assert_eq!(xyxy.boxes(), &[[0.1, 0.1, 0.2, 0.4]]);
        assert_eq!(xyxy.boxes(), xywh.boxes());
        assert_eq!(xyxy.boxes(), cxcy.boxes());
    }

    #[test]
    fn labels_are_interned_by_key_and_keep_their_spelling() {
        let s = Scene::new(
            &[[0.0, 0.0, 0.1, 0.1]; 5],
            BoxFormat::Xywh,
            None,
            &["sports_ball", "cup", " sports  ball ", "Cup", "STRASSE"],
        )
        .unwrap();
        assert_eq!(s.classes(), &[0, 1, 0, 1, 2]);
        assert_eq!(s.label(2), "sports ball");
        assert_eq!(s.label(3), "Cup");
        assert_eq!(s.label(1), "cup");
        let names: Vec<&str> = s.names().iter().map(|n| &**n).collect();
        assert_eq!(names, ["sports ball", "cup", "STRASSE"]);
        assert_eq!(s.class_of_key(&label::key("straße")), Some(2));
        assert_eq!(s.class_key(1), "cup");
    }

    #[test]
    fn bad_inputs_name_the_problem() {
        let ok = [0.1, 0.1, 0.2, 0.2];
        assert!(err(Scene::new::<&str>(&[], BoxFormat::Xywh, None, &[])).contains("empty"));
        assert!(err(Scene::new(&[ok], BoxFormat::Xywh, None, &["a", "b"])).contains("same length"));
        assert!(err(Scene::new(
            &[[f32::NAN, 0.1, 0.1, 0.1]],
            BoxFormat::Xywh,
            None,
            &["a"]
        ))
        .contains("NaN"));
        assert!(err(Scene::new(
            &[[0.5, 0.5, 0.1, 0.1]],
            BoxFormat::Xyxy,
            None,
            &["a"]
        ))
        .contains("negative width"));
        assert!(err(Scene::new(
            &[[10.0, 10.0, 5.0, 5.0]],
            BoxFormat::Xywh,
            None,
            &["a"]
        ))
        .contains("image_size"));
        assert!(err(Scene::new(
            &[ok],
            BoxFormat::Xywh,
            Some((0.0, 10.0)),
            &["a"]
        ))
        .contains("image_size"));
        assert!(err(Scene::new(&[ok], BoxFormat::Xywh, None, &["__"])).contains("empty"));
        let s = Scene::new(&[ok], BoxFormat::Xywh, None, &["a"]).unwrap();
        assert!(s.check_target(0).is_ok());
        assert!(matches!(s.check_target(1), Err(Error::Input(m)) if m.contains("out of range")));
        assert!("xxyy".parse::<BoxFormat>().is_err());
    }

    #[test]
    fn small_overshoot_is_tolerated() {
        let s = Scene::new(
            &[[-2.0, -2.0, 514.0, 514.0]],
            BoxFormat::Xyxy,
            Some((512.0, 512.0)),
            &["a"],
        );
        assert!(s.is_ok());
        let too_far = Scene::new(
            &[[-40.0, 0.0, 10.0, 10.0]],
            BoxFormat::Xyxy,
            Some((512.0, 512.0)),
            &["a"],
        );
        assert!(err(too_far).contains("outside the image"));
    }

    #[test]
    fn too_many_objects_are_refused() {
        let boxes = vec![[0.1, 0.1, 0.1, 0.1]; MAX_OBJECTS + 1];
        let labels = vec!["a"; MAX_OBJECTS + 1];
        assert!(err(Scene::new(&boxes, BoxFormat::Xywh, None, &labels)).contains("at most"));
    }

    #[test]
    fn labels_intern_the_same_beyond_the_linear_scan() {
        let labels: Vec<String> = (0..200)
            .map(|i| {
                let k = (i * 7) % 50;
                match i % 3 {
                    0 => format!("class_{k}"),
                    1 => format!(" class  {k}"),
                    _ => format!("Class {k}"),
                }
            })
            .collect();
        let boxes = vec![[0.1, 0.1, 0.1, 0.1]; 200];
        let s = Scene::new(&boxes, BoxFormat::Xywh, None, &labels).unwrap();
        assert_eq!(s.names().len(), 50);
        for (i, a) in labels.iter().enumerate() {
            assert_eq!(s.label(i), label::display_label(a));
            for (j, b) in labels.iter().enumerate() {
                assert_eq!(s.class(i) == s.class(j), label::key(a) == label::key(b));
            }
        }
    }

    #[test]
    fn each_class_lists_its_objects_in_order() {
        let b = [0.1, 0.1, 0.1, 0.1];
        let labels = ["cup", "book", "cup", "plate", "book", "cup", "Book"];
        let s = Scene::new(&[b; 7], BoxFormat::Xywh, None, &labels).unwrap();
        assert_eq!(s.members(1), &[1, 4, 6]);
        for c in 0..s.names().len() as u32 {
            let want: Vec<usize> = (0..s.len()).filter(|&o| s.class(o) == c).collect();
            assert_eq!(s.members(c), want.as_slice(), "class {c}");
        }
        assert!(s.members(7).is_empty());
    }
}
