//! A branch-free tanh that vectorises: the hidden layers of every CSP network are tanh, and
//! `f32::tanh` (a libm call) would dominate a fused 64-wide layer. Its own module because both
//! the scalar [`super::Real`] impl and the vector GEMM epilogue evaluate it.

/// Beyond this |x|, tanh(x) rounds to ±1 in `f32`.
pub(crate) const TANH_CLAMP: f32 = 7.905_311;

// The coefficients are the published fit's decimal values; f32 rounds them as intended.
/// Numerator coefficients of [`fast_tanh`] in x², highest power first (Horner order).
#[allow(clippy::excessive_precision)]
pub(crate) const TANH_P: [f32; 7] =
    [-2.760_768_5e-16, 2.000_188e-13, -8.604_672e-11, 5.122_297e-8, 1.485_722_4e-5, 6.372_619_3e-4, 4.893_524_6e-3];
/// Denominator coefficients of [`fast_tanh`] in x², highest power first.
#[allow(clippy::excessive_precision)]
pub(crate) const TANH_Q: [f32; 4] = [1.198_258_4e-6, 1.185_347_1e-4, 2.268_434_6e-3, 4.893_525_2e-3];

/// tanh for `f32` with a maximum absolute error below 1e-6 over all finite inputs (measured over
/// a dense grid on [-10, 10] by the test `nn_act::fast_tanh_error_bound`; the measured maximum is
/// reported there: 4.1e-7 near ±6). A [13/6] odd/even rational minimax fit on [-7.9, 7.9] (the form Eigen and
/// XLA use): one clamp, two short polynomials and a division, no branches, so a loop over a
/// layer's outputs vectorises. NaN propagates. The GEMM epilogue (`micro.rs`) evaluates the same
/// operations in the same order on vectors, so fused and unfused layers agree bit for bit.
#[inline(always)]
pub fn fast_tanh(x: f32) -> f32 {
    let x = x.clamp(-TANH_CLAMP, TANH_CLAMP);
    let x2 = x * x;
    let mut p = TANH_P[0];
    for &c in &TANH_P[1..] {
        p = x2 * p + c;
    }
    let p = x * p;
    let mut q = TANH_Q[0];
    for &c in &TANH_Q[1..] {
        q = x2 * q + c;
    }
    p / q
}
