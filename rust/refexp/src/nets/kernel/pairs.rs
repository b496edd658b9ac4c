//! RPN and RIN on arbitrary pairs of boxes (the pair APIs: `Model.presence`,
//! `Model.informativeness`), block by block through the same layers as [`super::body`]'s.

use super::body::fill_pairs;
use super::*;

/// Target parts (row per pair, bias `which(k)`) and reference parts for arbitrary pairs.
#[inline(always)]
fn pair_parts<S: Simd>(
    s: S,
    net: &Net,
    targets: &[BoxXywh],
    references: &[BoxXywh],
    which: impl Fn(usize) -> usize,
) -> (Vec<f32>, Vec<f32>) {
    let wd = net.width;
    let mut t = vec![0.0; targets.len() * wd];
    let mut r = vec![0.0; references.len() * wd];
    for (k, bx) in targets.iter().enumerate() {
        net.target_with(s, bx, which(k), &mut t[k * wd..(k + 1) * wd]);
    }
    for (k, bx) in references.iter().enumerate() {
        net.reference_with(s, bx, &mut r[k * wd..(k + 1) * wd]);
    }
    (t, r)
}

#[inline(always)]
fn run_pairs<S: Simd>(
    s: S,
    net: &Net,
    count: usize,
    t: &[f32],
    r: &[f32],
    mut emit: impl FnMut(usize, &[f32], usize),
) {
    let lanes = S::LANES;
    let mut scratch = vec![0.0; net.scratch_len()];
    let mut k0 = 0;
    while k0 < count {
        let used = (count - k0).min(lanes);
        let idx: [usize; MAX_LANES] = std::array::from_fn(|l| k0 + if l < used { l } else { 0 });
        let relu = net.first_is_relu();
        let live = fill_pairs(
            s,
            &mut scratch[..net.width * lanes],
            relu,
            net.width,
            &idx,
            t,
            &idx,
            r,
        );
        let y = net.eval(s, &mut scratch, relu, live);
        for l in 0..used {
            emit(k0 + l, y, l);
        }
        k0 += used;
    }
}

#[inline(always)]
pub fn presence_pairs<S: Simd>(
    s: S,
    e: &Engine,
    targets: &[BoxXywh],
    references: &[BoxXywh],
    out: &mut [[f32; COUNT]],
) {
    let count = targets.len().min(references.len()).min(out.len());
    let (t, r) = pair_parts(s, &e.rpn, &targets[..count], &references[..count], |_| 0);
    let lanes = S::LANES;
    run_pairs(s, &e.rpn, count, &t, &r, |k, y, l| {
        for (o, v) in out[k].iter_mut().enumerate() {
            *v = y[o * lanes + l];
        }
    });
}

#[inline(always)]
pub fn informativeness_pairs<S: Simd>(
    s: S,
    e: &Engine,
    targets: &[BoxXywh],
    references: &[BoxXywh],
    rels: &[Relation],
    out: &mut [f32],
) {
    let count = targets
        .len()
        .min(references.len())
        .min(rels.len())
        .min(out.len());
    let (t, r) = pair_parts(s, &e.rin, &targets[..count], &references[..count], |k| {
        rels[k].index()
    });
    run_pairs(s, &e.rin, count, &t, &r, |k, y, l| out[k] = y[l]);
}
