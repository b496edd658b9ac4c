//! The vector abstraction every path implements, and the functions built on it alone.

/// A vector of lanes and the few operations the kernels need. Each implementation is a token
/// that exists only where the CPU supports it.
pub(in crate::nets::kernel) trait Simd: Copy {
    const LANES: usize;
    type V: Copy;
    fn splat(self, x: f32) -> Self::V;
    /// The first `LANES` values of `s`.
    fn load(self, s: &[f32]) -> Self::V;
    /// Into the first `LANES` values of `s`.
    fn store(self, v: Self::V, s: &mut [f32]);
    fn add(self, a: Self::V, b: Self::V) -> Self::V;
    fn sub(self, a: Self::V, b: Self::V) -> Self::V;
    fn mul(self, a: Self::V, b: Self::V) -> Self::V;
    fn div(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a * b + c`: one rounding on the FMA paths, two on the portable one.
    fn madd(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V;
    /// `max(a, b)`, `b` when `a` is NaN.
    fn max(self, a: Self::V, b: Self::V) -> Self::V;
    /// `min(a, b)`, `b` when `a` is NaN.
    fn min(self, a: Self::V, b: Self::V) -> Self::V;
    /// `2^(bits(t) - bits(1.5 * 2^23))`: the power of two of an integer rounded by adding
    /// 1.5 * 2^23 (valid for results in [-126, 127]).
    fn pow2_of_rounded(self, t: Self::V) -> Self::V;
    /// Scalar `a * b + c`, rounded as [`Simd::madd`] is.
    fn madd1(self, a: f32, b: f32, c: f32) -> f32;
    /// Bit `l` set where lane `l` of `a` is greater than that of `b` (false for NaN).
    fn gt_mask(self, a: Self::V, b: Self::V) -> u32;
    /// Writes `LANES` vectors transposed: `out[u * stride + l]` = lane `u` of `rows[l]`.
    fn store_transposed(self, rows: &[Self::V], out: &mut [f32], stride: usize);
}

/// [`Simd::store_transposed`] through memory (for paths without a shuffle network): the rows
/// stored, then each unit's lanes gathered into its row of `out`.
#[inline(always)]
pub(in crate::nets::kernel) fn store_transposed_lanes<S: Simd>(
    s: S,
    rows: &[S::V],
    out: &mut [f32],
    stride: usize,
) {
    const M: usize = super::MAX_LANES;
    let lanes = S::LANES.min(M);
    let mut tmp = [[0.0f32; M]; M];
    for (row, t) in rows.iter().zip(tmp.iter_mut()).take(lanes) {
        s.store(*row, t);
    }
    for u in 0..lanes {
        let dst = &mut out[u * stride..u * stride + lanes];
        for (l, d) in dst.iter_mut().enumerate() {
            *d = tmp[l][u];
        }
    }
}

pub(in crate::nets::kernel) const MAGIC: f32 = 12_582_912.0; // 1.5 * 2^23: adding it rounds to an integer

#[inline(always)]
pub(in crate::nets::kernel) fn pow2_bits(t: f32) -> f32 {
    let n = (t.to_bits() as i32).wrapping_sub(MAGIC.to_bits() as i32);
    f32::from_bits((n.wrapping_add(127) << 23) as u32)
}

/// `e^x` to within 2 ulp on [-87, 88] (Cephes' `expf` polynomial) on a vector; inputs beyond
/// are clamped (NaN becomes `e^-87`).
#[inline(always)]
pub(in crate::nets::kernel) fn exp<S: Simd>(s: S, x: S::V) -> S::V {
    let x = s.min(s.max(x, s.splat(-87.0)), s.splat(88.0));
    let t = s.add(s.mul(x, s.splat(std::f32::consts::LOG2_E)), s.splat(MAGIC));
    let n = s.sub(t, s.splat(MAGIC));
    let r = s.madd(n, s.splat(-0.693_359_4), x);
    let r = s.madd(n, s.splat(2.121_944_4e-4), r);
    let mut p = s.splat(1.987_569_1e-4);
    for c in [
        1.398_2e-3,
        8.333_452e-3,
        4.166_579_6e-2,
        1.666_666_5e-1,
        0.5,
    ] {
        p = s.madd(p, r, s.splat(c));
    }
    let y = s.add(s.madd(p, s.mul(r, r), r), s.splat(1.0));
    s.mul(y, s.pow2_of_rounded(t))
}
