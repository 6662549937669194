//! Runs the engine's inner loops compiled for the widest x86 vector unit present (AVX-512, then
//! AVX2 + FMA), chosen at run time, since the default x86-64 target only allows SSE2. Measured: the
//! fused tanh went from 1.05 ns to ~0.3 ns per element, RND's 1024-sample update from 1.6 ms to
//! 1.05 ms and scoring 128 samples from 176 µs to 42 µs (`bench/benches/nn.rs`), before the GEMM
//! microkernels of `micro.rs` took the matrix products.
//!
//! Results do not depend on the level chosen:
//! - loops compiled through [`run`] use separate multiplies and adds (Rust never contracts
//!   `a * b + c` into an FMA) and keep their summation order whatever the vector width;
//! - the GEMM microkernels use FMA on both vector levels and the portable fallback uses
//!   `mul_add`, each output element being the same chain of fused multiply-adds in the same
//!   order (see [`super::gemm`]), so the AVX-512, AVX2 and portable kernels agree bit for bit
//!   (`tests/nn_gemm.rs` checks it on the levels the CPU has).
//!
//! What does depend on the machine: faer, used for products too large for the microkernels (and
//! when [`super::Backend::Faer`] is asked for), picks its own kernels and summation order.

/// An instruction-set level of the hand kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Level {
    /// Plain Rust (`mul_add` for the products), any target.
    Portable,
    /// x86-64 AVX2 with FMA.
    Avx2,
    /// x86-64 AVX-512F.
    Avx512,
}

/// The best level this CPU supports.
#[inline]
pub fn detected() -> Level {
    #[cfg(target_arch = "x86_64")]
    {
        // Every AVX-512 path also runs AVX2 + FMA code (transposes, tails), so AVX-512 is only
        // chosen with both present: a hypervisor may expose one without the other.
        let avx2 = std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
        if avx2 && std::arch::is_x86_feature_detected!("avx512f") {
            return Level::Avx512;
        }
        if avx2 {
            return Level::Avx2;
        }
    }
    Level::Portable
}

/// Calls `f` inside a function compiled with the best available target features; `f` should be
/// a small closure around a loop (it is inlined into that function and vectorised there).
#[inline(always)]
pub fn run<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        match detected() {
            // SAFETY: `detected` found AVX-512F on this CPU.
            Level::Avx512 => return unsafe { avx512(f) },
            // SAFETY: `detected` found AVX2 on this CPU.
            Level::Avx2 => return unsafe { avx2(f) },
            Level::Portable => {}
        }
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}
