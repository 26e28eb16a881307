//! The training loss: L1 between tone-mapped renderings of the predicted
//! levels and of the ground truth, averaged over levels 1..=5.

use burn::prelude::*;
use matmip::brdf::BrdfModel;

use crate::cascade::{cascade, Level};
use crate::data::{level_tensor, texels, Batch, Tile, LEVELS};
use crate::model::MipNet;
use crate::render::{radiance, tone_map};

/// Mean L1 of tone-mapped radiance of `levels` (1..=5) against the batch's truth.
pub fn levels_loss(model: BrdfModel, levels: &[Level], batch: &Batch, pairs: usize) -> Tensor<1> {
    let mut total: Option<Tensor<1>> = None;
    for (level, targets) in levels.iter().zip(&batch.levels) {
        let t = texels(level, targets, pairs);
        let r = radiance(model, &t, &targets.light, targets.intensity.clone(), &targets.view);
        let d = |p: Tensor<4>, g: Tensor<4>| (tone_map(p) - tone_map(g)).abs().mean();
        let l1 = (d(r.x, targets.truth.x.clone()) + d(r.y, targets.truth.y.clone()) + d(r.z, targets.truth.z.clone())) / 3.0;
        total = Some(match total {
            Some(t) => t + l1,
            None => l1,
        });
    }
    total.unwrap_or_else(|| Tensor::zeros([1], &batch.level0.device())) / levels.len().max(1) as f32
}

/// The loss of MIPNet's cascade on a batch.
pub fn mipnet_loss(model: BrdfModel, net: &MipNet, batch: &Batch, pairs: usize) -> Tensor<1> {
    levels_loss(model, &cascade(net, &batch.level0, LEVELS), batch, pairs)
}

/// The same loss for the box pyramids of the batch's tiles (the baseline).
pub fn box_loss(model: BrdfModel, tiles: &[Tile], batch: &Batch, pairs: usize) -> Tensor<1> {
    let device = batch.level0.device();
    let levels: Vec<Level> = (1..=LEVELS).map(|k| level_tensor(&tiles.iter().map(|t| &t.levels[k]).collect::<Vec<_>>(), &device)).collect();
    levels_loss(model, &levels, batch, pairs)
}
