//! Activations, including a branch-free tanh that vectorises: the hidden layers of every CSP
//! network are tanh, and `f32::tanh` (a libm call) would dominate a fused 64-wide layer.

use super::real::Real;

/// The element-wise non-linearity after a linear layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Activation {
    /// Hyperbolic tangent (the paper's appendix networks).
    Tanh,
    /// max(0, x) (the released code's world models).
    Relu,
    /// No non-linearity (output layers).
    Identity,
}

impl Activation {
    /// The name used in weight-file metadata.
    pub fn name(self) -> &'static str {
        match self {
            Activation::Tanh => "tanh",
            Activation::Relu => "relu",
            Activation::Identity => "identity",
        }
    }

    /// Applies the activation in place.
    #[inline]
    pub fn apply<T: Real>(self, z: &mut [T]) {
        match self {
            Activation::Tanh => super::simd::run(|| z.iter_mut().for_each(|v| *v = v.tanh_act())),
            Activation::Relu => super::simd::run(|| z.iter_mut().for_each(|v| *v = v.max(T::ZERO))),
            Activation::Identity => {}
        }
    }

    /// Turns `grad` (dL/dy) into dL/dz in place, given the activation's output `y = f(z)`.
    #[inline]
    pub fn backprop<T: Real>(self, y: &[T], grad: &mut [T]) {
        match self {
            Activation::Tanh => super::simd::run(|| grad.iter_mut().zip(y).for_each(|(g, &y)| *g *= T::ONE - y * y)),
            Activation::Relu => super::simd::run(|| {
                grad.iter_mut().zip(y).for_each(|(g, &y)| {
                    if y <= T::ZERO {
                        *g = T::ZERO
                    }
                })
            }),
            Activation::Identity => {}
        }
    }
}

/// Beyond this |x|, tanh(x) rounds to ±1 in `f32`.
const TANH_CLAMP: f32 = 7.905_311;

/// tanh for `f32` with a maximum absolute error below 1e-6 over all finite inputs (measured over
/// a dense grid on [-10, 10] by the test `nn_act::fast_tanh_error_bound`; the measured maximum is
/// reported there: 4.1e-7 near ±6). A [13/6] odd/even rational minimax fit on [-7.9, 7.9] (the form Eigen and
/// XLA use): one clamp, two short polynomials and a division, no branches, so a loop over a
/// layer's outputs vectorises. NaN propagates.
// The coefficients are the published fit's decimal values; f32 rounds them as intended.
#[allow(clippy::excessive_precision)]
#[inline(always)]
pub fn fast_tanh(x: f32) -> f32 {
    const A1: f32 = 4.893_524_6e-3;
    const A3: f32 = 6.372_619_3e-4;
    const A5: f32 = 1.485_722_4e-5;
    const A7: f32 = 5.122_297e-8;
    const A9: f32 = -8.604_672e-11;
    const A11: f32 = 2.000_188e-13;
    const A13: f32 = -2.760_768_5e-16;
    const B0: f32 = 4.893_525_2e-3;
    const B2: f32 = 2.268_434_6e-3;
    const B4: f32 = 1.185_347_1e-4;
    const B6: f32 = 1.198_258_4e-6;
    let x = x.clamp(-TANH_CLAMP, TANH_CLAMP);
    let x2 = x * x;
    let p = x2 * A13 + A11;
    let p = x2 * p + A9;
    let p = x2 * p + A7;
    let p = x2 * p + A5;
    let p = x2 * p + A3;
    let p = x2 * p + A1;
    let p = x * p;
    let q = x2 * B6 + B4;
    let q = x2 * q + B2;
    let q = x2 * q + B0;
    p / q
}
