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
//! | `rpn.activations` | one per layer, comma-separated, e.g. `relu,relu,softmax` (last must be `softmax`) |
//! | `rin.activations` | e.g. `relu,relu,relu,sigmoid` (last must be `sigmoid`) |
//! | `rin.inputs` | `target,reference,relation_onehot` |
//!
//! and, for `net` in `rpn`, `rin` and layer `k = 0, 1, ...`, F32 tensors `net.k.weight` of shape
//! `(out, in)` (torch's layout) and `net.k.bias` of shape `(out,)`. RPN maps 8 inputs (target box,
//! reference box) to 6; RIN maps 14 (target box, reference box, one-hot relation) to 1. Other
//! metadata keys (provenance, metrics) are kept and readable. Any other tensor, a missing key, a
//! wrong value, a shape that does not chain, or a non-finite weight is rejected.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;

use crate::error::{model_err, Error, Result};
use crate::mlp::{Activation, Dense, Mlp};
use crate::relation::{self, Relation, COUNT};
use crate::scene::BoxXywh;
use crate::select::Networks;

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

/// RPN input width: target box then reference box.
pub const RPN_INPUTS: usize = 8;
/// RIN input width: the two boxes then the one-hot relation.
pub const RIN_INPUT_WIDTH: usize = 8 + COUNT;

/// The two networks of the paper, immutable once loaded (share it across threads freely).
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    rpn: Mlp,
    rin: Mlp,
    /// RIN's first layer over the 8 box inputs only ...
    rin_head: Mlp,
    /// ... with the one-hot relation folded into one bias per relation.
    rin_bias: Vec<Vec<f32>>,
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
        check("RPN", &rpn, RPN_INPUTS, COUNT, Activation::Softmax)?;
        check("RIN", &rin, RIN_INPUT_WIDTH, 1, Activation::Sigmoid)?;
        let (rin_head, rin_bias) = rin.split_input(RPN_INPUTS)?;
        Ok(Model {
            rpn,
            rin,
            rin_head,
            rin_bias,
            metadata,
        })
    }

    /// Reads a weights file (see the module docs for the format).
    pub fn load(path: &Path) -> Result<Model> {
        let size = std::fs::metadata(path)
            .map_err(|e| model_err!("cannot read weights file {}: {e}", path.display()))?
            .len();
        if size > MAX_FILE_BYTES {
            return Err(model_err!(
                "weights file {} is {size} bytes; at most {MAX_FILE_BYTES} are accepted",
                path.display()
            ));
        }
        let bytes = std::fs::read(path)
            .map_err(|e| model_err!("cannot read weights file {}: {e}", path.display()))?;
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
        safetensors::tensor::serialize(views, Some(meta))
            .map_err(|e| model_err!("cannot serialise weights: {e}"))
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

    /// Scratch space for [`Model::presence_into`] and [`Model::informativeness_one`].
    pub fn scratch_vec(&self) -> Vec<f32> {
        let a = self.rpn.scratch().len();
        let b = self.rin_head.scratch().len();
        vec![0.0; a.max(b)]
    }

    /// RPN on one pair: the probability of each relation, in [`Relation::ALL`] order.
    #[inline]
    pub fn presence_into(&self, s: &mut [f32], t: &BoxXywh, r: &BoxXywh) -> [f32; COUNT] {
        let x = [t[0], t[1], t[2], t[3], r[0], r[1], r[2], r[3]];
        let mut out = [0.0; COUNT];
        self.rpn.forward(&x, s, &mut out);
        out
    }

    /// RIN on one pair and relation: how informative "t REL r" is.
    #[inline]
    pub fn informativeness_one(
        &self,
        s: &mut [f32],
        t: &BoxXywh,
        r: &BoxXywh,
        rel: Relation,
    ) -> f32 {
        let x = [t[0], t[1], t[2], t[3], r[0], r[1], r[2], r[3]];
        let mut out = [0.0; 1];
        self.rin_head
            .forward_with_bias(&x, &self.rin_bias[rel.index()], s, &mut out);
        out[0]
    }
}

impl Networks for Model {
    type Scratch = Vec<f32>;

    fn scratch(&self) -> Vec<f32> {
        self.scratch_vec()
    }

    fn presence(&self, s: &mut Vec<f32>, t: &BoxXywh, r: &BoxXywh) -> [f32; COUNT] {
        self.presence_into(s, t, r)
    }

    fn informativeness(&self, s: &mut Vec<f32>, t: &BoxXywh, r: &BoxXywh, rel: Relation) -> f32 {
        self.informativeness_one(s, t, r, rel)
    }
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
        if out == 0 || inp == 0 || out > crate::mlp::MAX_WIDTH || inp > crate::mlp::MAX_WIDTH {
            return Err(model_err!(
                "tensor {wname} has shape {:?}; widths must be 1..={}",
                w.shape(),
                crate::mlp::MAX_WIDTH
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

    #[test]
    fn folded_relation_bias_equals_one_hot_input() {
        let m = toy_model();
        let mut s = m.scratch_vec();
        let t = [0.1, 0.2, 0.3, 0.2];
        let r = [0.5, 0.4, 0.2, 0.3];
        for rel in Relation::ALL {
            let mut x = vec![
                0.1, 0.2, 0.3, 0.2, 0.5, 0.4, 0.2, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            ];
            x[8 + rel.index()] = 1.0;
            let mut full = [0.0];
            let mut scratch = m.rin().scratch();
            m.rin().forward(&x, &mut scratch, &mut full);
            assert!((full[0] - m.informativeness_one(&mut s, &t, &r, rel)).abs() < 1e-6);
        }
        let p = m.presence_into(&mut s, &t, &r);
        assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-5);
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
}
