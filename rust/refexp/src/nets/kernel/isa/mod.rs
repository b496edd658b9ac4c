//! One file per instruction set: the token of each path and its `Simd` implementation. A
//! token exists only where the CPU supports its path.

#[cfg(target_arch = "x86_64")]
pub(super) mod avx2;
#[cfg(target_arch = "x86_64")]
pub(super) mod avx512;
pub(super) mod portable;
#[cfg(target_arch = "x86_64")]
mod x86;
