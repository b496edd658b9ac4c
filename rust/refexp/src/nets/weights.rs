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

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;

use crate::error::{model_err, Error, Result};
use crate::nets::mlp::{Activation, Dense, Mlp};
use crate::nets::model::Model;
use crate::relation;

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

impl Model {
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
        let mut meta: HashMap<String, String> = self.metadata().clone().into_iter().collect();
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
        for (name, net) in [("rpn", self.rpn()), ("rin", self.rin())] {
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
mod tests {
    use super::*;
    use crate::nets::model::tests::{constant_net, meta, toy_model};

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
}
