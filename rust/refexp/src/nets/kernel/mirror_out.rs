//! RPN's output layer where `refexp train --mirror` has tied it ([`MirrorOut`]): on the sums
//! and differences of its inputs' halves, with 48 of the plain layer's 96 multiply-adds per
//! lane (128 with its outputs padded to a block).

use super::simd::Simd;
use crate::relation::COUNT;

/// A layer of [`COUNT`] outputs over two mirrored halves of inputs, tied as mirroring ties
/// the relations: outputs 0 and 1 (right of, left of) swap when the halves do, with weights
/// `[a, b]` and `[b, a]` and one bias; every other output is its own mirror image, with
/// weights `[c, c]`. On the halves' sums `s` and differences `d`, outputs 0 and 1 are
/// `P s + M d + bias` and `P s - M d + bias` (`P = (a + b) / 2`, `M = (a - b) / 2`), and
/// each other one `c s + bias`. Its numbers differ from the plain layer's by rounding only,
/// and swapped halves give outputs 0 and 1 swapped, bit for bit.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct MirrorOut {
    /// Half of the inputs.
    pub(super) half_in: usize,
    /// Per input pair `k`: `P[k]`, `M[k]`, then `c[k]` of outputs 2.. in order.
    cols: Vec<f32>,
    /// The outputs' biases.
    bias: [f32; COUNT],
}

impl MirrorOut {
    /// The tied form of layer `l`, when its weights and bias are tied so (bit for bit) and
    /// every `P` and `M` is finite.
    pub(super) fn of(l: &crate::nets::mlp::Dense) -> Option<MirrorOut> {
        let inputs = l.inputs();
        if l.outputs() != COUNT || !inputs.is_multiple_of(2) || inputs == 0 {
            return None;
        }
        let h = inputs / 2;
        let w = |o: usize, k: usize| l.column(k)[o];
        let same = |a: f32, b: f32| a.to_bits() == b.to_bits();
        let b = l.bias();
        let tied = same(b[0], b[1])
            && (0..h).all(|k| {
                same(w(1, k), w(0, k + h))
                    && same(w(1, k + h), w(0, k))
                    && (2..COUNT).all(|o| same(w(o, k), w(o, k + h)))
            });
        if !tied {
            return None;
        }
        let mut cols = Vec::with_capacity(h * COUNT);
        for k in 0..h {
            let (a, b) = (w(0, k), w(0, k + h));
            cols.extend([(a + b) * 0.5, (a - b) * 0.5]);
            cols.extend((2..COUNT).map(|o| w(o, k)));
        }
        if !cols.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut bias = [0.0; COUNT];
        bias.copy_from_slice(&b[..COUNT]);
        Some(MirrorOut {
            half_in: h,
            cols,
            bias,
        })
    }
}

/// A [`MirrorOut`] layer on a block of lanes (`x`: `[input][lane]`; `y`: `[output][lane]`,
/// the first [`COUNT`] rows written). `h` is its half of the inputs (given apart so that a
/// caller can give it as a constant).
#[inline(always)]
pub(super) fn mirror_out<S: Simd>(s: S, t: &MirrorOut, h: usize, x: &[f32], y: &mut [f32]) {
    let l = S::LANES;
    debug_assert!(h == t.half_in && h > 0);
    let (x1, x2) = x[..2 * h * l].split_at(h * l);
    let cols = &t.cols[..h * COUNT];
    // `u[0]`: P s, `v`: M d, `u[o - 1]`: output o's c s (o >= 2).
    let mut u = [s.splat(0.0); COUNT - 1];
    u[0] = s.splat(t.bias[0]);
    for (o, uo) in u.iter_mut().enumerate().skip(1) {
        *uo = s.splat(t.bias[o + 1]);
    }
    let mut v = s.splat(0.0);
    // By index: a zip of `chunks_exact`s here was called out of line (see `tied`).
    for k in 0..h {
        let c = &cols[k * COUNT..(k + 1) * COUNT];
        let (a, b) = (s.load(&x1[k * l..]), s.load(&x2[k * l..]));
        let (sk, dk) = (s.add(a, b), s.sub(a, b));
        u[0] = s.madd(s.splat(c[0]), sk, u[0]);
        v = s.madd(s.splat(c[1]), dk, v);
        for (o, uo) in u.iter_mut().enumerate().skip(1) {
            *uo = s.madd(s.splat(c[o + 1]), sk, *uo);
        }
    }
    let y = &mut y[..COUNT * l];
    s.store(s.add(u[0], v), &mut y[..l]);
    s.store(s.sub(u[0], v), &mut y[l..2 * l]);
    for (o, uo) in u.iter().enumerate().skip(1) {
        s.store(*uo, &mut y[(o + 1) * l..]);
    }
}
