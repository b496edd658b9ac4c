//! RPN and RIN loaded from a safetensors file.
//!
//! # The weights format, version 1
//! A safetensors file whose metadata (`__metadata__`) holds
//!
//! | key | value |
//! |---|---|
//! | `format` | `refexp-weights` |
//! | `format_version` | `1` |
//! | `relations` | `right_of,left_of,on_top_of,at_bottom_of,in_front_of,behind` (RPN output and RIN one-hot order) |
//! | `input_encoding` | `xywh-normalised-topleft` (each box `(x, y, w, h)`, top-left corner, divided by the image size) |
//! | `rpn.activations` | one per layer, comma-separated, e.g. `relu,relu,softmax` (last: the `rpn_output`) |
//! | `rpn_output` | `softmax` (one relation per pair, the paper; the default when absent) or `sigmoid` (multi-label: each relation judged on its own) |
//! | `mirror` | optional: `equivariant` declares that mirroring a pair (x -> 1 - x - w) swaps the left/right outputs of RPN and the left/right one-hot of RIN and changes nothing else; checked on load |
//! | `rin.activations` | e.g. `relu,relu,relu,sigmoid` (last must be `sigmoid`) |
//! | `rin.inputs` | `target,reference,relation_onehot` |
//!
//! and, for `net` in `rpn`, `rin` and layer `k = 0, 1, ...`, F32 tensors `net.k.weight` of shape
//! `(out, in)` (torch's layout) and `net.k.bias` of shape `(out,)`. RPN maps 8 inputs (target box,
//! reference box) to 6; RIN maps 14 (target box, reference box, one-hot relation) to 1. Other
//! metadata keys (provenance, metrics) are kept and readable. Any other tensor, a missing key, a
//! wrong value, a shape that does not chain, or a non-finite weight is rejected.

use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;

use crate::error::{model_err, Error, Result};
use crate::geom::BoxXywh;
use crate::nets::kernel::{Engine, Isa, Work};
use crate::nets::mlp::{Activation, Dense, Mlp};
use crate::nets::{Candidate, Networks, Query};
use crate::relation::{self, Relation, COUNT};
use crate::scene::Scene;

/// Value of the `format` metadata key.
pub const FORMAT: &str = "refexp-weights";
/// The format version this build reads and writes.
pub const FORMAT_VERSION: &str = "1";
/// Value of the `input_encoding` metadata key.
pub const INPUT_ENCODING: &str = "xywh-normalised-topleft";
/// Value of the `rin.inputs` metadata key.
pub const RIN_INPUTS: &str = "target,reference,relation_onehot";
/// Largest weights file accepted (the paper's networks take about 20 KB).
pub const MAX_FILE_BYTES: u64 = 64 << 20;
/// Metadata key of RPN's output kind.
pub const RPN_OUTPUT: &str = "rpn_output";
/// Metadata key of the declared mirror symmetry.
pub const MIRROR: &str = "mirror";
/// Value of [`MIRROR`] for a mirror-equivariant model.
pub const MIRROR_EQUIVARIANT: &str = "equivariant";
/// Largest deviation from exact mirror equivariance a model declaring it may show on the
/// probe pairs (float rounding stays far below it).
pub const MIRROR_TOLERANCE: f32 = 1e-5;

/// RPN input width: target box then reference box.
pub const RPN_INPUTS: usize = 8;
/// RIN input width: the two boxes then the one-hot relation.
pub const RIN_INPUT_WIDTH: usize = 8 + COUNT;

/// The two networks of the paper, immutable once loaded (share it across threads freely).
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    rpn: Mlp,
    rin: Mlp,
    /// Both networks prepared for batched evaluation (RIN's one-hot relation input folded into
    /// one first-layer bias per relation).
    engine: Engine,
    metadata: BTreeMap<String, String>,
}

impl Model {
    /// Builds a model from its two networks, checking their input and output widths and the
    /// final activations. `metadata` holds free-form provenance.
    pub fn new(rpn: Mlp, rin: Mlp, metadata: BTreeMap<String, String>) -> Result<Model> {
        let check = |name: &str, net: &Mlp, inp: usize, out: usize, act: Activation| {
            let last = net.layers()[net.layers().len() - 1].activation();
            if net.inputs() != inp || net.outputs() != out || last != act {
                Err(model_err!(
                    "{name} must map {inp} inputs to {out} outputs with a final {}, \
                     got {} -> {} with a final {}",
                    act.name(),
                    net.inputs(),
                    net.outputs(),
                    last.name()
                ))
            } else {
                Ok(())
            }
        };
        let output = match metadata.get(RPN_OUTPUT).map(String::as_str) {
            None | Some("softmax") => Activation::Softmax,
            Some("sigmoid") => Activation::Sigmoid,
            Some(other) => {
                return Err(model_err!(
                    "metadata {RPN_OUTPUT:?} is {other:?}; expected \"softmax\" or \"sigmoid\""
                ))
            }
        };
        check("RPN", &rpn, RPN_INPUTS, COUNT, output)?;
        check("RIN", &rin, RIN_INPUT_WIDTH, 1, Activation::Sigmoid)?;
        let engine = Engine::new(&rpn, &rin)?;
        let model = Model {
            rpn,
            rin,
            engine,
            metadata,
        };
        match model.metadata.get(MIRROR).map(String::as_str) {
            None => {}
            Some(MIRROR_EQUIVARIANT) => model.check_mirror()?,
            Some(other) => {
                return Err(model_err!(
                    "metadata {MIRROR:?} is {other:?}; expected {MIRROR_EQUIVARIANT:?} or nothing"
                ))
            }
        }
        Ok(model)
    }

    /// True when RPN is multi-label (one sigmoid per relation) rather than a softmax.
    pub fn multi_label(&self) -> bool {
        let layers = self.rpn.layers();
        layers[layers.len() - 1].activation() == Activation::Sigmoid
    }

    /// True when the model declares (and passed the check of) mirror equivariance.
    pub fn mirror_equivariant(&self) -> bool {
        self.metadata.get(MIRROR).map(String::as_str) == Some(MIRROR_EQUIVARIANT)
    }

    /// Checks the declared mirror equivariance on seeded probe pairs: presence of the mirrored
    /// pair equals the original with left/right swapped, and so does informativeness with the
    /// relation mirrored, within [`MIRROR_TOLERANCE`].
    fn check_mirror(&self) -> Result<()> {
        let t = probe_boxes(257, 0x5eed);
        let r = probe_boxes(257, 0xbeef);
        let (mt, mr): (Vec<BoxXywh>, Vec<BoxXywh>) = (
            t.iter().map(mirror_box).collect(),
            r.iter().map(mirror_box).collect(),
        );
        let (p, pm) = (self.presence(&t, &r), self.presence(&mt, &mr));
        let rels: Vec<Relation> = (0..t.len()).map(|k| Relation::ALL[k % COUNT]).collect();
        let mrels: Vec<Relation> = rels.iter().map(|r| r.mirrored()).collect();
        let (c, cm) = (
            self.informativeness(&t, &r, &rels),
            self.informativeness(&mt, &mr, &mrels),
        );
        let mut worst = 0.0f32;
        for (a, b) in p.iter().zip(&pm) {
            for rel in Relation::ALL {
                worst = worst.max((a[rel.index()] - b[rel.mirrored().index()]).abs());
            }
        }
        for (a, b) in c.iter().zip(&cm) {
            worst = worst.max((a - b).abs());
        }
        if worst.is_nan() || worst > MIRROR_TOLERANCE {
            return Err(model_err!(
                "metadata declares {MIRROR:?} = {MIRROR_EQUIVARIANT:?}, but a mirrored pair's \
                 outputs differ from the swapped originals by {worst:e} (at most \
                 {MIRROR_TOLERANCE:e} allowed)"
            ));
        }
        Ok(())
    }

    /// Reads a weights file (see the module docs for the format).
    /// Only regular files are read, and never more than [`MAX_FILE_BYTES`] (a device or a
    /// FIFO could otherwise stream forever).
    pub fn load(path: &Path) -> Result<Model> {
        let bytes = crate::io::read_bounded(path, MAX_FILE_BYTES).map_err(|e| match e {
            Error::Input(m) => model_err!("weights file: {m}"),
            other => other,
        })?;
        Model::from_bytes(&bytes).map_err(|e| match e {
            Error::Model(m) => model_err!("{}: {m}", path.display()),
            other => other,
        })
    }

    /// Parses the bytes of a weights file.
    pub fn from_bytes(bytes: &[u8]) -> Result<Model> {
        if bytes.len() as u64 > MAX_FILE_BYTES {
            return Err(model_err!(
                "weights are {} bytes; at most {MAX_FILE_BYTES} are accepted",
                bytes.len()
            ));
        }
        let st = SafeTensors::deserialize(bytes)
            .map_err(|e| model_err!("not a valid safetensors file: {e}"))?;
        let (_, header) = SafeTensors::read_metadata(bytes)
            .map_err(|e| model_err!("not a valid safetensors file: {e}"))?;
        let meta: BTreeMap<String, String> = header
            .metadata()
            .clone()
            .unwrap_or_default()
            .into_iter()
            .collect();
        let get = |key: &str| {
            meta.get(key).map(String::as_str).ok_or_else(|| {
                model_err!("metadata key {key:?} is missing: not a refexp weights file")
            })
        };
        let expect = |key: &str, want: &str| -> Result<()> {
            let got = get(key)?;
            if got == want {
                Ok(())
            } else {
                Err(model_err!(
                    "metadata {key:?} is {got:?}, this build reads {want:?}"
                ))
            }
        };
        expect("format", FORMAT)?;
        expect("format_version", FORMAT_VERSION)?;
        expect("relations", &relation::order_string())?;
        expect("input_encoding", INPUT_ENCODING)?;
        expect("rin.inputs", RIN_INPUTS)?;
        let rpn = read_net(&st, "rpn", get("rpn.activations")?)?;
        let rin = read_net(&st, "rin", get("rin.activations")?)?;
        let used = rpn.layers().len() * 2 + rin.layers().len() * 2;
        if st.len() != used {
            let mut extra: Vec<&str> = st
                .names()
                .into_iter()
                .filter(|n| !is_layer_tensor(n, "rpn", rpn.layers().len()))
                .filter(|n| !is_layer_tensor(n, "rin", rin.layers().len()))
                .collect();
            extra.sort_unstable();
            return Err(model_err!("unexpected tensors in weights file: {extra:?}"));
        }
        Model::new(rpn, rin, meta)
    }

    /// Serialises the model into the weights format; `extra` metadata is added to the model's own.
    pub fn to_bytes(&self, extra: &BTreeMap<String, String>) -> Result<Vec<u8>> {
        let mut meta: HashMap<String, String> = self.metadata.clone().into_iter().collect();
        meta.extend(extra.clone());
        for (k, v) in [
            ("format", FORMAT),
            ("format_version", FORMAT_VERSION),
            ("input_encoding", INPUT_ENCODING),
            ("rin.inputs", RIN_INPUTS),
        ] {
            meta.insert(k.into(), v.into());
        }
        meta.insert("relations".into(), relation::order_string());
        let output = if self.multi_label() {
            "sigmoid"
        } else {
            "softmax"
        };
        meta.insert(RPN_OUTPUT.into(), output.into());
        let mut owned: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
        for (name, net) in [("rpn", &self.rpn), ("rin", &self.rin)] {
            let acts: Vec<&str> = net.layers().iter().map(|l| l.activation().name()).collect();
            meta.insert(format!("{name}.activations"), acts.join(","));
            for (k, l) in net.layers().iter().enumerate() {
                let (o, i) = (l.outputs(), l.inputs());
                let mut w = Vec::with_capacity(o * i * 4);
                for r in 0..o {
                    for c in 0..i {
                        w.extend_from_slice(&l.column(c)[r].to_le_bytes());
                    }
                }
                let b: Vec<u8> = l.bias().iter().flat_map(|v| v.to_le_bytes()).collect();
                owned.push((format!("{name}.{k}.weight"), vec![o, i], w));
                owned.push((format!("{name}.{k}.bias"), vec![o], b));
            }
        }
        let views = owned
            .iter()
            .map(|(n, s, d)| {
                TensorView::new(Dtype::F32, s.clone(), d)
                    .map(|v| (n.clone(), v))
                    .map_err(|e| model_err!("cannot serialise {n}: {e}"))
            })
            .collect::<Result<Vec<_>>>()?;
        let bytes = safetensors::tensor::serialize(views, Some(meta))
            .map_err(|e| model_err!("cannot serialise weights: {e}"))?;
        canonical_header(&bytes)
    }

    /// The relation presence network.
    pub fn rpn(&self) -> &Mlp {
        &self.rpn
    }

    /// The relation informativeness network (14 inputs, one-hot relation last).
    pub fn rin(&self) -> &Mlp {
        &self.rin
    }

    /// The metadata of the file the model came from.
    pub fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// The batched kernels.
    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    /// RPN on pairs: row `k` is p(r) of "targets[k] r references[k]", in [`Relation::ALL`]
    /// order (the current instruction-set path).
    pub fn presence(&self, targets: &[BoxXywh], references: &[BoxXywh]) -> Vec<[f32; COUNT]> {
        let mut out = vec![[0.0; COUNT]; targets.len().min(references.len())];
        self.engine
            .presence_pairs(Isa::current(), targets, references, &mut out);
        out
    }

    /// RIN on triples: `out[k]` is how informative "targets[k] rels[k] references[k]" is.
    pub fn informativeness(
        &self,
        targets: &[BoxXywh],
        references: &[BoxXywh],
        rels: &[Relation],
    ) -> Vec<f32> {
        let mut out = vec![0.0; targets.len().min(references.len()).min(rels.len())];
        self.engine
            .informativeness_pairs(Isa::current(), targets, references, rels, &mut out);
        out
    }
}

impl Networks for Model {
    type Work = Work;

    fn work(&self, scene: &Scene) -> Work {
        self.engine.work(scene.boxes())
    }

    /// Reuses one [`Work`] per thread, so a call allocates nothing for the networks once the
    /// thread has seen a scene as large (the memory is kept: about 400 bytes per object).
    fn with_work<R>(&self, scene: &Scene, f: impl FnOnce(&mut Work) -> R) -> R {
        thread_local! {
            static WORK: RefCell<Work> = RefCell::new(Work::default());
        }
        WORK.with(|cell| match cell.try_borrow_mut() {
            Ok(mut w) => {
                self.engine.prepare(Isa::current(), scene.boxes(), &mut w);
                f(&mut w)
            }
            // Re-entered on this thread: use memory of its own.
            Err(_) => f(&mut self.work(scene)),
        })
    }

    fn presence(
        &self,
        w: &mut Work,
        scene: &Scene,
        pairs: &[(usize, usize)],
        out: &mut Vec<[f32; COUNT]>,
    ) {
        let start = out.len();
        self.engine.presence_of(scene.boxes(), w, pairs, out);
        if scene.depth().is_some() {
            for (row, &(o, v)) in out[start..].iter_mut().zip(pairs) {
                scene.apply_depth(o, v, row);
            }
        }
    }

    fn candidates(&self, w: &mut Work, scene: &Scene, q: Query, out: &mut Vec<Candidate>) {
        if scene.depth().is_none() {
            self.engine.candidates(scene.boxes(), w, q, out);
            return;
        }
        let Query {
            subject: i,
            threshold,
            mask,
            scored,
        } = q;
        // With depth, presence first (with the depth rule in place), then the same filter
        // and order as the fused kernel: by reference, then relation.
        let pairs: Vec<(usize, usize)> = (0..scene.len())
            .filter(|&j| j != i)
            .map(|j| (i, j))
            .collect();
        let mut p = Vec::with_capacity(pairs.len());
        Networks::presence(self, w, scene, &pairs, &mut p);
        let start = out.len();
        for (&(_, j), pv) in pairs.iter().zip(&p) {
            for r in Relation::ALL {
                if mask & (1 << r.index()) != 0 && pv[r.index()] > threshold {
                    out.push(Candidate {
                        relation: r,
                        reference: j,
                        presence: pv[r.index()],
                        informativeness: f32::NAN,
                    });
                }
            }
        }
        if scored {
            self.engine.score(scene.boxes(), w, i, &mut out[start..]);
        }
    }

    fn score(&self, w: &mut Work, scene: &Scene, i: usize, cands: &mut [Candidate]) {
        self.engine.score(scene.boxes(), w, i, cands);
    }
}

/// The same safetensors file with its JSON header's keys sorted (safetensors writes its
/// metadata in hash-map order, which changes from run to run), so that the same model always
/// has the same bytes. The header stays padded with spaces to a multiple of 8 bytes.
fn canonical_header(bytes: &[u8]) -> Result<Vec<u8>> {
    let bad = || model_err!("cannot serialise weights: malformed header");
    let len = bytes
        .get(..8)
        .and_then(|b| <[u8; 8]>::try_from(b).ok())
        .map(u64::from_le_bytes)
        .ok_or_else(bad)?;
    let end = usize::try_from(len)
        .ok()
        .and_then(|l| l.checked_add(8))
        .ok_or_else(bad)?;
    let header: serde_json::Value =
        serde_json::from_slice(bytes.get(8..end).ok_or_else(bad)?).map_err(|_| bad())?;
    let mut text = serde_json::to_vec(&header).map_err(|_| bad())?;
    text.resize(text.len().div_ceil(8) * 8, b' ');
    let mut out = Vec::with_capacity(8 + text.len() + bytes.len() - end);
    out.extend_from_slice(&(text.len() as u64).to_le_bytes());
    out.extend_from_slice(&text);
    out.extend_from_slice(&bytes[end..]);
    Ok(out)
}

/// A box mirrored horizontally in normalised coordinates: x -> 1 - x - w.
pub fn mirror_box(b: &BoxXywh) -> BoxXywh {
    [1.0 - b[0] - b[2], b[1], b[2], b[3]]
}

/// Seeded boxes inside the unit square (a linear congruential sequence).
fn probe_boxes(n: usize, seed: u32) -> Vec<BoxXywh> {
    let mut state = seed;
    let mut rnd = move || {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (state >> 8) as f32 / (1u32 << 24) as f32
    };
    (0..n)
        .map(|_| {
            let (x, y) = (rnd() * 0.9, rnd() * 0.9);
            [x, y, 0.01 + rnd() * (0.99 - x), 0.01 + rnd() * (0.99 - y)]
        })
        .collect()
}

fn is_layer_tensor(name: &str, net: &str, layers: usize) -> bool {
    (0..layers).any(|k| name == format!("{net}.{k}.weight") || name == format!("{net}.{k}.bias"))
}

fn read_f32(view: &TensorView<'_>, name: &str, shape: &[usize]) -> Result<Vec<f32>> {
    if view.dtype() != Dtype::F32 {
        return Err(model_err!(
            "tensor {name} has dtype {:?}, expected F32",
            view.dtype()
        ));
    }
    if view.shape() != shape {
        return Err(model_err!(
            "tensor {name} has shape {:?}, expected {shape:?}",
            view.shape()
        ));
    }
    Ok(view
        .data()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

fn read_net(st: &SafeTensors<'_>, net: &str, activations: &str) -> Result<Mlp> {
    let acts = activations
        .split(',')
        .map(|a| {
            Activation::parse(a.trim())
                .ok_or_else(|| model_err!("{net}.activations: unknown activation {a:?}"))
        })
        .collect::<Result<Vec<_>>>()?;
    if acts.len() > 16 {
        return Err(model_err!(
            "{net} has {} layers; at most 16 are supported",
            acts.len()
        ));
    }
    let mut layers = Vec::with_capacity(acts.len());
    for (k, act) in acts.into_iter().enumerate() {
        let wname = format!("{net}.{k}.weight");
        let bname = format!("{net}.{k}.bias");
        let w = st
            .tensor(&wname)
            .map_err(|_| model_err!("tensor {wname} is missing"))?;
        let &[out, inp] = w.shape() else {
            return Err(model_err!(
                "tensor {wname} has shape {:?}, expected (out, in)",
                w.shape()
            ));
        };
        if out == 0
            || inp == 0
            || out > crate::nets::mlp::MAX_WIDTH
            || inp > crate::nets::mlp::MAX_WIDTH
        {
            return Err(model_err!(
                "tensor {wname} has shape {:?}; widths must be 1..={}",
                w.shape(),
                crate::nets::mlp::MAX_WIDTH
            ));
        }
        let b = st
            .tensor(&bname)
            .map_err(|_| model_err!("tensor {bname} is missing"))?;
        let wv = read_f32(&w, &wname, &[out, inp])?;
        let bv = read_f32(&b, &bname, &[out])?;
        layers.push(
            Dense::from_row_major(out, inp, &wv, &bv, act)
                .map_err(|e| model_err!("{wname}: {e}"))?,
        );
    }
    Mlp::new(layers).map_err(|e| model_err!("{net}: {e}"))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A small deterministic model for tests: weights from a linear congruential sequence.
    pub(crate) fn toy_model() -> Model {
        let mut state = 12345u32;
        let mut next = move || {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
            ((state >> 8) as f32 / (1u32 << 24) as f32) - 0.5
        };
        let mut net = |sizes: &[usize], last: Activation| {
            let layers = sizes
                .windows(2)
                .enumerate()
                .map(|(k, w)| {
                    let act = if k + 2 == sizes.len() {
                        last
                    } else {
                        Activation::Relu
                    };
                    let wv: Vec<f32> = (0..w[0] * w[1]).map(|_| 2.0 * next()).collect();
                    let bv: Vec<f32> = (0..w[1]).map(|_| next()).collect();
                    Dense::from_row_major(w[1], w[0], &wv, &bv, act).unwrap()
                })
                .collect();
            Mlp::new(layers).unwrap()
        };
        let rpn = net(&[8, 32, 16, 6], Activation::Softmax);
        let rin = net(&[14, 64, 16, 8, 1], Activation::Sigmoid);
        Model::new(rpn, rin, BTreeMap::new()).unwrap()
    }

    fn model_err_of(bytes: &[u8]) -> String {
        match Model::from_bytes(bytes) {
            Err(Error::Model(m)) => m,
            other => panic!("expected a model error, got {other:?}"),
        }
    }

    #[test]
    fn round_trip_through_bytes() {
        let m = toy_model();
        let mut extra = BTreeMap::new();
        extra.insert("provenance".to_string(), "test".to_string());
        let bytes = m.to_bytes(&extra).unwrap();
        let back = Model::from_bytes(&bytes).unwrap();
        assert_eq!(back.rpn(), m.rpn());
        assert_eq!(back.rin(), m.rin());
        assert_eq!(
            back.metadata().get("provenance").map(String::as_str),
            Some("test")
        );
    }

    /// Seeded boxes in [0, 1] for the kernel tests.
    pub(crate) fn random_boxes(n: usize, seed: u32) -> Vec<BoxXywh> {
        let mut state = seed;
        let mut rnd = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1u32 << 24) as f32
        };
        (0..n)
            .map(|_| {
                let (x, y) = (rnd() * 0.9, rnd() * 0.9);
                [x, y, rnd() * (1.0 - x), rnd() * (1.0 - y)]
            })
            .collect()
    }

    #[test]
    fn every_path_matches_the_plain_forward_pass() {
        let m = toy_model();
        let t = random_boxes(37, 3);
        let r = random_boxes(37, 4);
        let rels: Vec<Relation> = (0..37).map(|k| Relation::ALL[k % COUNT]).collect();
        let mut by_path = Vec::new();
        for isa in Isa::available() {
            let mut p = vec![[0.0; COUNT]; t.len()];
            let mut c = vec![0.0; t.len()];
            m.engine().presence_pairs(isa, &t, &r, &mut p);
            m.engine().informativeness_pairs(isa, &t, &r, &rels, &mut c);
            let (mut s1, mut s2) = (m.rpn().scratch(), m.rin().scratch());
            for k in 0..t.len() {
                let x: Vec<f32> = t[k].iter().chain(&r[k]).copied().collect();
                let mut want = [0.0; COUNT];
                m.rpn().forward(&x, &mut s1, &mut want);
                for (a, b) in p[k].iter().zip(&want) {
                    assert!((a - b).abs() < 1e-6, "{isa:?} RPN pair {k}: {a} vs {b}");
                }
                let mut x14 = x.clone();
                x14.extend((0..COUNT).map(|h| if h == rels[k].index() { 1.0 } else { 0.0 }));
                let mut want_c = [0.0];
                m.rin().forward(&x14, &mut s2, &mut want_c);
                assert!((c[k] - want_c[0]).abs() < 1e-6, "{isa:?} RIN {k}");
            }
            by_path.push((isa, p, c));
        }
        // The FMA paths (AVX2, AVX-512) agree bit for bit.
        let fma: Vec<_> = by_path.iter().filter(|b| b.0 != Isa::Portable).collect();
        for pair in fma.windows(2) {
            assert_eq!(pair[0].1, pair[1].1);
            assert_eq!(pair[0].2, pair[1].2);
        }
    }

    #[test]
    fn batching_does_not_change_a_pair_result() {
        let m = toy_model();
        let t = random_boxes(21, 8);
        let r = random_boxes(21, 9);
        let all = m.presence(&t, &r);
        for k in [0, 7, 16, 20] {
            assert_eq!(m.presence(&t[k..k + 1], &r[k..k + 1])[0], all[k]);
        }
    }

    fn with_meta(key: &str, value: Option<&str>) -> Vec<u8> {
        let bytes = toy_model().to_bytes(&BTreeMap::new()).unwrap();
        let st = SafeTensors::deserialize(&bytes).unwrap();
        let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
        let mut meta = header.metadata().clone().unwrap();
        match value {
            Some(v) => meta.insert(key.into(), v.into()),
            None => meta.remove(key),
        };
        safetensors::tensor::serialize(st.tensors(), Some(meta)).unwrap()
    }

    #[test]
    fn wrong_files_are_rejected_with_reasons() {
        assert!(model_err_of(b"").contains("safetensors"));
        assert!(model_err_of(b"\xff\xff\xff\xff\xff\xff\xff\x7fgarbage").contains("safetensors"));
        let good = toy_model().to_bytes(&BTreeMap::new()).unwrap();
        assert!(model_err_of(&good[..good.len() - 3]).contains("safetensors"));
        assert!(model_err_of(&with_meta("format_version", Some("2"))).contains("format_version"));
        assert!(model_err_of(&with_meta("format", None)).contains("missing"));
        assert!(model_err_of(&with_meta(
            "relations",
            Some("left_of,right_of,on_top_of,at_bottom_of,in_front_of,behind")
        ))
        .contains("relations"));
        assert!(
            model_err_of(&with_meta("rpn.activations", Some("relu,relu,sigmoid"))).contains("RPN")
        );
        assert!(
            model_err_of(&with_meta("rpn.activations", Some("relu,tanh,softmax"))).contains("tanh")
        );
        assert!(model_err_of(&with_meta(
            "rpn.activations",
            Some("relu,relu,relu,softmax")
        ))
        .contains("missing"));
        assert!(
            model_err_of(&with_meta("rin.activations", Some("relu,relu,sigmoid")))
                .contains("unexpected")
        );
    }

    fn constant_net(sizes: &[usize], last: Activation, bias: &[f32]) -> Mlp {
        let layers = sizes
            .windows(2)
            .enumerate()
            .map(|(k, w)| {
                let last_layer = k + 2 == sizes.len();
                let act = if last_layer { last } else { Activation::Relu };
                let b: Vec<f32> = if last_layer {
                    bias.to_vec()
                } else {
                    vec![0.0; w[1]]
                };
                Dense::from_row_major(w[1], w[0], &vec![0.0; w[0] * w[1]], &b, act).unwrap()
            })
            .collect();
        Mlp::new(layers).unwrap()
    }

    fn meta(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn a_sigmoid_rpn_must_be_declared_and_round_trips() {
        let rpn = || {
            constant_net(
                &[8, 4, 6],
                Activation::Sigmoid,
                &[2.0, 2.0, 0.0, 0.0, 1.0, 1.0],
            )
        };
        let rin = || constant_net(&[14, 4, 1], Activation::Sigmoid, &[0.0]);
        let err = Model::new(rpn(), rin(), BTreeMap::new()).unwrap_err();
        assert!(err.to_string().contains("softmax"), "{err}");
        let err = Model::new(rpn(), rin(), meta(&[(RPN_OUTPUT, "tanh")])).unwrap_err();
        assert!(err.to_string().contains("rpn_output"), "{err}");
        let m = Model::new(rpn(), rin(), meta(&[(RPN_OUTPUT, "sigmoid")])).unwrap();
        assert!(m.multi_label());
        // Several relations pass T = 0.5 at once: sigmoid(2) for right and left, sigmoid(1)
        // for front and behind.
        let p = m.presence(&[[0.1, 0.1, 0.2, 0.2]], &[[0.5, 0.5, 0.2, 0.2]])[0];
        assert_eq!(p.iter().filter(|v| **v > 0.5).count(), 4);
        let back = Model::from_bytes(&m.to_bytes(&BTreeMap::new()).unwrap()).unwrap();
        assert!(back.multi_label() && back.rpn() == m.rpn());
        // A file that declares sigmoid over a softmax RPN is refused.
        let bytes = with_meta(RPN_OUTPUT, Some("sigmoid"));
        assert!(model_err_of(&bytes).contains("sigmoid"));
    }

    #[test]
    fn declared_mirror_symmetry_is_checked() {
        // Constant outputs with equal left and right are trivially mirror-equivariant.
        let sym = constant_net(
            &[8, 4, 6],
            Activation::Softmax,
            &[1.0, 1.0, 0.5, 0.0, 0.0, 0.2],
        );
        let rin = || constant_net(&[14, 4, 1], Activation::Sigmoid, &[0.3]);
        let m = Model::new(sym, rin(), meta(&[(MIRROR, MIRROR_EQUIVARIANT)])).unwrap();
        assert!(m.mirror_equivariant());
        let lopsided = constant_net(
            &[8, 4, 6],
            Activation::Softmax,
            &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        );
        let err = Model::new(lopsided, rin(), meta(&[(MIRROR, MIRROR_EQUIVARIANT)])).unwrap_err();
        assert!(err.to_string().contains("mirror"), "{err}");
        // The toy model is not symmetric: declaring it so is refused; an unknown value too.
        assert!(model_err_of(&with_meta(MIRROR, Some(MIRROR_EQUIVARIANT))).contains("mirrored"));
        assert!(model_err_of(&with_meta(MIRROR, Some("yes"))).contains("mirror"));
    }

    #[test]
    fn the_same_model_always_has_the_same_bytes() {
        let m = toy_model();
        let mut extra = BTreeMap::new();
        for k in 0..40 {
            extra.insert(format!("key{k}"), format!("value{k}"));
        }
        let a = m.to_bytes(&extra).unwrap();
        let b = Model::from_bytes(&a)
            .unwrap()
            .to_bytes(&BTreeMap::new())
            .unwrap();
        assert_eq!(a, b);
        assert_eq!(a, m.to_bytes(&extra).unwrap());
    }
}
