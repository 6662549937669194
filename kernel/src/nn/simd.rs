//! Runs the engine's inner loops compiled for the widest x86 vector unit present (AVX-512, then
//! AVX2), chosen at run time, since the default x86-64 target only allows SSE2. Measured: the
//! fused tanh went from 1.05 ns to ~0.3 ns per element, RND's 1024-sample update from 1.6 ms to
//! 1.05 ms and scoring 128 samples from 176 µs to 42 µs (`bench/benches/nn.rs`).
//!
//! Results do not depend on the level chosen: Rust never contracts `a * b + c` into an FMA, and
//! every loop keeps its summation order whatever the vector width, so each level computes the
//! same IEEE operations in the same order.

/// Calls `f` inside a function compiled with the best available target features; `f` should be
/// a small closure around a loop (it is inlined into that function and vectorised there).
#[inline(always)]
pub fn run<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            return unsafe { avx512(f) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { avx2(f) };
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
