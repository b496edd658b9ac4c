//! The AVX-512F path: 16 lanes.

use std::arch::x86_64::*;

use super::super::simd::{store_transposed_lanes, Simd, MAGIC};
use super::super::Isa;
use super::x86::simd_impl;

#[derive(Clone, Copy)]
pub(in crate::nets::kernel) struct Avx512(());

impl Avx512 {
    pub(in crate::nets::kernel) fn new() -> Option<Avx512> {
        Isa::Avx512.supported().then_some(Avx512(()))
    }
}

simd_impl!(
    Avx512,
    16,
    __m512,
    __m512i,
    _mm512_set1_ps,
    _mm512_loadu_ps,
    _mm512_storeu_ps,
    _mm512_add_ps,
    _mm512_sub_ps,
    _mm512_mul_ps,
    _mm512_div_ps,
    _mm512_fmadd_ps,
    _mm512_max_ps,
    _mm512_min_ps,
    _mm512_castps_si512,
    _mm512_castsi512_ps,
    _mm512_sub_epi32,
    _mm512_add_epi32,
    _mm512_set1_epi32,
    _mm512_slli_epi32,
    gt_mask,
    store_transposed_lanes
);

/// Lanes of `a` greater than those of `b` (ordered: false for NaN), as bits.
///
/// # Safety
/// The CPU must have AVX-512F (as an [`Avx512`] token shows).
#[inline(always)]
unsafe fn gt_mask(a: __m512, b: __m512) -> u32 {
    _mm512_cmp_ps_mask::<_CMP_GT_OQ>(a, b) as u32
}
