//! The conv net (im2col + GEMM, `curio::nn::conv`) against central finite differences and
//! against dfdx 0.13 (f64, `Cpu`) on the same weights and batch. dfdx's own convolution is behind
//! its `nightly` feature, so the reference builds each patch matrix with dfdx's `gather` from
//! indices computed here by the convolution's definition, and dfdx's autodiff supplies the
//! backward pass (its gather adjoint is a scatter-add, independent of `col2im_add`).

mod gradcheck;

use curio::nn::loss::{LossMask, masked_mse};
use curio::nn::{Activation, Backend, ConvNet, ConvNetConfig, ConvShape, ConvSpec, ConvWork, Layout};
use curio::rng::stream;
use dfdx::prelude::*;
use gradcheck::{assert_close, numeric_grad, randn};

const OUT: usize = 4;
const MASK: [usize; 3] = [0, 2, 3];
const IMAGES: usize = 3;

/// Two convolutions (a strided one on a `C×H×W` input with H ≠ W, then a stride-1 one on its
/// `H×W×C` output) and a one-hidden-layer head: every code path of the paper's network, small.
fn small(act: Activation) -> ConvNetConfig {
    ConvNetConfig {
        input: [2, 9, 8],
        convs: vec![ConvSpec { out_ch: 3, kernel: 3, stride: 2 }, ConvSpec { out_ch: 4, kernel: 2, stride: 1 }],
        hidden: vec![5],
        act,
    }
}

/// Largest relative difference (for the logs; the asserts are `assert_close`'s).
fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(&x, &y)| (x - y).abs() / (1e-6 + x.abs().max(y.abs()))).fold(0.0, f64::max)
}

fn loss_of(net: &ConvNet<f64>, x: &[f64], target: &[f64]) -> f64 {
    let mut w = ConvWork::new(net, IMAGES);
    let o = net.forward(x, IMAGES, &mut w).to_vec();
    masked_mse(&o, target, &LossMask::new(OUT, &MASK).unwrap(), IMAGES, None, None)
}

/// Loss and (conv, head) gradients by the hand-written backward pass.
fn analytic(net: &ConvNet<f64>, x: &[f64], target: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
    let mut w = ConvWork::new(net, IMAGES);
    net.forward(x, IMAGES, &mut w);
    let (o, d) = w.output_and_grad(IMAGES);
    let o = o.to_vec();
    let loss = masked_mse(&o, target, &LossMask::new(OUT, &MASK).unwrap(), IMAGES, None, Some(d));
    let mut gc = vec![0.0; net.conv_params().len()];
    let mut gh = vec![0.0; net.head().num_params()];
    net.backward(x, IMAGES, &mut w, &mut gc, &mut gh, false);
    (loss, gc, gh)
}

fn setup(act: Activation, seed: u64) -> (ConvNet<f64>, Vec<f64>, Vec<f64>) {
    let net: ConvNet<f64> = ConvNet::new(&small(act), OUT, &mut stream(seed, 1)).unwrap();
    let x = randn(IMAGES * net.input_len(), seed + 1);
    let target = randn(IMAGES * OUT, seed + 2);
    (net, x, target)
}

#[test]
fn conv_gradients_match_finite_differences() {
    for (k, act) in [Activation::Relu, Activation::Tanh].into_iter().enumerate() {
        for backend in [Backend::Hand, Backend::Faer] {
            let (mut net, x, target) = setup(act, 40 + k as u64);
            net.set_backend(backend);
            let (_, gc, gh) = analytic(&net, &x, &target);
            let conv = numeric_grad(net.conv_params(), |p| {
                let mut n = net.clone();
                n.conv_params_mut().copy_from_slice(p);
                loss_of(&n, &x, &target)
            });
            eprintln!("{act:?} {backend:?}: conv max rel err vs FD {:e}", max_rel(&gc, &conv));
            assert_close(&format!("conv params {act:?} {backend:?}"), &gc, &conv, 1e-6);
            let head = numeric_grad(net.head().params(), |p| {
                let mut n = net.clone();
                n.head_mut().params_mut().copy_from_slice(p);
                loss_of(&n, &x, &target)
            });
            eprintln!("{act:?} {backend:?}: head max rel err vs FD {:e}", max_rel(&gh, &head));
            assert_close(&format!("head params {act:?} {backend:?}"), &gh, &head, 1e-6);
        }
    }
}

/// `col2im_add` is the adjoint of `im2col`: ⟨im2col(x), c⟩ = ⟨x, col2im(c)⟩, in both layouts.
#[test]
fn col2im_is_the_adjoint_of_im2col() {
    for layout in [Layout::Chw, Layout::Hwc] {
        let s = ConvShape::new(3, 10, 7, ConvSpec { out_ch: 2, kernel: 3, stride: 2 }, layout).unwrap();
        let x = randn(s.in_len(), 1);
        let c = randn(s.positions() * s.patch(), 2);
        let mut cols = vec![0.0; c.len()];
        s.im2col(&x, &mut cols);
        let mut back = vec![0.0; x.len()];
        s.col2im_add(&c, &mut back);
        let lhs: f64 = cols.iter().zip(&c).map(|(a, b)| a * b).sum();
        let rhs: f64 = x.iter().zip(&back).map(|(a, b)| a * b).sum();
        assert!((lhs - rhs).abs() < 1e-10 * lhs.abs().max(1.0), "{layout:?}: {lhs} vs {rhs}");
    }
}

#[test]
fn paper_se_geometry() {
    let net: ConvNet<f32> = ConvNet::zeros(&ConvNetConfig::paper_se(), 7).unwrap();
    let dims: Vec<(usize, usize, usize)> = net.shapes().iter().map(|s| (s.spec.out_ch, s.out_h(), s.out_w())).collect();
    assert_eq!(dims, [(32, 20, 20), (64, 9, 9), (64, 7, 7)]);
    assert_eq!(net.head().sizes(), [3136, 128, 128, 7]);
    assert_eq!(net.input_len(), 3 * 84 * 84);
}

#[test]
fn bad_geometry_is_an_error() {
    let mut c = small(Activation::Relu);
    c.convs[1].kernel = 9;
    assert!(ConvNet::<f32>::zeros(&c, OUT).is_err());
    c.convs[1] = ConvSpec { out_ch: 4, kernel: 2, stride: 0 };
    assert!(ConvNet::<f32>::zeros(&c, OUT).is_err());
    c.convs.clear();
    assert!(ConvNet::<f32>::zeros(&c, OUT).is_err());
}

type Tr = OwnedTape<f64, Cpu>;
type Mat = Tensor<(usize, usize), f64, Cpu>;
type Vec1 = Tensor<(usize,), f64, Cpu>;

/// Indices into a batch of `images` flattened inputs, one row per output position and one
/// column per `(channel, ky, kx)`, from the definition of a valid convolution.
fn patch_indices(s: &ConvShape, images: usize) -> Vec<usize> {
    let (k, st) = (s.spec.kernel, s.spec.stride);
    let mut idx = Vec::new();
    for i in 0..images {
        for oy in 0..s.out_h() {
            for ox in 0..s.out_w() {
                for c in 0..s.in_ch {
                    for ky in 0..k {
                        for kx in 0..k {
                            let (y, x) = (oy * st + ky, ox * st + kx);
                            let at = match s.layout {
                                Layout::Chw => c * s.in_h * s.in_w + y * s.in_w + x,
                                Layout::Hwc => (y * s.in_w + x) * s.in_ch + c,
                            };
                            idx.push(i * s.in_len() + at);
                        }
                    }
                }
            }
        }
    }
    idx
}

fn dfdx_act(t: Tensor<(usize, usize), f64, Cpu, Tr>, a: Activation) -> Tensor<(usize, usize), f64, Cpu, Tr> {
    match a {
        Activation::Relu => t.relu(),
        Activation::Tanh => t.tanh(),
        Activation::Identity => t,
    }
}

#[test]
fn conv_net_matches_dfdx() {
    let dev = Cpu::default();
    for (k, act) in [Activation::Relu, Activation::Tanh].into_iter().enumerate() {
        let (net, x, target) = setup(act, 70 + k as u64);
        let (loss, gc, gh) = analytic(&net, &x, &target);

        let convs: Vec<(Mat, Vec1)> = (0..net.shapes().len())
            .map(|l| {
                let s = net.shapes()[l];
                let (w, b) = net.layer(l);
                (dev.tensor_from_vec(w.to_vec(), (s.patch(), s.spec.out_ch)), dev.tensor_from_vec(b.to_vec(), (s.spec.out_ch,)))
            })
            .collect();
        let head = net.head();
        let fcs: Vec<(Mat, Vec1)> = (0..head.layers())
            .map(|l| {
                let (i, o) = (head.sizes()[l], head.sizes()[l + 1]);
                let (w, b) = head.layer(l);
                (dev.tensor_from_vec(w.to_vec(), (i, o)), dev.tensor_from_vec(b.to_vec(), (o,)))
            })
            .collect();

        let mut h: Tensor<(usize,), f64, Cpu, Tr> = dev.tensor_from_vec(x.clone(), (x.len(),)).traced(Gradients::leaky());
        for (s, (w, b)) in net.shapes().iter().zip(&convs) {
            let idx = dev.tensor_from_vec(patch_indices(s, IMAGES), (IMAGES * s.positions() * s.patch(),));
            let rows = IMAGES * s.positions();
            let cols = h.gather::<(usize,), (usize,)>(idx).reshape_like(&(rows, s.patch()));
            let z = cols.matmul(w.retaped::<Tr>()) + b.retaped::<Tr>().broadcast_like::<_, Axis<0>>(&(rows, s.spec.out_ch));
            let y = dfdx_act(z, act);
            h = y.reshape_like(&(rows * s.spec.out_ch,));
        }
        let flat = net.shapes().last().unwrap().out_len();
        let mut f = h.reshape_like(&(IMAGES, flat));
        for (l, (w, b)) in fcs.iter().enumerate() {
            let o = head.sizes()[l + 1];
            let z = f.matmul(w.retaped::<Tr>()) + b.retaped::<Tr>().broadcast_like::<_, Axis<0>>(&(IMAGES, o));
            f = if l + 1 == fcs.len() { z } else { dfdx_act(z, act) };
        }
        let mut mw = vec![0.0; IMAGES * OUT];
        for r in 0..IMAGES {
            for &m in &MASK {
                mw[r * OUT + m] = 1.0;
            }
        }
        let mw = dev.tensor_from_vec(mw, (IMAGES, OUT));
        let t = dev.tensor_from_vec(target.clone(), (IMAGES, OUT));
        let l = ((f - t) * mw).square().sum::<Rank0, _>() * (1.0 / (MASK.len() * IMAGES) as f64);
        let theirs = l.array();
        let g = l.backward();
        assert!((loss - theirs).abs() < 1e-12 * theirs.abs().max(1.0), "{act:?} loss: curio {loss} vs dfdx {theirs}");
        let mut dc = Vec::new();
        for (w, b) in &convs {
            dc.extend(g.get(w).as_vec());
            dc.extend(g.get(b).as_vec());
        }
        let mut dh = Vec::new();
        for (w, b) in &fcs {
            dh.extend(g.get(w).as_vec());
            dh.extend(g.get(b).as_vec());
        }
        eprintln!("{act:?}: max rel err vs dfdx: conv {:e}, head {:e}", max_rel(&gc, &dc), max_rel(&gh, &dh));
        assert_close(&format!("conv grads vs dfdx {act:?}"), &gc, &dc, 1e-9);
        assert_close(&format!("head grads vs dfdx {act:?}"), &gh, &dh, 1e-9);
    }
}

/// f32 against f64 on the paper's geometry: the production path (hand kernels and faer, the
/// conv2/conv3 inner widths straddle `HAND_MAX_INNER`) computes the same function.
#[test]
fn paper_se_f32_agrees_with_f64() {
    let net: ConvNet<f64> = ConvNet::new(&ConvNetConfig::paper_se(), 5, &mut stream(9, 1)).unwrap();
    let n32: ConvNet<f32> = net.cast();
    let images = 2;
    let x: Vec<f64> = (0..images * net.input_len()).map(|i| ((i * 7919) % 256) as f64 / 255.0).collect();
    let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
    let mut w = ConvWork::new(&net, images);
    let mut w32 = ConvWork::new(&n32, images);
    let a = net.forward(&x, images, &mut w).to_vec();
    let b = n32.forward(&x32, images, &mut w32).to_vec();
    for (i, (&p, &q)) in a.iter().zip(&b).enumerate() {
        assert!((p - q as f64).abs() < 1e-4 * p.abs().max(1.0), "output {i}: f64 {p} vs f32 {q}");
    }
}
