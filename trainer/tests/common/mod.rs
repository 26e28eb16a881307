//! What the test crates that train share.

use matmip::brdf::BrdfModel;
use matmip::mip::{Filter, ToksvigVariant};
use matmip_trainer::data::{Scaling, LEVELS};
use matmip_trainer::model::{NeighbourStart, FAST};
use matmip_trainer::train::{TrainOptions, ADAM_EPSILON};

/// A two-step GGX run on one Toksvig base, L1 alone, into `out`: what the
/// tests that call `train` change a field or two of.
pub fn tiny_run(out: &std::path::Path) -> TrainOptions {
    TrainOptions {
        preset: FAST,
        model: BrdfModel::Ggx,
        bases: vec![Filter::Toksvig(ToksvigVariant::Filament)],
        l1: 1.0,
        perceptual: 0.0,
        flip: 0.0,
        mse: 0.0,
        distill: 0.0,
        relative_to_box: 0.0,
        relative_terms: 0.0,
        steps: 2,
        batch: 2,
        pairs: 2,
        learning_rate: 1e-3,
        final_learning_rate: 1e-3,
        adam_epsilon: ADAM_EPSILON,
        weight_decay: 0.0,
        gate_bias: 0.0,
        neighbours: matmip::mipnet::Neighbours::NONE,
        neighbour_start: NeighbourStart::Drawn,
        loss_levels: LEVELS,
        scaling: Scaling::NONE,
        seed: 1,
        out: out.to_path_buf(),
        checkpoint_every: 2,
        validate_every: 2,
    }
}
