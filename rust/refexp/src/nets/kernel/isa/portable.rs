//! The portable path: any CPU.

use super::super::simd::{pow2_bits, store_transposed_lanes, Simd};

/// Any CPU: eight lanes as an array (the compiler vectorises what it can).
#[derive(Clone, Copy)]
pub(in crate::nets::kernel) struct Portable;

pub(in crate::nets::kernel) type Arr = [f32; 8];

impl Simd for Portable {
    const LANES: usize = 8;
    type V = Arr;
    #[inline(always)]
    fn splat(self, x: f32) -> Arr {
        [x; 8]
    }
    #[inline(always)]
    fn load(self, s: &[f32]) -> Arr {
        let mut a = [0.0; 8];
        a.copy_from_slice(&s[..8]);
        a
    }
    #[inline(always)]
    fn store(self, v: Arr, s: &mut [f32]) {
        s[..8].copy_from_slice(&v);
    }
    #[inline(always)]
    fn add(self, a: Arr, b: Arr) -> Arr {
        std::array::from_fn(|l| a[l] + b[l])
    }
    #[inline(always)]
    fn sub(self, a: Arr, b: Arr) -> Arr {
        std::array::from_fn(|l| a[l] - b[l])
    }
    #[inline(always)]
    fn mul(self, a: Arr, b: Arr) -> Arr {
        std::array::from_fn(|l| a[l] * b[l])
    }
    #[inline(always)]
    fn div(self, a: Arr, b: Arr) -> Arr {
        std::array::from_fn(|l| a[l] / b[l])
    }
    #[inline(always)]
    fn madd(self, a: Arr, b: Arr, c: Arr) -> Arr {
        std::array::from_fn(|l| a[l] * b[l] + c[l])
    }
    #[inline(always)]
    fn max(self, a: Arr, b: Arr) -> Arr {
        std::array::from_fn(|l| if a[l] > b[l] { a[l] } else { b[l] })
    }
    #[inline(always)]
    fn min(self, a: Arr, b: Arr) -> Arr {
        std::array::from_fn(|l| if a[l] < b[l] { a[l] } else { b[l] })
    }
    #[inline(always)]
    fn pow2_of_rounded(self, t: Arr) -> Arr {
        std::array::from_fn(|l| pow2_bits(t[l]))
    }
    #[inline(always)]
    fn madd1(self, a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
    #[inline(always)]
    fn gt_mask(self, a: Arr, b: Arr) -> u32 {
        (0..8).fold(0, |m, l| m | (u32::from(a[l] > b[l]) << l))
    }
    #[inline(always)]
    fn store_transposed(self, rows: &[Arr], out: &mut [f32], stride: usize) {
        store_transposed_lanes(self, rows, out, stride)
    }
}
