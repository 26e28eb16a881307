//! The training loss: L1 between tone-mapped renderings of the predicted
//! levels and of the ground truth, averaged over levels 1..=5, and two
//! optional perceptual terms on the tone-mapped images: FLIP itself
//! ([`crate::flip`]) and an earlier stand-in for its color pipeline
//! ([`crate::perceptual`]).

use burn::prelude::*;
use matmip::brdf::BrdfModel;

use crate::cascade::{cascade, Level};
use crate::data::{level_tensor, texels, Batch, Tile, LEVELS};
use crate::flip::flip;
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
        }
    }
}

/// The objective on `levels` (1..=5) against the batch's truth.
pub fn levels_loss(
    objective: Objective,
    levels: &[Level],
    batch: &Batch,
    pairs: usize,
) -> Tensor<1> {
    let mut total: Option<Tensor<1>> = None;
    for (level, targets) in levels.iter().zip(&batch.levels) {
        let t = texels(level, targets, pairs);
        let r = radiance(
            objective.brdf,
            &t,
            &targets.light,
            targets.intensity.clone(),
            &targets.view,
        );
        let term = |p: Tensor<4>, g: Tensor<4>| (tone_map(p) - tone_map(g)).abs().mean();
        let mut loss = (term(r.x.clone(), targets.truth.x.clone())
            + term(r.y.clone(), targets.truth.y.clone())
            + term(r.z.clone(), targets.truth.z.clone()))
            * (objective.l1 / 3.0);
        let linear = |c: &V3<4>| V3 {
            x: reinhard(c.x.clone()),
            y: reinhard(c.y.clone()),
            z: reinhard(c.z.clone()),
        };
        if objective.perceptual > 0.0 {
            loss = loss + color_error(&linear(&r), &linear(&targets.truth)) * objective.perceptual;
        }
        if objective.flip > 0.0 {
            let ppd = matmip::eval::metrics::FLIP_PIXELS_PER_DEGREE;
            loss = loss + flip(&linear(&r), &linear(&targets.truth), ppd) * objective.flip;
        }
        total = Some(match total {
            Some(t) => t + loss,
            None => loss,
        });
    }
    total.unwrap_or_else(|| Tensor::zeros([1], &batch.level0.device())) / levels.len().max(1) as f32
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
pub fn box_loss(objective: Objective, tiles: &[Tile], batch: &Batch, pairs: usize) -> Tensor<1> {
    let device = batch.level0.device();
    let levels: Vec<Level> = (1..=LEVELS)
        .map(|k| {
            level_tensor(
                &tiles.iter().map(|t| &t.levels[k]).collect::<Vec<_>>(),
                &device,
            )
        })
        .collect();
    levels_loss(objective, &levels, batch, pairs)
}
