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
    gt_mask
);

/// Lanes of `a` greater than those of `b` (ordered: false for NaN), as bits.
///
/// # Safety
/// The CPU must have AVX (as an [`Avx2`] token shows).
#[inline(always)]
unsafe fn gt_mask(a: __m256, b: __m256) -> u32 {
    _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(a, b)) as u32
}
