//! The AVX2 + FMA path: 8 lanes.

use std::arch::x86_64::*;

use super::super::simd::{Simd, MAGIC};
use super::super::Isa;
use super::x86::simd_impl;

#[derive(Clone, Copy)]
pub(in crate::nets::kernel) struct Avx2(());

impl Avx2 {
    pub(in crate::nets::kernel) fn new() -> Option<Avx2> {
        Isa::Avx2.supported().then_some(Avx2(()))
    }
}

simd_impl!(
    Avx2,
    8,
    __m256,
    __m256i,
    _mm256_set1_ps,
    _mm256_loadu_ps,
    _mm256_storeu_ps,
    _mm256_add_ps,
    _mm256_sub_ps,
    _mm256_mul_ps,
    _mm256_div_ps,
    _mm256_fmadd_ps,
    _mm256_max_ps,
    _mm256_min_ps,
    _mm256_castps_si256,
    _mm256_castsi256_ps,
    _mm256_sub_epi32,
    _mm256_add_epi32,
    _mm256_set1_epi32,
    _mm256_slli_epi32,
    gt_mask,
    store_transposed
);

/// Lanes of `a` greater than those of `b` (ordered: false for NaN), as bits.
///
/// # Safety
/// The CPU must have AVX (as an [`Avx2`] token shows).
#[inline(always)]
unsafe fn gt_mask(a: __m256, b: __m256) -> u32 {
    _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(a, b)) as u32
}

/// Eight rows of eight lanes written transposed (`out[u * stride + l]` = lane `u` of
/// `rows[l]`) by the shuffle network: unpack pairs, shuffle quads, swap halves.
#[inline(always)]
fn store_transposed(_: Avx2, rows: &[__m256], out: &mut [f32], stride: usize) {
    let r: [__m256; 8] = std::array::from_fn(|l| rows[l]);
    let out = &mut out[..7 * stride + 8];
    // SAFETY: an `Avx2` token exists only where the CPU has AVX2; the stores go through
    // the eight slices of eight floats checked above.
    unsafe {
        let t0 = _mm256_unpacklo_ps(r[0], r[1]);
        let t1 = _mm256_unpackhi_ps(r[0], r[1]);
        let t2 = _mm256_unpacklo_ps(r[2], r[3]);
        let t3 = _mm256_unpackhi_ps(r[2], r[3]);
        let t4 = _mm256_unpacklo_ps(r[4], r[5]);
        let t5 = _mm256_unpackhi_ps(r[4], r[5]);
        let t6 = _mm256_unpacklo_ps(r[6], r[7]);
        let t7 = _mm256_unpackhi_ps(r[6], r[7]);
        let q0 = _mm256_shuffle_ps::<0x44>(t0, t2);
        let q1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
        let q2 = _mm256_shuffle_ps::<0x44>(t1, t3);
        let q3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
        let q4 = _mm256_shuffle_ps::<0x44>(t4, t6);
        let q5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
        let q6 = _mm256_shuffle_ps::<0x44>(t5, t7);
        let q7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
        let cols = [
            _mm256_permute2f128_ps::<0x20>(q0, q4),
            _mm256_permute2f128_ps::<0x20>(q1, q5),
            _mm256_permute2f128_ps::<0x20>(q2, q6),
            _mm256_permute2f128_ps::<0x20>(q3, q7),
            _mm256_permute2f128_ps::<0x31>(q0, q4),
            _mm256_permute2f128_ps::<0x31>(q1, q5),
            _mm256_permute2f128_ps::<0x31>(q2, q6),
            _mm256_permute2f128_ps::<0x31>(q3, q7),
        ];
        for (u, c) in cols.into_iter().enumerate() {
            let dst = &mut out[u * stride..u * stride + 8];
            _mm256_storeu_ps(dst.as_mut_ptr(), c);
        }
    }
}
