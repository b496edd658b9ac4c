//! AVX2 + FMA (8 lanes) and AVX-512F (16 lanes). The tokens are built only after the CPU
//! was checked, which is what makes the intrinsics below sound.

/// `impl Simd` for an x86 token from its intrinsics (one rounding in `madd`: FMA).
macro_rules! simd_impl {
    ($token:ty, $lanes:literal, $v:ty, $vi:ty, $set1:ident, $loadu:ident, $storeu:ident,
     $add:ident, $sub:ident, $mul:ident, $div:ident, $fmadd:ident, $max:ident, $min:ident,
     $cast_si:ident, $cast_ps:ident, $sub_i:ident, $add_i:ident, $set1_i:ident,
     $slli:ident, $gt_mask:ident, $transposed:path) => {
        // SAFETY (every block below): a token exists only when the CPU has the features
        // (see `new`), and loads and stores go through slices of at least `LANES` values.
        impl Simd for $token {
            const LANES: usize = $lanes;
            type V = $v;
            #[inline(always)]
            fn splat(self, x: f32) -> $v {
                unsafe { $set1(x) }
            }
            #[inline(always)]
            fn load(self, s: &[f32]) -> $v {
                let s = &s[..$lanes];
                unsafe { $loadu(s.as_ptr()) }
            }
            #[inline(always)]
            fn store(self, v: $v, s: &mut [f32]) {
                let s = &mut s[..$lanes];
                unsafe { $storeu(s.as_mut_ptr(), v) }
            }
            #[inline(always)]
            fn add(self, a: $v, b: $v) -> $v {
                unsafe { $add(a, b) }
            }
            #[inline(always)]
            fn sub(self, a: $v, b: $v) -> $v {
                unsafe { $sub(a, b) }
            }
            #[inline(always)]
            fn mul(self, a: $v, b: $v) -> $v {
                unsafe { $mul(a, b) }
            }
            #[inline(always)]
            fn div(self, a: $v, b: $v) -> $v {
                unsafe { $div(a, b) }
            }
            #[inline(always)]
            fn madd(self, a: $v, b: $v, c: $v) -> $v {
                unsafe { $fmadd(a, b, c) }
            }
            #[inline(always)]
            fn max(self, a: $v, b: $v) -> $v {
                unsafe { $max(a, b) }
            }
            #[inline(always)]
            fn min(self, a: $v, b: $v) -> $v {
                unsafe { $min(a, b) }
            }
            #[inline(always)]
            fn pow2_of_rounded(self, t: $v) -> $v {
                unsafe {
                    let n: $vi = $sub_i($cast_si(t), $set1_i(MAGIC.to_bits() as i32));
                    $cast_ps($slli::<23>($add_i(n, $set1_i(127))))
                }
            }
            #[inline(always)]
            fn madd1(self, a: f32, b: f32, c: f32) -> f32 {
                a.mul_add(b, c)
            }
            #[inline(always)]
            fn gt_mask(self, a: $v, b: $v) -> u32 {
                unsafe { $gt_mask(a, b) }
            }
            #[inline(always)]
            fn store_transposed(self, rows: &[$v], out: &mut [f32], stride: usize) {
                $transposed(self, rows, out, stride)
            }
        }
    };
}

pub(super) use simd_impl;
