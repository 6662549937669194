//! Convolutional networks for image inputs (the paper's SE curiosity reads an 84×84 frame):
//! 2-D convolutions computed as im2col followed by the MLP engine's fused GEMM kernels
//! ([`super::gemm`]), and a conv stack with a fully connected [`Mlp`] head.
//!
//! Layouts. A layer's input is one image after another, each either channel-major (`C×H×W`, what
//! a renderer writes, [`Layout::Chw`]) or position-major (`H×W×C`, [`Layout::Hwc`]); its output
//! is always position-major, because `cols (positions × patch) · weight (patch × out_ch)` puts
//! the positions in rows, which lets the GEMM broadcast the bias over rows and fuse the ReLU as
//! it does for a dense layer. Patch elements are ordered `(channel, ky, kx)`, so the stored
//! weight (`patch × out_ch`, input-major like [`Mlp`]'s) is the transpose of PyTorch's
//! `weight.reshape(out_ch, -1)`. The head reads the last conv output flattened position-major
//! (`H×W×C`), a fixed permutation of PyTorch's `flatten` order.
//!
//! Scratch. Im2col runs one image at a time into a `positions × patch` buffer (conv1 of the SE
//! network: 400 × 192, 300 KB in f32, cache-resident), so the scratch does not grow with the
//! batch; only the activations and their gradients are per-image. Backward recomputes each
//! image's columns rather than keeping the batch's (a copy pass against a product ~30× its cost).
//! [`ConvWork`] is sized once from the network and the largest batch; forward and backward do
//! not allocate.

use super::act::Activation;
use super::gemm::{self, Backend};
use super::mlp::{Init, Mlp, MlpConfig, MlpWork};
use super::real::Real;
use crate::error::Error;
use crate::rng::{PlanRng, unit_f64};

/// How an image's values are ordered in memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// Channel-major, `C×H×W` (PyTorch's, and the renderer's).
    Chw,
    /// Position-major, `H×W×C` (every conv layer's output).
    Hwc,
}

/// One convolution: `out_ch` filters of `kernel × kernel` at `stride`, no padding (the paper's
/// network has none).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvSpec {
    /// Output channels.
    pub out_ch: usize,
    /// Square kernel side.
    pub kernel: usize,
    /// Stride in both directions.
    pub stride: usize,
}

/// A convolution's full geometry once its input is known.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvShape {
    /// Input channels.
    pub in_ch: usize,
    /// Input height.
    pub in_h: usize,
    /// Input width.
    pub in_w: usize,
    /// Filters, kernel and stride.
    pub spec: ConvSpec,
    /// Layout of the input image.
    pub layout: Layout,
}

impl ConvShape {
    /// The geometry of `spec` on a `in_ch × in_h × in_w` input in `layout`; an error when the
    /// kernel does not fit or a size is zero.
    pub fn new(in_ch: usize, in_h: usize, in_w: usize, spec: ConvSpec, layout: Layout) -> Result<Self, Error> {
        if in_ch == 0 || spec.out_ch == 0 || spec.kernel == 0 || spec.stride == 0 {
            return Err(Error::InvalidConfig(format!("conv sizes must be positive: {in_ch} channels in, {spec:?}")));
        }
        if spec.kernel > in_h || spec.kernel > in_w {
            return Err(Error::InvalidConfig(format!("conv kernel {} larger than its {in_h}×{in_w} input", spec.kernel)));
        }
        Ok(Self { in_ch, in_h, in_w, spec, layout })
    }

    /// Output height.
    pub fn out_h(&self) -> usize {
        (self.in_h - self.spec.kernel) / self.spec.stride + 1
    }

    /// Output width.
    pub fn out_w(&self) -> usize {
        (self.in_w - self.spec.kernel) / self.spec.stride + 1
    }

    /// Output positions (`out_h · out_w`), the rows of the im2col matrix.
    pub fn positions(&self) -> usize {
        self.out_h() * self.out_w()
    }

    /// Values per patch (`in_ch · kernel²`), the columns of the im2col matrix.
    pub fn patch(&self) -> usize {
        self.in_ch * self.spec.kernel * self.spec.kernel
    }

    /// Values per input image.
    pub fn in_len(&self) -> usize {
        self.in_ch * self.in_h * self.in_w
    }

    /// Values per output image.
    pub fn out_len(&self) -> usize {
        self.positions() * self.spec.out_ch
    }

    /// Parameters: the `patch × out_ch` weight, then `out_ch` biases.
    pub fn num_params(&self) -> usize {
        self.patch() * self.spec.out_ch + self.spec.out_ch
    }

    /// Index in the input image of channel `c` at row `y`, column `x`.
    #[inline(always)]
    fn at(&self, c: usize, y: usize, x: usize) -> usize {
        match self.layout {
            Layout::Chw => (c * self.in_h + y) * self.in_w + x,
            Layout::Hwc => (y * self.in_w + x) * self.in_ch + c,
        }
    }

    /// Writes the `positions × patch` im2col matrix of one input image into `cols`.
    pub fn im2col<T: Real>(&self, image: &[T], cols: &mut [T]) {
        let (k, s, ow, patch) = (self.spec.kernel, self.spec.stride, self.out_w(), self.patch());
        debug_assert!(image.len() >= self.in_len() && cols.len() >= self.positions() * patch);
        for p in 0..self.positions() {
            let (oy, ox) = (p / ow * s, p % ow * s);
            let row = &mut cols[p * patch..(p + 1) * patch];
            let mut j = 0;
            for c in 0..self.in_ch {
                for ky in 0..k {
                    if self.layout == Layout::Chw {
                        // One contiguous run of `k` pixels per kernel row.
                        let at = self.at(c, oy + ky, ox);
                        row[j..j + k].copy_from_slice(&image[at..at + k]);
                        j += k;
                    } else {
                        for kx in 0..k {
                            row[j] = image[self.at(c, oy + ky, ox + kx)];
                            j += 1;
                        }
                    }
                }
            }
        }
    }

    /// Adds the `positions × patch` matrix `cols` back into one image's gradient `image` (the
    /// adjoint of [`ConvShape::im2col`]; overlapping patches sum).
    pub fn col2im_add<T: Real>(&self, cols: &[T], image: &mut [T]) {
        let (k, s, ow, patch) = (self.spec.kernel, self.spec.stride, self.out_w(), self.patch());
        for p in 0..self.positions() {
            let (oy, ox) = (p / ow * s, p % ow * s);
            let row = &cols[p * patch..(p + 1) * patch];
            let mut j = 0;
            for c in 0..self.in_ch {
                for ky in 0..k {
                    for kx in 0..k {
                        image[self.at(c, oy + ky, ox + kx)] += row[j];
                        j += 1;
                    }
                }
            }
        }
    }
}

/// Architecture of a [`ConvNet`] apart from its output size.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvNetConfig {
    /// Input channels, height, width; the input is `C×H×W` ([`Layout::Chw`]).
    pub input: [usize; 3],
    /// The convolutions, first to last; each followed by `act`.
    pub convs: Vec<ConvSpec>,
    /// Widths of the head's hidden layers (after the flattened last conv output).
    pub hidden: Vec<usize>,
    /// Activation after every conv and hidden layer.
    pub act: Activation,
}

impl ConvNetConfig {
    /// The paper's SE network (the DQN Atari torso): 3×84×84 → conv 8×8/4 → 32, 4×4/2 → 64,
    /// 3×3/1 → 64, then FC 128, FC 128, ReLU throughout.
    pub fn paper_se() -> Self {
        Self {
            input: [3, 84, 84],
            convs: vec![
                ConvSpec { out_ch: 32, kernel: 8, stride: 4 },
                ConvSpec { out_ch: 64, kernel: 4, stride: 2 },
                ConvSpec { out_ch: 64, kernel: 3, stride: 1 },
            ],
            hidden: vec![128, 128],
            act: Activation::Relu,
        }
    }
}

/// Convolutions followed by an [`Mlp`] head. The conv parameters are one flat vector (layer by
/// layer: weight `patch × out_ch`, then bias), the head keeps its own; an optimiser steps the
/// two as two segments.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvNet<T: Real = f32> {
    config: ConvNetConfig,
    shapes: Vec<ConvShape>,
    offsets: Vec<usize>,
    params: Vec<T>,
    head: Mlp<T>,
    backend: Backend,
}

impl<T: Real> ConvNet<T> {
    /// A network from `config` to `output` values, all parameters zero.
    pub fn zeros(config: &ConvNetConfig, output: usize) -> Result<Self, Error> {
        if config.convs.is_empty() {
            return Err(Error::InvalidConfig("a conv net needs at least one convolution".into()));
        }
        let [mut c, mut h, mut w] = config.input;
        let mut layout = Layout::Chw;
        let mut shapes = Vec::with_capacity(config.convs.len());
        let mut offsets = Vec::with_capacity(config.convs.len());
        let mut n = 0;
        for &spec in &config.convs {
            let s = ConvShape::new(c, h, w, spec, layout)?;
            offsets.push(n);
            n += s.num_params();
            (c, h, w, layout) = (spec.out_ch, s.out_h(), s.out_w(), Layout::Hwc);
            shapes.push(s);
        }
        let head = Mlp::zeros(c * h * w, &MlpConfig::new(&config.hidden, config.act), output)?;
        Ok(Self { config: config.clone(), shapes, offsets, params: vec![T::ZERO; n], head, backend: Backend::Auto })
    }

    /// A network with PyTorch's default initialisation (weights and biases uniform in
    /// ±1/√fan_in, conv weights drawn in PyTorch's `out_ch, in_ch, ky, kx` order), from `rng`.
    pub fn new(config: &ConvNetConfig, output: usize, rng: &mut PlanRng) -> Result<Self, Error> {
        let mut net = Self::zeros(config, output)?;
        for l in 0..net.shapes.len() {
            let s = net.shapes[l];
            let (patch, oc) = (s.patch(), s.spec.out_ch);
            let bound = 1.0 / (patch as f64).sqrt();
            let (w, b) = net.layer_mut(l);
            for o in 0..oc {
                for j in 0..patch {
                    w[j * oc + o] = T::from_f64(bound * (2.0 * unit_f64(rng) - 1.0));
                }
            }
            for v in b.iter_mut() {
                *v = T::from_f64(bound * (2.0 * unit_f64(rng) - 1.0));
            }
        }
        net.head.init(Init::Default, rng);
        Ok(net)
    }

    /// Chooses the matmul kernels of the convolutions and the head (see [`Backend`]).
    pub fn set_backend(&mut self, backend: Backend) {
        self.backend = backend;
        self.head.set_backend(backend);
    }

    /// The architecture.
    pub fn config(&self) -> &ConvNetConfig {
        &self.config
    }

    /// Every convolution's geometry.
    pub fn shapes(&self) -> &[ConvShape] {
        &self.shapes
    }

    /// Values per input image.
    pub fn input_len(&self) -> usize {
        self.shapes[0].in_len()
    }

    /// Output width.
    pub fn output_dim(&self) -> usize {
        self.head.output_dim()
    }

    /// The conv parameters, layer by layer.
    pub fn conv_params(&self) -> &[T] {
        &self.params
    }

    /// The conv parameters, mutable (for the optimiser).
    pub fn conv_params_mut(&mut self) -> &mut [T] {
        &mut self.params
    }

    /// The conv parameters and the head's, both mutable (the optimiser's two segments).
    pub fn params_mut(&mut self) -> (&mut [T], &mut [T]) {
        (&mut self.params, self.head.params_mut())
    }

    /// The fully connected head.
    pub fn head(&self) -> &Mlp<T> {
        &self.head
    }

    /// The head, mutable (for the optimiser and loading).
    pub fn head_mut(&mut self) -> &mut Mlp<T> {
        &mut self.head
    }

    /// All parameters (conv, then head).
    pub fn num_params(&self) -> usize {
        self.params.len() + self.head.num_params()
    }

    /// Conv layer `l`'s weight (`patch × out_ch`) and bias.
    pub fn layer(&self, l: usize) -> (&[T], &[T]) {
        let s = &self.shapes[l];
        self.params[self.offsets[l]..self.offsets[l] + s.num_params()].split_at(s.patch() * s.spec.out_ch)
    }

    /// Conv layer `l`'s weight and bias, mutable.
    pub fn layer_mut(&mut self, l: usize) -> (&mut [T], &mut [T]) {
        let s = self.shapes[l];
        self.params[self.offsets[l]..self.offsets[l] + s.num_params()].split_at_mut(s.patch() * s.spec.out_ch)
    }

    /// The same network in another scalar type.
    pub fn cast<U: Real>(&self) -> ConvNet<U> {
        ConvNet {
            config: self.config.clone(),
            shapes: self.shapes.clone(),
            offsets: self.offsets.clone(),
            params: self.params.iter().map(|v| U::from_f64(v.to_f64())).collect(),
            head: self.head.cast(),
            backend: self.backend,
        }
    }

    /// Forward pass of `images` input images (`x`: `images × input_len`, each `C×H×W`); every
    /// layer's output stays in `work` for [`ConvNet::backward`]. Returns the output rows.
    pub fn forward<'w>(&self, x: &[T], images: usize, work: &'w mut ConvWork<T>) -> &'w [T] {
        assert!(images <= work.images, "batch of {images} images exceeds the workspace's {}", work.images);
        assert!(x.len() >= images * self.input_len(), "{} values for {images} images", x.len());
        let act = self.config.act;
        for (l, s) in self.shapes.iter().enumerate() {
            let (w, b) = self.layer(l);
            let (before, rest) = work.acts.split_at_mut(l);
            let input: &[T] = if l == 0 { x } else { &before[l - 1] };
            let (il, ol, pos, patch, oc) = (s.in_len(), s.out_len(), s.positions(), s.patch(), s.spec.out_ch);
            for i in 0..images {
                s.im2col(&input[i * il..(i + 1) * il], &mut work.cols);
                gemm::nn_bias_act(self.backend, &mut rest[0][i * ol..(i + 1) * ol], &work.cols, w, b, act, pos, patch, oc);
            }
        }
        let flat = self.shapes[self.shapes.len() - 1].out_len();
        let last = &work.acts[self.shapes.len() - 1];
        self.head.forward(&last[..images * flat], images, &mut work.head)
    }

    /// Backward pass for the images of the last [`ConvNet::forward`] on `x`: reads dL/d(output)
    /// from [`ConvWork::output_and_grad`] and writes dL/d(params) into `conv_grads`
    /// ([`ConvNet::conv_params`]' layout) and `head_grads` (the head's), added when `accumulate`.
    pub fn backward(&self, x: &[T], images: usize, work: &mut ConvWork<T>, conv_grads: &mut [T], head_grads: &mut [T], accumulate: bool) {
        assert!(images <= work.images);
        assert_eq!(conv_grads.len(), self.params.len());
        let last = self.shapes.len() - 1;
        let flat = self.shapes[last].out_len();
        let act = self.config.act;
        {
            let ConvWork { acts, head, delta, .. } = work;
            let d_in = self.head.backward_input(&acts[last][..images * flat], images, head, Some(head_grads), accumulate);
            delta[..images * flat].copy_from_slice(d_in);
            act.backprop(&acts[last][..images * flat], &mut delta[..images * flat]);
        }
        for l in (0..self.shapes.len()).rev() {
            let s = &self.shapes[l];
            let (il, ol, pos, patch, oc) = (s.in_len(), s.out_len(), s.positions(), s.patch(), s.spec.out_ch);
            let off = self.offsets[l];
            let (gw, gb) = conv_grads[off..off + s.num_params()].split_at_mut(patch * oc);
            let (w, _) = self.layer(l);
            if !accumulate {
                gb.fill(T::ZERO);
            }
            let ConvWork { acts, cols, dcols, delta, delta_prev, pack, .. } = work;
            let input: &[T] = if l == 0 { x } else { &acts[l - 1] };
            if l > 0 {
                delta_prev[..images * il].fill(T::ZERO);
            }
            for i in 0..images {
                let dz = &delta[i * ol..(i + 1) * ol];
                s.im2col(&input[i * il..(i + 1) * il], cols);
                gemm::tn(self.backend, gw, cols, dz, pos, patch, oc, accumulate || i > 0);
                for row in dz.chunks_exact(oc) {
                    for (g, &d) in gb.iter_mut().zip(row) {
                        *g += d;
                    }
                }
                if l > 0 {
                    gemm::nt(self.backend, dcols, dz, w, pos, patch, oc, pack);
                    s.col2im_add(dcols, &mut delta_prev[i * il..(i + 1) * il]);
                }
            }
            if l > 0 {
                act.backprop(&acts[l - 1][..images * il], &mut delta_prev[..images * il]);
                std::mem::swap(delta, delta_prev);
            }
        }
    }
}

/// Buffers for one [`ConvNet`]'s forward and backward passes over up to `images` images.
#[derive(Debug, Clone)]
pub struct ConvWork<T: Real = f32> {
    images: usize,
    acts: Vec<Vec<T>>,
    cols: Vec<T>,
    dcols: Vec<T>,
    delta: Vec<T>,
    delta_prev: Vec<T>,
    pack: Vec<T>,
    head: MlpWork<T>,
}

impl<T: Real> ConvWork<T> {
    /// A workspace for `net` and batches of up to `images` images.
    pub fn new(net: &ConvNet<T>, images: usize) -> Self {
        let cols = net.shapes.iter().map(|s| s.positions() * s.patch()).max().unwrap_or(0);
        // Gradients of every conv output, and of every conv input but the image.
        let grad = net.shapes.iter().map(|s| s.out_len()).max().unwrap_or(0) * images;
        Self {
            images,
            acts: net.shapes.iter().map(|s| vec![T::ZERO; images * s.out_len()]).collect(),
            cols: vec![T::ZERO; cols],
            dcols: vec![T::ZERO; cols],
            delta: vec![T::ZERO; grad],
            delta_prev: vec![T::ZERO; grad],
            pack: vec![T::ZERO; net.shapes.iter().map(|s| gemm::nt_pack_len(s.patch(), s.spec.out_ch)).max().unwrap_or(0)],
            head: MlpWork::new(&net.head, images),
        }
    }

    /// Largest batch this workspace holds.
    pub fn images(&self) -> usize {
        self.images
    }

    /// The output of the last forward pass (`images × out`) and the buffer the caller fills with
    /// dL/d(output) before [`ConvNet::backward`].
    pub fn output_and_grad(&mut self, images: usize) -> (&[T], &mut [T]) {
        self.head.output_and_grad(images)
    }

    /// The output of the last forward pass.
    pub fn output(&self, images: usize) -> &[T] {
        self.head.output(images)
    }

    /// Layer `l`'s output of the last forward pass (`images × out_len`, position-major).
    pub fn conv_output(&self, l: usize, images: usize, net: &ConvNet<T>) -> &[T] {
        &self.acts[l][..images * net.shapes[l].out_len()]
    }
}
