//! RIN's first two layers pair by pair, where the second is mirror-tied with 8 output pairs
//! (the bundled model's 64 -> 16) on a path of 8 lanes.
//!
//! A block of RIN's candidates pairs a subject's relation row `T` with any reference's row
//! `R`, so its first layer `relu(T + R)` comes out a pair at a time, units across the vector.
//! [`super::body`]'s general way writes those sums transposed, `[unit][lane]`, for the layers
//! after. Here the pair keeps its units across the vector through the tied layer instead:
//! column `k` of `P` (8 outputs) times the pair's sum `s[k]`, and of `M` times `d[k]`, one
//! multiply-add each. Only the layer's 16 outputs are transposed, not the 64 sums.
//!
//! Each output gets the same operations in the same order as in [`super::tied`] (its bias,
//! then `P[o][k] * s[k]` for `k` in order; `M[o][k] * d[k]` from zero; then their sum and
//! difference through the ReLU), so the numbers are the same bits. A block's pairs are
//! computed four at a time, only as far as the group of its last candidate; the input pairs
//! zero in all four pairs of a group are passed over, as [`super::tied`] passes over those
//! zero in a whole block.

use super::net::Net;
use super::simd::Simd;
use super::MAX_LANES;

/// Pairs whose tied layer is computed together: 8 accumulators (4 of `P`, 4 of `M`).
const GROUP: usize = 4;
/// The tied layer's output pairs this is for: one vector of an 8-lane path.
const OUTS: usize = 8;

/// Whether [`first_two`] computes `net`'s first two layers on a path of `lanes` lanes: the
/// first layer ReLU, the second mirror-tied with ReLU, 8 output pairs, and at most 64 input
/// pairs, whole vectors of them.
pub(super) fn applies(net: &Net, lanes: usize) -> bool {
    let Some(layer) = net.tail.first() else {
        return false;
    };
    let relu = crate::nets::mlp::Activation::Relu;
    layer.tied.as_ref().is_some_and(|t| {
        lanes == OUTS
            && net.first == relu
            && layer.activation == relu
            && t.half_out == OUTS
            && 2 * t.half_in == net.width
            && t.half_in <= 64
            && t.half_in.is_multiple_of(lanes)
    })
}

/// The first two layers for pairs `t_rows[t_idx[l]] + r_rows[r_idx[l]]` (rows of `net.width`
/// values) for lanes `l < used`, written into `scratch` as `[output][lane]` for
/// [`Net::eval_after`] (other lanes zero; the pairs' sums and differences are kept in
/// `scratch` past the outputs while they are needed). `h` is the tied layer's half of the
/// inputs (given apart so that a caller can give it as a constant). Only where [`applies`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn first_two<S: Simd>(
    s: S,
    net: &Net,
    h: usize,
    scratch: &mut [f32],
    t_idx: &[usize; MAX_LANES],
    t_rows: &[f32],
    r_idx: &[usize; MAX_LANES],
    r_rows: &[f32],
    used: usize,
) {
    let Some(t) = net.tail.first().and_then(|l| l.tied.as_ref()) else {
        return;
    };
    let (l, width) = (S::LANES, 2 * h);
    debug_assert!(l == OUTS && t.half_in == h && h.is_multiple_of(l));
    let cols = &t.cols[..2 * OUTS * h];
    let bias = s.load(&t.bias[..OUTS]);
    let zero = s.splat(0.0);
    let mut sums = [zero; MAX_LANES];
    let mut diffs = [zero; MAX_LANES];
    let (out, rest) = scratch.split_at_mut(2 * OUTS * l);
    let sd = &mut rest[..GROUP * width];
    for g0 in (0..used.min(l)).step_by(GROUP) {
        // Each pair's first layer, units across the vector, as its sums and differences.
        // Bit k: input pair k is above zero in some pair of the group (either half).
        let mut live = 0u64;
        for (q, row) in sd.chunks_exact_mut(width).enumerate() {
            let lane = g0 + q;
            let (ti, ri) = (t_idx[lane] * width, r_idx[lane] * width);
            let (tr, rr) = (&t_rows[ti..ti + width], &r_rows[ri..ri + width]);
            for k in (0..h).step_by(l) {
                let a = s.max(s.add(s.load(&tr[k..]), s.load(&rr[k..])), zero);
                let b = s.max(s.add(s.load(&tr[h + k..]), s.load(&rr[h + k..])), zero);
                live |= u64::from(s.gt_mask(s.max(a, b), zero)) << k;
                s.store(s.add(a, b), &mut row[k..]);
                s.store(s.sub(a, b), &mut row[h + k..]);
            }
        }
        let mut u = [bias; GROUP];
        let mut v = [zero; GROUP];
        let sd = &*sd;
        if live.count_ones() as usize * 4 <= h * 3 {
            // A quarter of the input pairs or more zero in the whole group: those are passed
            // over (their multiply-adds would add `+-0`, which changes no output after the
            // ReLU, as in `tied`).
            while live != 0 {
                let k = live.trailing_zeros() as usize;
                live &= live - 1;
                step(s, &cols[2 * OUTS * k..], sd, width, h, k, &mut u, &mut v);
            }
        } else {
            for (k, ck) in cols.chunks_exact(2 * OUTS).enumerate() {
                step(s, ck, sd, width, h, k, &mut u, &mut v);
            }
        }
        for q in 0..GROUP {
            sums[g0 + q] = s.max(s.add(u[q], v[q]), zero);
            diffs[g0 + q] = s.max(s.sub(u[q], v[q]), zero);
        }
    }
    let (lo, hi) = out.split_at_mut(OUTS * l);
    s.store_transposed(&sums[..l], lo, l);
    s.store_transposed(&diffs[..l], hi, l);
}

/// Input pair `k` of a group's tied layer: column `k` of `P` (`ck`) times each pair's sum,
/// into `u`, and of `M` times its difference, into `v`. (A function, not a closure: a
/// closure would be compiled apart from the path's target features.)
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn step<S: Simd>(
    s: S,
    ck: &[f32],
    sd: &[f32],
    width: usize,
    h: usize,
    k: usize,
    u: &mut [S::V; GROUP],
    v: &mut [S::V; GROUP],
) {
    let (pk, mk) = (s.load(ck), s.load(&ck[OUTS..]));
    for q in 0..GROUP {
        u[q] = s.madd(pk, s.splat(sd[q * width + k]), u[q]);
        v[q] = s.madd(mk, s.splat(sd[q * width + h + k]), v[q]);
    }
}
