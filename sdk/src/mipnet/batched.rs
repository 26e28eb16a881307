//! MIPNet on the CPU backend: the same cascade as the reference
//! ([`super::pyramid_cpu`]), with the texels of a level batched into
//! matrices. Per chunk of [`CHUNK`] texels, H_A's and H_B's inputs are
//! gathered into row-major matrices and every layer is one GEMM (the `gemm`
//! crate, whose AVX2 / AVX-512 / NEON microkernels are picked at run time)
//! into a destination preloaded with the bias; the leaky ReLU runs in place
//! while the chunk's activations are still in cache. Chunks are spread over
//! rayon's threads.

use rayon::prelude::*;

use super::cpu::{a_input, b_input, cascade, pyramid_levels, store, NetworkLevel};
use super::model::leaky_relu;
use super::{network_texel, residual, Mlp, Model, CHANNELS, OUTPUTS};
use crate::material::{is_last_level, Material};
use crate::mip::encoding::Texel;
use crate::mip::{EncodedLevel, Planes};

/// Texels per batch: H_B's widest activations (128 x 128 f32, 64 KiB) and
/// its inputs stay in L2.
const CHUNK: usize = 128;

/// One thread's matrices, reused from chunk to chunk.
#[derive(Default)]
struct Scratch {
    input: Vec<f32>,
    activations: [Vec<f32>; 2],
    /// One base filter's decoded texels.
    decoded: Vec<Texel>,
    /// The base filters' network texels, one row of them per texel.
    bases: Vec<[f32; CHANNELS]>,
    estimate: Vec<[f32; OUTPUTS]>,
}

/// `y = x W + bias` for `rows` rows of `x` (row-major, `layer.inputs` wide)
/// into `y` (resized to `rows x layer.outputs`).
fn dense(layer: &super::Layer, x: &[f32], rows: usize, y: &mut Vec<f32>) {
    assert!(x.len() >= rows * layer.inputs && layer.weight.len() == layer.inputs * layer.outputs);
    y.clear();
    for _ in 0..rows {
        y.extend_from_slice(&layer.bias);
    }
    // SAFETY: dst is rows x outputs, lhs rows x inputs, rhs inputs x outputs,
    // all row-major (column stride 1) and within the lengths asserted above;
    // the three do not overlap.
    unsafe {
        gemm::gemm(
            rows,
            layer.outputs,
            layer.inputs,
            y.as_mut_ptr(),
            1,
            layer.outputs as isize,
            true,
            x.as_ptr(),
            1,
            layer.inputs as isize,
            layer.weight.as_ptr(),
            1,
            layer.outputs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// The network on `rows` input rows; returns `rows x outputs`, row-major.
fn forward<'s>(
    mlp: &Mlp,
    input: &[f32],
    rows: usize,
    activations: &'s mut [Vec<f32>; 2],
) -> &'s [f32] {
    let [mut from, mut to] = activations.each_mut();
    let last = mlp.layers.len() - 1;
    for (i, layer) in mlp.layers.iter().enumerate() {
        dense(layer, if i == 0 { input } else { from }, rows, to);
        if i < last {
            leaky_relu(to);
        }
        std::mem::swap(&mut from, &mut to);
    }
    from
}

/// Rewrites the normal and tensor of `next` (the box level k) with MIPNet's,
/// on top of `bases` (the base filters' encoded levels k, decoded a chunk at
/// a time), a chunk of texels at a time.
fn mipnet_level(
    model: &Model,
    k2: Option<&NetworkLevel>,
    k1: &NetworkLevel,
    bases: &[EncodedLevel],
    next: &mut Planes,
) {
    let [_, normal, tensor] = next;
    let w = bases[0].width as usize;
    let at = |i: usize| ((i % w) as u32, (i / w) as u32);
    let (k, a_width, b_width) = (
        bases.len(),
        model.a.layers[0].inputs,
        model.b.layers[0].inputs,
    );
    normal
        .par_chunks_mut(CHUNK)
        .zip(tensor.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each_init(Scratch::default, |s, (chunk, (normals, tensors))| {
            let first = chunk * CHUNK;
            let rows = normals.len();
            s.bases.resize(rows * k, [0.0; CHANNELS]);
            for (j, base) in bases.iter().enumerate() {
                base.decode_run(first, rows, &mut s.decoded);
                for (b, [_, normal, tensor]) in s.bases.chunks_exact_mut(k).zip(&s.decoded) {
                    b[j] = network_texel(*normal, *tensor);
                }
            }
            s.input.resize(rows * b_width, 0.0);
            for (r, b) in s.bases.chunks_exact(k).enumerate() {
                a_input(k1, at(first + r), b, &mut s.input[r * a_width..]);
            }
            let outputs = forward(&model.a, &s.input, rows, &mut s.activations);
            let per_row = outputs.len() / rows;
            s.estimate.clear();
            s.estimate.extend(
                s.bases
                    .chunks_exact(k)
                    .zip(outputs.chunks_exact(per_row))
                    .map(|(b, o)| residual(b, o)),
            );
            if let Some(k2) = k2 {
                for (r, (b, e)) in s.bases.chunks_exact(k).zip(&s.estimate).enumerate() {
                    b_input(k2, k1, at(first + r), e, b, &mut s.input[r * b_width..]);
                }
                let outputs = forward(&model.b, &s.input, rows, &mut s.activations);
                for ((e, b), o) in s
                    .estimate
                    .iter_mut()
                    .zip(s.bases.chunks_exact(k))
                    .zip(outputs.chunks_exact(per_row))
                {
                    *e = residual(b, o);
                }
            }
            for ((v, n), t) in s.estimate.iter().zip(normals).zip(tensors) {
                store(*v, n, t);
            }
        });
}

/// The MIPNet chain of `level0` down to 1x1 on the CPU backend, with
/// `level0` itself as level 0 (no copy of the largest level);
/// `progress(done, total)` counts levels. Agrees with
/// [`super::pyramid_cpu`] to float rounding.
pub fn pyramid_batched(
    model: &Model,
    level0: Material,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<Material> {
    let coarser = pyramid_levels(model, &level0, mipnet_level, progress);
    std::iter::once(level0).chain(coarser).collect()
}

/// The MIPNet levels after `level` down to 1x1 on the CPU backend, from
/// the MIPNet level before it (`previous`, none at level 0) and the model's
/// base filters at `level` (in the model's order): how a banded build goes
/// on from the stacked bands of a coarse level.
pub fn coarser_levels_batched(
    model: &Model,
    previous: Option<&Material>,
    level: &Material,
    bases: Vec<EncodedLevel>,
) -> Vec<Material> {
    if is_last_level(level.width, level.height) {
        return vec![];
    }
    let bases = bases.iter().map(EncodedLevel::next).collect();
    cascade(model, previous, level, bases, mipnet_level, &mut |_, _| {})
}
