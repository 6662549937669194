//! Activations applied after a linear layer, and their derivatives for the backward pass: the
//! one place that says what tanh, ReLU and identity do to a layer's outputs and gradients.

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
            // `x > 0 ? x : 0` (NaN and −0 map to +0), the vector kernels' `max(x, 0)`.
            Activation::Relu => super::simd::run(|| z.iter_mut().for_each(|v| *v = if *v > T::ZERO { *v } else { T::ZERO })),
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
