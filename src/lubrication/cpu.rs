//! Run-time choice of the film kernels' instruction set (issue 12).
//!
//! The FMU is one binary for every x86-64 machine, so the release build targets the
//! baseline ISA (SSE2). The hot kernels (the Gauss-point pass, the assembly, the banded
//! Cholesky, its solves and residual, the pressure integration) are also compiled a
//! second time with AVX2 enabled and picked per call when the CPU has it. The two
//! instances perform the same IEEE operations in the same order (Rust never contracts
//! a·b + c into a fused multiply-add, and FMA is not enabled), so their results are bit
//! for bit equal: only the vector width and the three-operand encoding differ (tests in
//! `band.rs` and `tests.rs` compare the two instances directly).
//!
//! The check is std's CPU-feature cache (set once per process from `cpuid`, read with
//! one atomic load), not state of this crate.

/// Whether this CPU runs the AVX2 instances of the film kernels (always false off
/// x86-64, where only tests ask).
#[inline(always)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(super) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines the free function `$name` twice over one body: the AVX2 instance `$avx`
/// (x86-64 only) and the baseline one; `$name` runs the first when [`avx2`]. The body
/// should call only `#[inline(always)]` code, which then compiles into each instance.
/// Const generic parameters are allowed (`fn f / f_avx2<const N: usize>(…)`).
macro_rules! with_avx2_twin {
    ($(#[$meta:meta])* $vis:vis fn $name:ident / $avx:ident
        $(<$(const $g:ident : $gt:ty),*>)?
        ($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name$(<$(const $g: $gt),*>)?($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            if $crate::lubrication::cpu::avx2() {
                // SAFETY: the CPU has AVX2 (checked just above).
                return unsafe { $avx$(::<$($g),*>)?($($arg),*) };
            }
            $body
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        unsafe fn $avx$(<$(const $g: $gt),*>)?($($arg: $ty),*) $(-> $ret)? $body
    };
}
pub(super) use with_avx2_twin;
