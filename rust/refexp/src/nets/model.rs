//! The two networks of the paper, RPN and RIN, with their checks (shapes, declared output
//! kind, declared mirror symmetry) and their batched evaluation through the kernels. The file
//! format they are read from and written to is [`crate::nets::weights`].

use crate::error::{model_err, Result};
use crate::geom::BoxXywh;
use crate::nets::kernel::{Engine, Isa, Work};
use crate::nets::mlp::{Activation, Mlp};
use crate::nets::{Candidate, Networks, Query, RefSets};
use crate::relation::{Relation, COUNT};
use crate::scene::Scene;
use std::cell::RefCell;
use std::collections::BTreeMap;

pub use crate::nets::weights::{
    FORMAT, FORMAT_VERSION, INPUT_ENCODING, MAX_FILE_BYTES, MIRROR, MIRROR_EQUIVARIANT, RIN_INPUTS,
    RPN_OUTPUT,
};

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

    /// RPN on pairs: row `k` is p(r) of `targets[k] r references[k]`, in [`Relation::ALL`]
    /// order (the current instruction-set path).
    pub fn presence(&self, targets: &[BoxXywh], references: &[BoxXywh]) -> Vec<[f32; COUNT]> {
        let mut out = vec![[0.0; COUNT]; targets.len().min(references.len())];
        self.engine
            .presence_pairs(Isa::current(), targets, references, &mut out);
        out
    }

    /// RIN on triples: `out[k]` is how informative `targets[k] rels[k] references[k]` is.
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
    /// thread has seen a scene as large (the memory is kept: 400 bytes per object with the
    /// paper's layer sizes), and a scene's parts (and, up to [`super::kernel::ROW_OBJECTS`]
    /// objects, its RPN rows and RIN scores) are computed once however many calls ask.
    fn with_work<R>(&self, scene: &Scene, f: impl FnOnce(&mut Work) -> R) -> R {
        thread_local! {
            // Boxed: the compiled module's thread-locals are static TLS, whose room is shared
            // with every library a process loads after it.
            static WORK: RefCell<Option<Box<Work>>> = const { RefCell::new(None) };
        }
        WORK.with(|cell| match cell.try_borrow_mut() {
            Ok(mut slot) => {
                let w = slot.get_or_insert_with(Box::default);
                self.engine.ensure(Isa::current(), scene.boxes(), w);
                f(w)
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
        let (i, threshold, mask, scored) = (q.subject, q.threshold, q.mask, q.scored);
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

    fn reference_sets(&self, w: &mut Work, scene: &Scene, q: Query, sets: &mut RefSets) {
        if scene.depth().is_none() {
            self.engine.reference_sets(scene.boxes(), w, q, sets);
        } else {
            // With depth, through the candidates (the depth rule applied to the presences).
            crate::nets::sets_of_candidates(self, w, scene, q, sets);
        }
    }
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::nets::mlp::Dense;

    /// A small deterministic model for tests: weights from a linear congruential sequence.
    pub(crate) fn toy_model() -> Model {
        toy_model_seeded(12345)
    }

    /// [`toy_model`] with other weights.
    pub(crate) fn toy_model_seeded(seed: u32) -> Model {
        let mut state = seed;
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

    /// [`toy_model`] with its hidden layers mirror-tied (weights `[[A, B], [B, A]]`, bias
    /// `[c, c]`), as `refexp train --mirror` makes them: the kernels compute those layers on
    /// sums and differences.
    pub(crate) fn tied_toy_model() -> Model {
        let m = toy_model_seeded(777);
        let tie = |net: &Mlp| {
            let last = net.layers().len() - 1;
            let layers = net
                .layers()
                .iter()
                .enumerate()
                .map(|(k, l)| {
                    let (o, i) = (l.outputs(), l.inputs());
                    let w = |r: usize, c: usize| l.column(c)[r];
                    let (m, h) = (o / 2, i / 2);
                    let mut wv = Vec::with_capacity(o * i);
                    for r in 0..o {
                        for c in 0..i {
                            wv.push(if k == last && o == COUNT {
                                // RPN's output layer as the mirror ties the relations: left
                                // of is right of with the halves swapped; the others are
                                // their own mirror images.
                                match r {
                                    0 => w(0, c),
                                    1 => w(0, (c + h) % i),
                                    _ => w(r, c % h),
                                }
                            } else if k == 0 || k == last {
                                w(r, c)
                            } else {
                                // Row r of [[A, B], [B, A]] from the first m rows.
                                let (r0, swap) = if r < m { (r, false) } else { (r - m, true) };
                                let c0 = if swap { (c + h) % i } else { c };
                                w(r0, c0)
                            });
                        }
                    }
                    let bv: Vec<f32> = (0..o)
                        .map(|r| {
                            if k == last && o == COUNT && r == 1 {
                                l.bias()[0]
                            } else if k == 0 || k == last {
                                l.bias()[r]
                            } else {
                                l.bias()[r % m]
                            }
                        })
                        .collect();
                    Dense::from_row_major(o, i, &wv, &bv, l.activation()).unwrap()
                })
                .collect();
            Mlp::new(layers).unwrap()
        };
        Model::new(tie(m.rpn()), tie(m.rin()), BTreeMap::new()).unwrap()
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
        // A model of plain layers, and one whose layers the kernels compute tied.
        for m in [toy_model(), tied_toy_model()] {
            matches_the_plain_forward_pass(&m);
        }
    }

    fn matches_the_plain_forward_pass(m: &Model) {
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

    pub(crate) fn constant_net(sizes: &[usize], last: Activation, bias: &[f32]) -> Mlp {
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

    pub(crate) fn meta(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }
}
