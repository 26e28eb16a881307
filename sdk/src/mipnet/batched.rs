//! MIPNet on the CPU backend: the same cascade as the reference
//! ([`super::pyramid_cpu`]), with the texels of a level batched into
//! matrices. Per chunk of [`CHUNK`] texels, H_A's and H_B's inputs are
//! gathered into row-major matrices and every layer is one GEMM (the `gemm`
//! crate, whose AVX2 / AVX-512 / NEON microkernels are picked at run time)
//! into a destination preloaded with the bias; the leaky ReLU runs in place
//! while the chunk's activations are still in cache. Chunks are spread over
//! rayon's threads.

use rayon::prelude::*;

use super::cpu::{
    a_input, b_input, base_levels1, cascade, pyramid_levels, store, BaseLevel, NetworkLevel, Start,
};
use super::model::leaky_relu;
use super::{residual, Mlp, Model, CHANNELS, OUTPUTS};
use crate::banded::BandPlan;
use crate::material::{is_last_level, level_sizes, Material};
use crate::mip::{EncodedLevel, Planes};

/// Texels per batch: H_B's widest activations (128 x 128 f32, 64 KiB) and
/// its inputs stay in L2.
const CHUNK: usize = 128;

/// One thread's matrices, reused from chunk to chunk.
#[derive(Default)]
struct Scratch {
    input: Vec<f32>,
    activations: [Vec<f32>; 2],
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
/// on top of `bases` (the base filters' encoded levels k), a chunk of
/// texels at a time.
fn mipnet_level(
    model: &Model,
    k2: Option<&NetworkLevel>,
    k1: &NetworkLevel,
    bases: &[EncodedLevel],
    next: &mut Planes,
    level: usize,
) {
    let decoded = BaseLevel::decode(bases, level);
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
            for (r, b) in s.bases.chunks_exact_mut(k).enumerate() {
                decoded.texels(first + r, b);
            }
            s.input.resize(rows * a_width.max(b_width), 0.0);
            for (r, b) in s.bases.chunks_exact(k).enumerate() {
                a_input(
                    model,
                    k1,
                    at(first + r),
                    b,
                    &decoded,
                    &mut s.input[r * a_width..],
                );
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
                    let input = &mut s.input[r * b_width..];
                    b_input(model, (k2, k1), at(first + r), e, b, &decoded, input);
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

/// Levels each band of level 0 goes through before the next band starts:
/// bands of 2^5 rows, whose levels 1..=5, base chains and network inputs
/// stay in cache, instead of every level streaming whole maps through
/// memory several times.
const BAND_LEVELS: usize = 5;

/// The MIPNet chain of `level0` down to 1x1 on the CPU backend, with
/// `level0` itself as level 0 (no copy of the largest level);
/// `progress(done, total)` counts levels. Levels 1..=[`BAND_LEVELS`] are
/// built band by band (bands spread over rayon's threads), as a banded
/// build does ([`crate::banded`]: a level-k texel depends only on its
/// aligned 2^k block of level 0), the coarser ones whole from the stacked
/// bands. Agrees with [`super::pyramid_cpu`] to float rounding.
pub fn pyramid_batched(
    model: &Model,
    level0: Material,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<Material> {
    let plan = BandPlan::new(level0.height, BAND_LEVELS);
    let total = level_sizes(level0.width, level0.height).len() - 1;
    let coarser = if plan.bands < 2 || total <= plan.band_levels {
        pyramid_levels(model, &level0, mipnet_level, progress)
    } else {
        banded_levels(model, &level0, &plan, total, progress)
    };
    std::iter::once(level0).chain(coarser).collect()
}

/// The MIPNet levels after `level0` (`total` of them), levels 1..=B band by
/// band in `plan`'s bands, the rest from their stacked level B.
fn banded_levels(
    model: &Model,
    level0: &Material,
    plan: &BandPlan,
    total: usize,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<Material> {
    let b = plan.band_levels;
    let bands: Vec<(Vec<Material>, Vec<EncodedLevel>)> = (0..plan.bands)
        .into_par_iter()
        .map(|i| {
            let rows = plan.rows(i, level0.height);
            let band = level0.crop(0, i * plan.band_rows, level0.width, rows);
            let bases = base_levels1(model, &band);
            let start = Start {
                previous: None,
                level: &band,
                at: 0,
            };
            cascade(model, start, bases, mipnet_level, b, &mut |_, _| {})
        })
        .collect();
    let mut levels: Vec<Material> = vec![];
    let mut bases: Vec<Vec<EncodedLevel>> = vec![vec![]; model.bases.len()];
    for (band_levels, band_bases) in bands {
        if levels.is_empty() {
            levels = band_levels;
        } else {
            for (whole, rows) in levels.iter_mut().zip(band_levels) {
                whole.append_rows(rows);
            }
        }
        for (filter, band) in bases.iter_mut().zip(band_bases) {
            filter.push(band);
        }
    }
    progress(b, total);
    let bases = bases
        .into_iter()
        .filter_map(EncodedLevel::stack)
        .map(|level_b| level_b.next())
        .collect();
    let previous = if b >= 2 { &levels[b - 2] } else { level0 };
    let start = Start {
        previous: Some(previous),
        level: &levels[b - 1],
        at: b,
    };
    let (coarse, _) = cascade(
        model,
        start,
        bases,
        mipnet_level,
        usize::MAX,
        &mut |done, _| progress(b + done, total),
    );
    levels.extend(coarse);
    levels
}

/// The MIPNet levels after `level` (level `at` of its chain) down to 1x1
/// on the CPU backend, from the MIPNet level before it (`previous`, none at
/// level 0) and the model's base filters at `level` (in the model's order):
/// how a banded build goes on from the stacked bands of a coarse level.
pub fn coarser_levels_batched(
    model: &Model,
    previous: Option<&Material>,
    level: &Material,
    at: usize,
    bases: Vec<EncodedLevel>,
) -> Vec<Material> {
    if is_last_level(level.width, level.height) {
        return vec![];
    }
    let bases = bases.iter().map(EncodedLevel::next).collect();
    let start = Start {
        previous,
        level,
        at,
    };
    cascade(
        model,
        start,
        bases,
        mipnet_level,
        usize::MAX,
        &mut |_, _| {},
    )
    .0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brdf::BrdfModel;
    use crate::material::procedural::{generate, Pattern};
    use crate::mip::Filter;
    use crate::mipnet::Neighbours;

    #[test]
    fn bands_give_the_whole_maps_levels_exactly() {
        let builtin = Model::builtin(BrdfModel::Ggx).unwrap();
        let bases = vec![Filter::AlbedoWeighted, Filter::SggxWeighted];
        let neighbours = Model::random(bases, Neighbours::BOTH, 3).unwrap();
        // 200 rows: six bands, the last of 40; 171: five, the last of 43.
        for (model, w, h) in [
            (&builtin, 96, 200),
            (&builtin, 333, 171),
            (&neighbours, 101, 171),
        ] {
            let m = generate(Pattern::Cellular, w, h, 4);
            let plan = BandPlan::new(h, BAND_LEVELS);
            assert!(plan.bands > 1);
            let total = level_sizes(w, h).len() - 1;
            let banded = banded_levels(model, &m, &plan, total, &mut |_, _| {});
            let whole = pyramid_levels(model, &m, mipnet_level, &mut |_, _| {});
            assert_eq!(banded.len(), whole.len());
            for (k, (b, a)) in banded.iter().zip(&whole).enumerate() {
                assert_eq!(
                    (b.width, b.height),
                    (a.width, a.height),
                    "{w}x{h} level {}",
                    k + 1
                );
                assert!(
                    b.normal == a.normal
                        && b.roughness == a.roughness
                        && b.base_color == a.base_color
                        && b.height_map == a.height_map,
                    "{w}x{h} level {}",
                    k + 1
                );
            }
        }
    }
}
