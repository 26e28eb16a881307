//! The training loss: L1 between tone-mapped renderings of the predicted
//! levels and of the ground truth, averaged over levels 1..=5, an optional
//! squared error on the same images, and two optional perceptual terms on
//! them: FLIP itself ([`crate::flip`]) and an earlier stand-in for its color
//! pipeline ([`crate::perceptual`]).

use burn::prelude::*;
use matmip::brdf::BrdfModel;

use crate::cascade::{cascade, Level};
use crate::data::{texels, Batch, LevelTargets};
use crate::flip::flip_map;
use crate::model::MipNet;
use crate::perceptual::color_error;
use crate::render::{radiance, reinhard, tone_map, V3};

/// What the loss compares.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Objective {
    pub brdf: BrdfModel,
    /// Weight of the L1 term.
    pub l1: f32,
    /// Weight of the FLIP-like color term (0: none).
    pub perceptual: f32,
    /// Weight of the FLIP term (0: none).
    pub flip: f32,
    /// Weight of the squared error term (0: none), the evaluation's MSE.
    pub mse: f32,
    /// 0: the loss is the mean over tiles and levels. Above 0: each tile's
    /// loss at a level is divided by box's loss on it plus this floor, so
    /// that a nearly flat photographed tile, where every filter is close to
    /// the truth, weighs as much as a rough procedural one: the loss then
    /// measures what the evaluation reports, the change against box.
    pub relative_to_box: f32,
    /// 0: off. Above 0: each term of a tile's loss at a level (L1, squared
    /// error, FLIP, ...) is divided by box's same term on that tile plus this
    /// fraction of the term's mean over the batch's box levels, so that every
    /// term counts by its change against box, on every tile: the squared
    /// error of a rough tile, 100 times a flat one's, then no longer sets
    /// the scale for all of them. Takes the place of `relative_to_box`.
    pub relative_terms: f32,
}

impl Objective {
    /// The objective a model was trained with, from its metadata's "loss".
    pub fn of_model(brdf: BrdfModel, metadata: &serde_json::Value) -> Objective {
        let weight =
            |name: &str, absent: f64| metadata["loss"][name].as_f64().unwrap_or(absent) as f32;
        Objective {
            brdf,
            l1: weight("l1", 1.0),
            perceptual: weight("flip_color", 0.0),
            flip: weight("flip", 0.0),
            mse: weight("mse", 0.0),
            relative_to_box: weight("relative_to_box", 0.0),
            relative_terms: weight("relative_terms", 0.0),
        }
    }
}

/// The mean of [tiles, pairs, rows, columns] per tile.
fn per_tile(t: Tensor<4>) -> Tensor<1> {
    let [n, pairs, h, w] = t.dims();
    t.reshape([n, pairs * h * w]).mean_dim(1).reshape([n])
}

/// The objective's terms for one level, per tile, each with its weight.
fn tile_terms(
    objective: Objective,
    level: &Level,
    targets: &LevelTargets,
    pairs: usize,
) -> Vec<(f32, Tensor<1>)> {
    let t = texels(level, targets, pairs);
    let r = radiance(
        objective.brdf,
        &t,
        &targets.light,
        targets.intensity.clone(),
        &targets.view,
    );
    // The mean over the three channels of `error` of the tone-mapped difference.
    let channel_mean = |error: fn(Tensor<4>) -> Tensor<4>| {
        let term = |p: &Tensor<4>, g: &Tensor<4>| {
            per_tile(error(tone_map(p.clone()) - tone_map(g.clone())))
        };
        (term(&r.x, &targets.truth.x) + term(&r.y, &targets.truth.y) + term(&r.z, &targets.truth.z))
            / 3.0
    };
    let mut terms = vec![(objective.l1, channel_mean(|d| d.abs()))];
    if objective.mse > 0.0 {
        terms.push((objective.mse, channel_mean(|d| d.powi_scalar(2))));
    }
    let linear = |c: &V3<4>| V3 {
        x: reinhard(c.x.clone()),
        y: reinhard(c.y.clone()),
        z: reinhard(c.z.clone()),
    };
    if objective.perceptual > 0.0 {
        let color = color_error(&linear(&r), &linear(&targets.truth));
        terms.push((objective.perceptual, per_tile(color)));
    }
    if objective.flip > 0.0 {
        let ppd = matmip::eval::metrics::FLIP_PIXELS_PER_DEGREE;
        let flip = flip_map(&linear(&r), &linear(&targets.truth), ppd);
        terms.push((objective.flip, per_tile(flip)));
    }
    terms
}

/// The objective on one level against its targets: the mean over tiles.
pub fn level_loss(
    objective: Objective,
    level: &Level,
    targets: &LevelTargets,
    pairs: usize,
) -> Tensor<1> {
    tile_losses(objective, level, targets, pairs).mean()
}

/// The weighted sum of the objective's terms for one level, per tile.
fn tile_losses(
    objective: Objective,
    level: &Level,
    targets: &LevelTargets,
    pairs: usize,
) -> Tensor<1> {
    weighted_sum(tile_terms(objective, level, targets, pairs))
}

/// Each term times its weight, summed.
fn weighted_sum(terms: Vec<(f32, Tensor<1>)>) -> Tensor<1> {
    terms
        .into_iter()
        .map(|(w, t)| t * w)
        .reduce(|a, b| a + b)
        .expect("the L1 term is always there")
}

/// [`Objective::relative_terms`]: each term of `level`'s loss over box's
/// same term (`boxed`) plus `fraction` of that term's batch mean.
fn relative_terms(
    objective: Objective,
    level: &Level,
    boxed: &Level,
    targets: &LevelTargets,
    pairs: usize,
) -> Tensor<1> {
    let terms = tile_terms(objective, level, targets, pairs);
    let box_terms = tile_terms(objective, boxed, targets, pairs);
    let fraction = objective.relative_terms;
    weighted_sum(
        terms
            .into_iter()
            .zip(box_terms)
            .map(|((w, t), (_, b))| {
                let b = b.detach();
                let floor = b.clone().mean().mul_scalar(fraction).clamp_min(1e-12);
                (w, t / (b + floor.unsqueeze()))
            })
            .collect(),
    )
}

/// The objective on `levels` (1..=5) against the batch's truth, per tile:
/// the mean over levels, relative to box where the objective says so.
pub fn levels_tile_loss(
    objective: Objective,
    levels: &[Level],
    batch: &Batch,
    pairs: usize,
) -> Tensor<1> {
    let mut total: Option<Tensor<1>> = None;
    for (k, (level, targets)) in levels.iter().zip(&batch.levels).enumerate() {
        let mut loss = if objective.relative_terms > 0.0 {
            relative_terms(objective, level, &batch.boxed[k], targets, pairs)
        } else {
            tile_losses(objective, level, targets, pairs)
        };
        if objective.relative_to_box > 0.0 {
            let boxed = tile_losses(objective, &batch.boxed[k], targets, pairs).detach();
            loss = loss / (boxed + objective.relative_to_box);
        }
        total = Some(match total {
            Some(t) => t + loss,
            None => loss,
        });
    }
    let tiles = batch.level0.dims()[0];
    total.unwrap_or_else(|| Tensor::zeros([tiles], &batch.level0.device()))
        / levels.len().max(1) as f32
}

/// The objective on `levels` (1..=5) against the batch's truth: the mean
/// over levels and tiles, relative to box where the objective says so.
pub fn levels_loss(
    objective: Objective,
    levels: &[Level],
    batch: &Batch,
    pairs: usize,
) -> Tensor<1> {
    levels_tile_loss(objective, levels, batch, pairs).mean()
}

/// The loss of MIPNet's cascade on a batch.
pub fn mipnet_loss(objective: Objective, net: &MipNet, batch: &Batch, pairs: usize) -> Tensor<1> {
    levels_loss(
        objective,
        &cascade(net, &batch.level0, &batch.bases),
        batch,
        pairs,
    )
}

/// The same loss for the first base filter's levels of the batch (what an
/// untrained network over that one base gives).
pub fn base_loss(objective: Objective, batch: &Batch, pairs: usize) -> Tensor<1> {
    let first: Vec<Level> = batch
        .bases
        .iter()
        .map(|b| b.clone().narrow(3, 0, crate::model::CHANNELS))
        .collect();
    levels_loss(objective, &first, batch, pairs)
}

/// The same loss for the box pyramids of the batch's tiles (the baseline).
pub fn box_loss(objective: Objective, batch: &Batch, pairs: usize) -> Tensor<1> {
    levels_loss(objective, &batch.boxed, batch, pairs)
}
