//! Mirror-tied layers ([`Tied`]), computed on their inputs' sums and differences with half the
//! multiply-adds of the plain layer; [`super::net`] runs them where a model's layers are tied.

use super::net::Live;
use super::simd::Simd;
use super::OUT_BLOCK;

/// Output pairs of a [`Tied`] layer computed together: 4 sums and 4 differences, the eight
/// accumulators of [`OUT_BLOCK`].
const PAIRS: usize = OUT_BLOCK / 2;

/// A mirror-tied dense layer: weights `[[A, B], [B, A]]` and bias `[c, c]` (each half of the
/// inputs and of the outputs `h` and `m` units), as `refexp train --mirror` makes every hidden
/// layer (the bundled model's; docs/training.md). With the inputs' halves `x1`, `x2` as
/// their sums `s = x1 + x2` and differences `d = x1 - x2`, and `P = (A + B) / 2`,
/// `M = (A - B) / 2`, the outputs are `P s + M d + c` and `P s - M d + c`: half the
/// multiply-adds of the plain layer. Its numbers differ from the plain layer's by rounding
/// only (within 1e-6 at the networks' outputs; tested), and a mirrored pair (`x1`, `x2`
/// swapped) gives its outputs swapped, bit for bit.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Tied {
    /// `h`: half of the inputs.
    pub(super) half_in: usize,
    /// `m`: half of the outputs.
    pub(super) half_out: usize,
    /// Per group of [`PAIRS`] output pairs (`m` padded with zeros), per input pair `k`:
    /// the group's rows of `P`, then of `M`, at column `k`.
    pub(super) packed: Vec<f32>,
    /// `c` per group, padded with zeros.
    pub(super) bias: Vec<f32>,
    /// Per input pair `k`: column `k` of `P` (`m` values), then of `M`; the layout of
    /// [`super::by_pair`], which holds a pair's outputs in one vector.
    pub(super) cols: Vec<f32>,
}

impl Tied {
    /// The tied form of layer `l`, when its weights and bias are tied (bit for bit) and every
    /// `P` and `M` is finite (weights near float32's largest could overflow in them: such a
    /// layer runs plain).
    pub(super) fn of(l: &crate::nets::mlp::Dense) -> Option<Tied> {
        let (inputs, outputs) = (l.inputs(), l.outputs());
        if inputs % 2 != 0 || outputs % 2 != 0 || inputs == 0 || outputs == 0 {
            return None;
        }
        let (h, m) = (inputs / 2, outputs / 2);
        let w = |o: usize, k: usize| l.column(k)[o];
        let same = |a: f32, b: f32| a.to_bits() == b.to_bits();
        let tied = (0..m).all(|o| {
            same(l.bias()[o], l.bias()[o + m])
                && (0..h).all(|k| same(w(o, k), w(o + m, k + h)) && same(w(o, k + h), w(o + m, k)))
        });
        if !tied {
            return None;
        }
        let groups = m.div_ceil(PAIRS);
        let mut packed = vec![0.0; groups * h * OUT_BLOCK];
        let mut bias = vec![0.0; groups * PAIRS];
        let mut cols = vec![0.0; 2 * h * m];
        for g in 0..groups {
            for q in 0..PAIRS {
                let o = g * PAIRS + q;
                if o >= m {
                    continue;
                }
                bias[o] = l.bias()[o];
                for k in 0..h {
                    let at = (g * h + k) * OUT_BLOCK;
                    let (a, b) = (w(o, k), w(o, k + h));
                    packed[at + q] = (a + b) * 0.5;
                    packed[at + PAIRS + q] = (a - b) * 0.5;
                    cols[2 * m * k + o] = (a + b) * 0.5;
                    cols[2 * m * k + m + o] = (a - b) * 0.5;
                }
            }
        }
        if !packed.iter().all(|v: &f32| v.is_finite()) {
            return None;
        }
        Some(Tied {
            half_in: h,
            half_out: m,
            packed,
            bias,
            cols,
        })
    }
}

/// A [`Tied`] layer on a block of lanes (`x`: `[input][lane]`, overwritten by its sums and
/// differences; `y`: `[output][lane]`), with `relu` as in [`dense`]. Given `live` (as
/// [`dense`] takes it), the input pairs zero in every lane (both halves) are passed over:
/// their sum and difference are `+0`, which changes no output's bits (as in [`dense`]).
///
/// [`dense`]: super::net::dense
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn tied<S: Simd>(
    s: S,
    t: &Tied,
    h: usize,
    m: usize,
    x: &mut [f32],
    y: &mut [f32],
    relu: bool,
    live: Live,
) {
    let l = S::LANES;
    // `h` and `m` are the layer's (given apart so that a caller can give them as constants,
    // for which this is compiled).
    debug_assert!(h == t.half_in && m == t.half_out && h > 0);
    let groups = m.div_ceil(PAIRS);
    let (packed, bias) = (
        &t.packed[..groups * h * OUT_BLOCK],
        &t.bias[..groups * PAIRS],
    );
    let y = &mut y[..2 * m * l];
    let (x1, x2) = x[..2 * h * l].split_at_mut(h * l);
    // Loops by index here and below: in the largest kernels the compiler called each zip of
    // two `chunks_exact` out of line, with two integer divisions, once per loop.
    for k in 0..h {
        let (a, b) = (&mut x1[k * l..(k + 1) * l], &mut x2[k * l..(k + 1) * l]);
        let (va, vb) = (s.load(a), s.load(b));
        s.store(s.add(va, vb), a);
        s.store(s.sub(va, vb), b);
    }
    // The input pairs zero in every lane (both halves) are left out where that pays (as
    // in `dense`: a quarter of them or more).
    let all = u64::MAX >> (64 - h.min(64));
    let pairs = live
        .filter(|_| relu && h <= 32)
        .map(|live| (live | live >> h) & all)
        .filter(|p| p.count_ones() as usize * 4 <= h * 3);
    let mut order = [0u8; 32];
    let mut count = 0;
    if let Some(mut rest) = pairs {
        while rest != 0 {
            order[count] = rest.trailing_zeros() as u8;
            count += 1;
            rest &= rest - 1;
        }
    }
    let order = &order[..count];
    let (x1, x2) = (&*x1, &*x2);
    let zero = s.splat(0.0);
    let out = |v: S::V| if relu { s.max(v, zero) } else { v };
    for g in 0..groups {
        let wg = &packed[g * h * OUT_BLOCK..(g + 1) * h * OUT_BLOCK];
        let bg = &bias[g * PAIRS..(g + 1) * PAIRS];
        let mut u = [
            s.splat(bg[0]),
            s.splat(bg[1]),
            s.splat(bg[2]),
            s.splat(bg[3]),
        ];
        let mut v = [zero; PAIRS];
        if pairs.is_some() {
            for &k in order {
                let k = usize::from(k);
                // SAFETY: k < h (the bits were masked to h), `x1` and `x2` hold `h * l`
                // values each and `wg` `h * OUT_BLOCK`. (Checked slicing here makes the
                // compiler move the accumulators between registers at each input.)
                let (sk, dk, wk) = unsafe {
                    (
                        x1.get_unchecked(k * l..(k + 1) * l),
                        x2.get_unchecked(k * l..(k + 1) * l),
                        wg.get_unchecked(k * OUT_BLOCK..(k + 1) * OUT_BLOCK),
                    )
                };
                tied_step(s, wk, sk, dk, &mut u, &mut v);
            }
        } else {
            for k in 0..h {
                let wk = &wg[k * OUT_BLOCK..(k + 1) * OUT_BLOCK];
                let (sk, dk) = (&x1[k * l..(k + 1) * l], &x2[k * l..(k + 1) * l]);
                tied_step(s, wk, sk, dk, &mut u, &mut v);
            }
        }
        for q in 0..PAIRS {
            let o = g * PAIRS + q;
            if o < m {
                s.store(out(s.add(u[q], v[q])), &mut y[o * l..]);
                s.store(out(s.sub(u[q], v[q])), &mut y[(o + m) * l..]);
            }
        }
    }
}

/// One input pair of a [`Tied`] group: its sum `sk` into the `P` accumulators `u`, its
/// difference `dk` into the `M` ones `v`.
#[inline(always)]
fn tied_step<S: Simd>(
    s: S,
    wk: &[f32],
    sk: &[f32],
    dk: &[f32],
    u: &mut [S::V; PAIRS],
    v: &mut [S::V; PAIRS],
) {
    let (sv, dv) = (s.load(sk), s.load(dk));
    for q in 0..PAIRS {
        u[q] = s.madd(s.splat(wk[q]), sv, u[q]);
        v[q] = s.madd(s.splat(wk[PAIRS + q]), dv, v[q]);
    }
}
