//! Run-time choice of the film kernels' instruction set (issue 12).
//!
//! The FMU is one binary for every x86-64 machine, so the release build targets the
//! baseline ISA (SSE2). The hot kernels (the Gauss-point pass, the assembly, the banded
//! Cholesky, its solves and residual, the pressure integration) are also compiled a
//! second time with AVX2 and FMA enabled and picked per call when the CPU has both
//! (Intel cores since Haswell, 2013, and AMD cores since Excavator, 2015).
//!
//! The two instances share one body, generic over `FUSED` ([`with_avx2_twin`] defines
//! it per instance): the multiply-adds written with [`madd`] are fused in the AVX2 + FMA
//! instance (one rounding; shorter dependency chains and fewer instructions) and a
//! multiply then an add in the baseline one, which is therefore the arithmetic of the
//! builds before FMA, bit for bit. Everything else is the same IEEE operations in the
//! same order (Rust never contracts a·b + c by itself). So results are bit for bit
//! reproducible on each class of CPU (and across restore and deserialize there), and
//! the two classes agree to round-off (at most 3e-9 relative in the reference cycle's
//! figures, `tests/jfo_cycle.rs`). A fused baseline instance would have given the same bits everywhere, but
//! without hardware FMA libm computes each fused multiply-add in software, many times
//! slower: the CPUs that lack FMA (older servers, the Atom-class cores of embedded and
//! HIL targets) would pay for the others' gain. Tests compare each instance with the
//! same arithmetic compiled for the baseline ISA (`band.rs`, `tests.rs`).
//!
//! The check is std's CPU-feature cache (set once per process from `cpuid`, read with
//! one atomic load), not state of this crate.

/// Whether this CPU runs the AVX2 + FMA instances of the film kernels (always false off
/// x86-64, where the baseline instances run).
#[inline(always)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(super) fn avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines the free function `$name` twice over one body: the AVX2 + FMA instance `$avx`
/// (x86-64 only) and the baseline one; `$name` runs the first when [`avx2_fma`]. In the
/// body the constant `FUSED` is true in the first and false in the second (pass it to
/// [`madd`] and the kernels' `F` parameters). The body should call only
/// `#[inline(always)]` code, which then compiles into each instance.
/// Const generic parameters are allowed (`fn f / f_avx2<const N: usize>(…)`).
macro_rules! with_avx2_twin {
    ($(#[$meta:meta])* $vis:vis fn $name:ident / $avx:ident
        $(<$(const $g:ident : $gt:ty),*>)?
        ($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name$(<$(const $g: $gt),*>)?($($arg: $ty),*) $(-> $ret)? {
            #[allow(dead_code)]
            const FUSED: bool = false;
            #[cfg(target_arch = "x86_64")]
            if $crate::lubrication::cpu::avx2_fma() {
                // SAFETY: the CPU has AVX2 and FMA (checked just above).
                return unsafe { $avx$(::<$($g),*>)?($($arg),*) };
            }
            $body
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        unsafe fn $avx$(<$(const $g: $gt),*>)?($($arg: $ty),*) $(-> $ret)? {
            #[allow(dead_code)]
            const FUSED: bool = true;
            $body
        }
    };
}
pub(super) use with_avx2_twin;

/// a·b + c: fused (`f64::mul_add`, one rounding) when `F` (the AVX2 + FMA instances),
/// a multiply and then an add otherwise (the baseline instances).
#[inline(always)]
pub(super) fn madd<const F: bool>(a: f64, b: f64, c: f64) -> f64 {
    if F {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}
