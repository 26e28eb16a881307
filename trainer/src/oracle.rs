//! The oracle: a material's levels 1..=5 fitted texel by texel to the
//! training loss, Adam on the texels themselves instead of on a network's
//! weights. A filter that writes one texel of this form (normal and
//! roughness tensor) per footprint cannot do better on the loss than the
//! fitted texels, so the oracle's figures on the evaluation protocol bound
//! what any MIPNet design with this output and this loss can reach, however
//! wide or well fed its networks.

use burn::module::Param;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use matmip::eval::protocol::evaluation_configs;
use matmip::mip::Filter;
use matmip::Material;

use crate::cascade::{project, Level};
use crate::data::{batch, batch_under, material_tiles, Batch, Rng, Tile};
use crate::infer::{box_levels, stitch};
use crate::loss::{levels_loss, levels_tile_loss, Objective};
use crate::model::OUTPUTS;
use crate::tiles::TILE;
use crate::{floats, scalar};

/// Adam's learning rate on the texels, unless told otherwise.
pub const LEARNING_RATE: f64 = 3e-3;
/// Batches of ground truth a fit cycles through, unless told otherwise.
pub const BATCHES: usize = 4;

/// How the oracle fits.
#[derive(Clone, Copy, Debug)]
pub struct OracleOptions {
    pub objective: Objective,
    /// The filter whose levels the fit starts from.
    pub start: Filter,
    pub steps: usize,
    /// Light-view pairs per tile in each batch of ground truth.
    pub pairs: usize,
    /// Batches of ground truth (each with its own pairs) the steps cycle through.
    pub batches: usize,
    /// Fit under the evaluation protocol's own configurations (one batch)
    /// instead of random training pairs: the fit is then the best these
    /// texels can do on what the protocol measures, up to the loss.
    pub protocol_configs: bool,
    pub learning_rate: f64,
    pub seed: u64,
}

/// The fitted (nx, ny, a, b, c) of levels 1..=5 of every tile.
#[derive(Module, Debug)]
struct FittedTexels {
    levels: Vec<Param<Tensor<4>>>,
}

impl FittedTexels {
    /// The fitted levels, projected onto the valid set, with `heights`.
    fn levels(&self, heights: &[Level]) -> Vec<Level> {
        self.levels
            .iter()
            .zip(heights)
            .map(|(p, h)| project(Tensor::cat(vec![p.val(), h.clone()], 3)))
            .collect()
    }
}

/// Levels 0..=5 of `m` (sides multiples of 32) with levels 1..=5's normals
/// and tensors fitted to the objective on `m`'s aligned tiles (color,
/// metallic and height box filtered). `on_step(step, loss)` reports progress.
pub fn oracle_levels(
    options: &OracleOptions,
    m: &Material,
    on_step: &mut dyn FnMut(usize, f32),
) -> Vec<Material> {
    let mut levels = box_levels(m);
    stitch(
        &mut levels,
        0,
        fit_tiles(options, &material_tiles(m, TILE), on_step),
    );
    levels
}

/// Levels 1..=5 of `tiles` (fitted together, as one batch) with their
/// normals and tensors fitted to the objective: [tiles, side, side, (nx,
/// ny, a, b, c, h')] per level, the heights box filtered.
pub fn fit_tiles(
    options: &OracleOptions,
    tiles: &[Tile],
    on_step: &mut dyn FnMut(usize, f32),
) -> Vec<Level> {
    fit_tiles_scored(options, tiles, on_step).0
}

/// [`fit_tiles`], and each tile's loss under the fitted levels on the
/// first batch of ground truth, which depends only on the seed: fits of
/// the same tiles from other start filters are scored on the same pairs.
pub fn fit_tiles_scored(
    options: &OracleOptions,
    tiles: &[Tile],
    on_step: &mut dyn FnMut(usize, f32),
) -> (Vec<Level>, Vec<f32>) {
    let device = crate::cpu_device().autodiff();
    let mut rng = Rng(options.seed);
    let brdf = options.objective.brdf;
    let (pairs, batches): (usize, Vec<Batch>) = if options.protocol_configs {
        let configs = vec![evaluation_configs(); tiles.len()];
        let b = batch_under(brdf, &[options.start], tiles, &configs, &device);
        (configs[0].len(), vec![b])
    } else {
        let batches = (0..options.batches.max(1))
            .map(|_| {
                batch(
                    brdf,
                    &[options.start],
                    tiles,
                    options.pairs,
                    &mut rng,
                    &device,
                )
            })
            .collect();
        (options.pairs, batches)
    };
    let start = &batches[0].bases;
    let heights: Vec<Level> = start
        .iter()
        .map(|b| b.clone().narrow(3, OUTPUTS, 1))
        .collect();
    let mut fitted = FittedTexels {
        levels: start
            .iter()
            .map(|b| Param::from_tensor(b.clone().narrow(3, 0, OUTPUTS)))
            .collect(),
    };
    // Each texel's gradient is its share of a mean over every tile, pair
    // and level, far below Adam's default epsilon (1e-5), which would then
    // shrink the steps of the flattest materials most: a negligible one
    // keeps the step size independent of the loss's scale.
    let mut optim = AdamConfig::new().with_epsilon(1e-12).init();
    for step in 0..options.steps {
        let b = &batches[step % batches.len()];
        let loss = levels_loss(options.objective, &fitted.levels(&heights), b, pairs);
        on_step(step, scalar(loss.clone()));
        let grads = GradientsParams::from_grads(loss.backward(), &fitted);
        fitted = optim.step(options.learning_rate, fitted, grads);
    }
    let levels: Vec<Level> = fitted
        .levels(&heights)
        .into_iter()
        .map(|l| l.detach())
        .collect();
    let scores = floats(levels_tile_loss(
        options.objective,
        &levels,
        &batches[0],
        pairs,
    ));
    (levels, scores)
}
