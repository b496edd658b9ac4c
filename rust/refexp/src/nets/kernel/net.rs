//! One network prepared for batched evaluation (see the module docs of [`super`]): the fused
//! first layer split into target and reference parts, the other layers packed for the
//! vector lanes, and their evaluation on a block of pairs.

use super::mirror_out::{mirror_out, MirrorOut};
use super::simd::{exp, Simd};
use super::tied::{tied, Tied};
use super::{MAX_LANES, OUT_BLOCK};
use crate::error::{model_err, Result};
use crate::geom::BoxXywh;
use crate::nets::mlp::{Activation, Mlp};
use crate::relation::COUNT;

/// A dense layer after the first, its `out` rows padded with zeros to a multiple of
/// [`OUT_BLOCK`] and stored block by block as `[input][OUT_BLOCK]`.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Layer {
    pub(super) inputs: usize,
    pub(super) outputs: usize,
    pub(super) packed: Vec<f32>,
    pub(super) bias: Vec<f32>,
    pub(super) activation: Activation,
    /// The layer as [`Tied`] when its weights are mirror-tied (computed that way).
    pub(super) tied: Option<Tied>,
    /// The layer as [`MirrorOut`] when it is RPN's output layer tied by the mirror.
    pub(super) mirror: Option<MirrorOut>,
}

impl Layer {
    pub(super) fn padded(&self) -> usize {
        self.outputs.div_ceil(OUT_BLOCK) * OUT_BLOCK
    }
}

/// A network prepared for batched evaluation; see the module docs.
#[derive(Clone, Debug, PartialEq)]
pub struct Net {
    pub(super) width: usize,
    /// Column `c` (`width` values): what target coordinate `c` adds to each first-layer unit.
    pub(super) target_cols: Vec<f32>,
    /// The same for the reference box.
    pub(super) reference_cols: Vec<f32>,
    /// `reference_cols` by unit: what each coordinate adds to unit `u`.
    pub(super) reference_rows: Vec<[f32; 4]>,
    /// First-layer biases: one, or one per relation when the one-hot input is folded in.
    pub(super) biases: Vec<Vec<f32>>,
    pub(super) first: Activation,
    pub(super) tail: Vec<Layer>,
    pub(super) widest: usize,
    pub(super) outputs: usize,
    /// Which of the paper's tied shapes the layers after the first have, if any.
    pub(super) shape: Shape,
}

/// The layers after the first, where they are one of the paper's networks mirror-tied (the
/// bundled model's): [`Net::tail_layers`] then runs them straight, without going through
/// the list of layers and their kinds for every block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Shape {
    /// Any other layers.
    Other,
    /// RPN: tied 32 -> 16 with ReLU, then the mirror-tied output layer 16 -> 6 (sigmoid, as
    /// the bundled model's, or another activation but ReLU).
    Rpn,
    /// RIN: tied 64 -> 16 and 16 -> 8 with ReLU, then a plain 8 -> 1, sigmoid.
    Rin,
}

impl Shape {
    fn of(first: Activation, tail: &[Layer]) -> Shape {
        let is = |l: &Layer, i: usize, o: usize, a: Activation| {
            (l.inputs, l.outputs, l.activation) == (i, o, a)
        };
        let tied = |l: &Layer, i: usize, o: usize| {
            is(l, i, o, Activation::Relu) && l.tied.is_some() && l.mirror.is_none()
        };
        match tail {
            [a, b]
                if first == Activation::Relu
                    && tied(a, 32, 16)
                    && (b.inputs, b.outputs) == (16, COUNT)
                    && b.activation != Activation::Relu
                    && b.mirror.is_some() =>
            {
                Shape::Rpn
            }
            [a, b, c]
                if first == Activation::Relu
                    && tied(a, 64, 16)
                    && tied(b, 16, 8)
                    && is(c, 8, 1, Activation::Sigmoid)
                    && c.tied.is_none()
                    && c.mirror.is_none() =>
            {
                Shape::Rin
            }
            _ => Shape::Other,
        }
    }
}

impl Net {
    /// Prepares `mlp`, whose inputs are the 4 target coordinates, the 4 reference ones and
    /// then `one_hot` one-hot inputs (each folded into a bias of its own).
    pub fn new(mlp: &Mlp, one_hot: usize) -> Result<Net> {
        let layers = mlp.layers();
        let first = &layers[0];
        if first.inputs() != 8 + one_hot {
            return Err(model_err!(
                "a network over two boxes and {one_hot} one-hot inputs takes {} inputs, got {}",
                8 + one_hot,
                first.inputs()
            ));
        }
        let width = first.outputs();
        let cols = |range: std::ops::Range<usize>| -> Vec<f32> {
            range.flat_map(|c| first.column(c).to_vec()).collect()
        };
        let biases = if one_hot == 0 {
            vec![first.bias().to_vec()]
        } else {
            (0..one_hot)
                .map(|h| {
                    first
                        .bias()
                        .iter()
                        .zip(first.column(8 + h))
                        .map(|(b, w)| b + w)
                        .collect()
                })
                .collect()
        };
        let tail: Vec<Layer> = layers[1..]
            .iter()
            .map(|l| {
                let (inputs, outputs) = (l.inputs(), l.outputs());
                let padded = outputs.div_ceil(OUT_BLOCK) * OUT_BLOCK;
                let mut packed = vec![0.0; padded * inputs];
                for ob in 0..padded / OUT_BLOCK {
                    for k in 0..inputs {
                        let col = l.column(k);
                        for q in 0..OUT_BLOCK {
                            let o = ob * OUT_BLOCK + q;
                            if o < outputs {
                                packed[(ob * inputs + k) * OUT_BLOCK + q] = col[o];
                            }
                        }
                    }
                }
                let mut bias = l.bias().to_vec();
                bias.resize(padded, 0.0);
                Layer {
                    inputs,
                    outputs,
                    packed,
                    bias,
                    activation: l.activation(),
                    tied: Tied::of(l),
                    mirror: MirrorOut::of(l),
                }
            })
            .collect();
        let widest = tail
            .iter()
            .map(Layer::padded)
            .chain([width])
            .max()
            .unwrap_or(width);
        let reference_cols = cols(4..8);
        let reference_rows = (0..width)
            .map(|u| [0, 1, 2, 3].map(|c| reference_cols[c * width + u]))
            .collect();
        Ok(Net {
            width,
            target_cols: cols(0..4),
            reference_cols,
            reference_rows,
            biases,
            first: first.activation(),
            widest,
            outputs: mlp.outputs(),
            shape: Shape::of(first.activation(), &tail),
            tail,
        })
    }

    /// `out = bias[which] + sum_c target_cols[c] * b[c]`, in that order.
    #[inline(always)]
    pub(super) fn target_with<S: Simd>(&self, s: S, b: &BoxXywh, which: usize, out: &mut [f32]) {
        self.box_part(s, &self.target_cols, b, Some(&self.biases[which]), out);
    }

    /// `out = sum_c reference_cols[c] * b[c]`, in that order.
    #[inline(always)]
    pub(super) fn reference_with<S: Simd>(&self, s: S, b: &BoxXywh, out: &mut [f32]) {
        self.box_part(s, &self.reference_cols, b, None, out);
    }

    /// `out = start + sum_c cols[c] * b[c]` (`start` zero when `None`), one multiply-add per
    /// coordinate in order, units in vectors and each vector kept in a register through the
    /// four.
    #[inline(always)]
    fn box_part<S: Simd>(
        &self,
        s: S,
        cols: &[f32],
        b: &BoxXywh,
        start: Option<&[f32]>,
        out: &mut [f32],
    ) {
        // The paper's widths spelled out, so that each is compiled for its size (the loop
        // unrolled, the slices' checks known to pass).
        match self.width {
            32 => Self::box_part_sized(s, 32, cols, b, start, out),
            64 => Self::box_part_sized(s, 64, cols, b, start, out),
            wd => Self::box_part_sized(s, wd, cols, b, start, out),
        }
    }

    /// [`Net::box_part`] for a width `wd` (given apart so that a caller can give it as a
    /// constant).
    #[inline(always)]
    fn box_part_sized<S: Simd>(
        s: S,
        wd: usize,
        cols: &[f32],
        b: &BoxXywh,
        start: Option<&[f32]>,
        out: &mut [f32],
    ) {
        let l = S::LANES;
        let out = &mut out[..wd];
        let whole = wd / l * l;
        let (c01, c23) = cols[..4 * wd].split_at(2 * wd);
        let col = [&c01[..wd], &c01[wd..], &c23[..wd], &c23[wd..]];
        let bv = [s.splat(b[0]), s.splat(b[1]), s.splat(b[2]), s.splat(b[3])];
        for v in 0..whole / l {
            let u = v * l;
            let mut acc = match start {
                Some(st) => s.load(&st[u..]),
                None => s.splat(0.0),
            };
            for c in 0..4 {
                acc = s.madd(s.load(&col[c][u..]), bv[c], acc);
            }
            s.store(acc, &mut out[u..]);
        }
        for u in whole..wd {
            let mut acc = start.map_or(0.0, |st| st[u]);
            for c in 0..4 {
                acc = s.madd1(col[c][u], b[c], acc);
            }
            out[u] = acc;
        }
    }

    /// Multiply-adds per pair: the fused first layer's `width` additions (counted as
    /// multiply-adds), then each later layer's, a [`Tied`] or [`MirrorOut`] one's half of the
    /// plain layer's.
    pub(super) fn multiply_adds(&self) -> usize {
        self.width
            + self
                .tail
                .iter()
                .map(|l| match (&l.tied, &l.mirror) {
                    (Some(t), _) => 2 * t.half_in * t.half_out,
                    // `P` and `M` for outputs 0 and 1, `c` for each other one.
                    (None, Some(t)) => t.half_in * l.outputs,
                    (None, None) => l.inputs * l.outputs,
                })
                .sum::<usize>()
    }

    /// Scratch floats [`Net::eval`] needs.
    pub(super) fn scratch_len(&self) -> usize {
        2 * self.widest * MAX_LANES
    }

    /// Whether the first layer's activation is ReLU, which a caller writing the first
    /// layer's sums applies as it writes them (then [`Net::eval`] with `activated`).
    pub(super) fn first_is_relu(&self) -> bool {
        self.first == Activation::Relu
    }

    /// Evaluates one block whose first-layer sums the caller wrote into
    /// `scratch[..width * LANES]` as `[unit][lane]`, with the first activation applied when
    /// `activated`; returns the outputs as `[output][lane]`. `live`, where the caller knows
    /// it (the first layer written by ReLU): bit `u` set when unit `u` is above zero in some
    /// lane ([`Live`]).
    #[inline(always)]
    pub(super) fn eval<'a, S: Simd>(
        &self,
        s: S,
        scratch: &'a mut [f32],
        activated: bool,
        live: Live,
    ) -> &'a [f32] {
        if !activated {
            activate(s, self.first, &mut scratch[..self.width * S::LANES]);
        }
        self.tail_layers(s, scratch, live.filter(|_| activated), 0)
    }

    /// Evaluates one block after its first `done` layers after the first, whose outputs
    /// (activated) the caller wrote into `scratch` as `[unit][lane]`; returns the outputs as
    /// [`Net::eval`] does.
    #[inline(always)]
    pub(super) fn eval_after<'a, S: Simd>(
        &self,
        s: S,
        scratch: &'a mut [f32],
        done: usize,
    ) -> &'a [f32] {
        self.tail_layers(s, scratch, None, done)
    }

    /// The layers after the first from tail layer `start` on, on the activated outputs of
    /// the layer before (the first layer's live units `live`, where known).
    #[inline(always)]
    pub(super) fn tail_layers<'a, S: Simd>(
        &self,
        s: S,
        scratch: &'a mut [f32],
        live: Live,
        start: usize,
    ) -> &'a [f32] {
        let l = S::LANES;
        let (mut cur, mut next) = scratch.split_at_mut(self.widest * MAX_LANES);
        // The paper's tied networks straight, as the loop below runs them (the same calls in
        // the same order, each layer's outputs where the loop would put them).
        match (self.shape, &self.tail[..]) {
            (Shape::Rpn, [a, b]) if start == 0 => {
                if let (Some(ta), Some(tb)) = (&a.tied, &b.mirror) {
                    tied(s, ta, 16, 8, cur, next, true, live);
                    mirror_out(s, tb, 8, next, cur);
                    activate(s, b.activation, &mut cur[..COUNT * l]);
                    return &cur[..COUNT * l];
                }
            }
            (Shape::Rin, [a, b, c]) if start <= 1 => {
                if let (Some(ta), Some(tb)) = (&a.tied, &b.tied) {
                    if start == 0 {
                        tied(s, ta, 32, 8, cur, next, true, live);
                        std::mem::swap(&mut cur, &mut next);
                    }
                    tied(s, tb, 8, 4, cur, next, true, None);
                    dense(s, c, 8, 1, next, cur, false, None);
                    activate(s, Activation::Sigmoid, &mut cur[..l]);
                    return &cur[..l];
                }
            }
            _ => {}
        }
        for (k, layer) in self.tail.iter().enumerate().skip(start) {
            let relu = layer.activation == Activation::Relu;
            let live = if k == 0 && self.first == Activation::Relu {
                live
            } else {
                None
            };
            let (x, y) = (&mut cur[..], &mut next[..]);
            // The paper's layer sizes (tied, as the bundled model's, or plain, as the
            // authors' networks) with their sizes and activation spelled out, so that each
            // call is compiled for them (loops of known length, no checks of bounds, no
            // division); any other layer with its sizes read at run time.
            if let (Some(t), 16, false) = (&layer.mirror, layer.inputs, relu) {
                mirror_out(s, t, 8, x, y);
            } else if let (Some(t), false) = (&layer.mirror, relu) {
                mirror_out(s, t, t.half_in, x, y);
            } else {
                match (&layer.tied, layer.inputs, layer.outputs, relu) {
                    (Some(t), 32, 16, true) => tied(s, t, 16, 8, x, y, true, live),
                    (Some(t), 64, 16, true) => tied(s, t, 32, 8, x, y, true, live),
                    (Some(t), 16, 8, true) => tied(s, t, 8, 4, x, y, true, live),
                    (Some(t), _, _, _) => tied(s, t, t.half_in, t.half_out, x, y, relu, live),
                    (None, 32, 16, true) => dense(s, layer, 32, 16, x, y, true, live),
                    (None, 64, 16, true) => dense(s, layer, 64, 16, x, y, true, live),
                    (None, 16, 8, true) => dense(s, layer, 16, 8, x, y, true, live),
                    (None, 16, 6, false) => dense(s, layer, 16, 6, x, y, false, live),
                    (None, 8, 1, false) => dense(s, layer, 8, 1, x, y, false, live),
                    (None, i, o, _) => dense(s, layer, i, o, x, y, relu, live),
                }
            }
            if !relu {
                activate(s, layer.activation, &mut next[..layer.outputs * l]);
            }
            std::mem::swap(&mut cur, &mut next);
        }
        &cur[..self.outputs * l]
    }
}

/// The units of a block's first layer, written by ReLU, that are above zero in some lane:
/// bit `u` for unit `u` (`None` when not known: a layer wider than 64, or not ReLU).
pub(super) type Live = Option<u64>;

/// `y = W x + b` for a block of lanes (`x`: `[input][lane]`, `y`: `[padded output][lane]`),
/// with `relu`, `max(y, 0)` as each is stored (the same operation [`activate`] does after).
///
/// Given `live` (the inputs are a ReLU's outputs, and the bits of those above zero in some
/// lane) and `relu`, the inputs zero in every lane are passed over: their multiply-adds add
/// `w * +0 = ±0` (the weights are finite), which leaves each sum as it is but for the sign
/// of a zero sum, and the output's ReLU makes that `+0` either way. So the outputs are the
/// same bits. After RIN's first layer about half of a block's units are zero in every lane.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn dense<S: Simd>(
    s: S,
    layer: &Layer,
    inputs: usize,
    outputs: usize,
    x: &[f32],
    y: &mut [f32],
    relu: bool,
    live: Live,
) {
    let l = S::LANES;
    // `inputs` and `outputs` are the layer's (given apart so that a caller can give them as
    // constants, for which this is compiled).
    debug_assert!(inputs == layer.inputs && outputs == layer.outputs);
    let padded = outputs.div_ceil(OUT_BLOCK) * OUT_BLOCK;
    let (x, y) = (&x[..inputs * l], &mut y[..padded * l]);
    let packed = &layer.packed[..padded * inputs];
    let bias = &layer.bias[..padded];
    if let Some(live) = live.filter(|_| relu && outputs > 1 && inputs <= 64) {
        // Only where a quarter of the inputs or more are passed over: below that, the
        // list of live inputs and the loop over it, whose end the branch predictor misses,
        // cost about what they save (pairs that share no box, as the pair APIs are asked).
        if live.count_ones() as usize * 4 <= inputs * 3 {
            sparse(s, packed, bias, inputs, x, y, live);
            return;
        }
    }
    if outputs == 1 {
        // One output (RIN's last layer): its accumulator alone, with the same multiply-adds
        // in the same order as the first of a block's (the padding rows of `y` are not read).
        let mut acc = s.splat(bias[0]);
        // By index, as the loops below (see `tied`).
        for k in 0..inputs {
            acc = s.madd(s.splat(packed[k * OUT_BLOCK]), s.load(&x[k * l..]), acc);
        }
        s.store(if relu { s.max(acc, s.splat(0.0)) } else { acc }, y);
        return;
    }
    for b in 0..padded / OUT_BLOCK {
        let wb = &packed[b * inputs * OUT_BLOCK..(b + 1) * inputs * OUT_BLOCK];
        let bb = &bias[b * OUT_BLOCK..(b + 1) * OUT_BLOCK];
        let yb = &mut y[b * OUT_BLOCK * l..(b + 1) * OUT_BLOCK * l];
        let mut acc = biases(s, bb);
        for k in 0..inputs {
            let wk = &wb[k * OUT_BLOCK..(k + 1) * OUT_BLOCK];
            let xv = s.load(&x[k * l..]);
            for (a, w) in acc.iter_mut().zip(wk) {
                *a = s.madd(s.splat(*w), xv, *a);
            }
        }
        for (q, a) in acc.iter().enumerate() {
            s.store(
                if relu { s.max(*a, s.splat(0.0)) } else { *a },
                &mut yb[q * l..],
            );
        }
    }
}

/// Applies an activation to values stored `[unit][lane]`.
#[inline(always)]
pub(super) fn activate<S: Simd>(s: S, act: Activation, v: &mut [f32]) {
    let l = S::LANES;
    match act {
        Activation::Identity => {}
        Activation::Relu => {
            for row in v.chunks_exact_mut(l) {
                s.store(s.max(s.load(row), s.splat(0.0)), row);
            }
        }
        Activation::Sigmoid => {
            let one = s.splat(1.0);
            for row in v.chunks_exact_mut(l) {
                let e = exp(s, s.sub(s.splat(0.0), s.load(row)));
                s.store(s.div(one, s.add(one, e)), row);
            }
        }
        Activation::Softmax => {
            let mut m = s.splat(f32::NEG_INFINITY);
            for row in v.chunks_exact(l) {
                m = s.max(s.load(row), m);
            }
            let mut sum = s.splat(0.0);
            for row in v.chunks_exact_mut(l) {
                let e = exp(s, s.sub(s.load(row), m));
                sum = s.add(sum, e);
                s.store(e, row);
            }
            let inv = s.div(s.splat(1.0), sum);
            for row in v.chunks_exact_mut(l) {
                s.store(s.mul(s.load(row), inv), row);
            }
        }
    }
}

/// A block's accumulators, each set to its output's bias. Written out (no `array::from_fn`:
/// its closure may not be inlined, nor then the intrinsic in it; a loop over the array makes
/// the portable path's worse).
#[inline(always)]
fn biases<S: Simd>(s: S, bb: &[f32]) -> [S::V; OUT_BLOCK] {
    [
        s.splat(bb[0]),
        s.splat(bb[1]),
        s.splat(bb[2]),
        s.splat(bb[3]),
        s.splat(bb[4]),
        s.splat(bb[5]),
        s.splat(bb[6]),
        s.splat(bb[7]),
    ]
}

/// [`dense`] over the live inputs alone (bit `k` of `live` for input `k`), with ReLU, on the
/// layer's `packed` weights and `bias` (`inputs` of them).
#[inline(always)]
fn sparse<S: Simd>(
    s: S,
    packed: &[f32],
    bias: &[f32],
    inputs: usize,
    x: &[f32],
    y: &mut [f32],
    live: u64,
) {
    let l = S::LANES;
    // The live inputs in order (as the dense loop takes every input), below `inputs`.
    let mut order = [0u8; 64];
    let mut count = 0;
    let mut m = live & u64::MAX.checked_shr(64 - inputs as u32).unwrap_or(0);
    while m != 0 {
        order[count] = m.trailing_zeros() as u8;
        count += 1;
        m &= m - 1;
    }
    let order = &order[..count];
    let x = &x[..inputs * l];
    let zero = s.splat(0.0);
    for b in 0..bias.len() / OUT_BLOCK {
        let wb = &packed[b * inputs * OUT_BLOCK..(b + 1) * inputs * OUT_BLOCK];
        let bb = &bias[b * OUT_BLOCK..(b + 1) * OUT_BLOCK];
        let yb = &mut y[b * OUT_BLOCK * l..(b + 1) * OUT_BLOCK * l];
        let mut acc = biases(s, bb);
        for &k in order {
            let k = usize::from(k);
            // SAFETY: k < `layer.inputs` (masked above), `x` holds `inputs * l` values and
            // `wb` `inputs * OUT_BLOCK`. (With checked slicing here the compiler moved every
            // accumulator between registers at each input.)
            let (xk, wk) = unsafe {
                (
                    x.get_unchecked(k * l..(k + 1) * l),
                    wb.get_unchecked(k * OUT_BLOCK..(k + 1) * OUT_BLOCK),
                )
            };
            let xv = s.load(xk);
            for (a, w) in acc.iter_mut().zip(wk) {
                *a = s.madd(s.splat(*w), xv, *a);
            }
        }
        for (q, a) in acc.iter().enumerate() {
            s.store(s.max(*a, zero), &mut yb[q * l..]);
        }
    }
}
