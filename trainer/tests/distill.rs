//! Distillation: the oracle's levels of a tile survive the round trip
//! through the run folder, and training on the distillation term alone
//! pulls the cascade towards them.

use matmip::brdf::BrdfModel;
use matmip::material::procedural::{generate, Pattern};
use matmip::mip::{Filter, ToksvigVariant};
use matmip_trainer::data::material_tiles;
use matmip_trainer::distill::{load, save, teach};
use matmip_trainer::loss::Objective;
use matmip_trainer::model::FAST;
use matmip_trainer::oracle::OracleOptions;
use matmip_trainer::train::{train, TrainOptions};

const OBJECTIVE: Objective = Objective {
    brdf: BrdfModel::Ggx,
    l1: 0.3,
    perceptual: 0.0,
    flip: 3.0,
    mse: 0.0,
    relative_to_box: 0.0,
};

/// A fresh folder of this test process.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("matmip-distill-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

fn oracle(steps: usize) -> OracleOptions {
    OracleOptions {
        objective: OBJECTIVE,
        start: Filter::SggxWeighted,
        steps,
        pairs: 4,
        batches: 2,
        protocol_configs: false,
        learning_rate: 3e-3,
        seed: 5,
    }
}

#[test]
fn taught_levels_round_trip_through_the_run_folder() {
    let tiles = material_tiles(&generate(Pattern::Gravel, 64, 32, 2));
    let taught = teach(&oracle(3), &tiles, &mut |_, _| {});
    assert_eq!(taught.len(), 2);
    assert_eq!(taught[0].levels.len(), 5);
    let path = scratch("round-trip").join("taught.bin");
    save(&taught, &path).expect("save");
    let back = load(&tiles, &path).expect("the same tiles load");
    for (a, b) in taught.iter().zip(&back) {
        for (la, lb) in a.levels.iter().zip(&b.levels) {
            assert_eq!(la.normal, lb.normal);
            assert_eq!(la.roughness, lb.roughness);
            assert_eq!(la.base_color, lb.base_color, "color stays box filtered");
        }
    }
    assert!(
        load(&tiles[..1], &path).is_none(),
        "a file of other tiles is refitted, not misread"
    );
}

#[test]
fn the_distillation_term_alone_pulls_the_cascade_to_the_oracle() {
    let tiles = material_tiles(&generate(Pattern::Rock, 64, 64, 3));
    // Without steps the oracle's levels are its start filter's,
    // sggx-weighted: the second base, which the gate starts at 12 % of, so
    // the network can reach the targets.
    let taught = teach(&oracle(0), &tiles, &mut |_, _| {});
    let options = TrainOptions {
        preset: FAST,
        model: BrdfModel::Ggx,
        bases: vec![
            Filter::Toksvig(ToksvigVariant::Filament),
            Filter::SggxWeighted,
        ],
        l1: 0.0,
        perceptual: 0.0,
        flip: 0.0,
        mse: 0.0,
        distill: 1.0,
        relative_to_box: 0.0,
        steps: 40,
        batch: 4,
        pairs: 2,
        learning_rate: 1e-2,
        gate_bias: 2.0,
        seed: 2,
        out: scratch("train"),
        checkpoint_every: 100,
        validate_every: 100,
    };
    let mut losses = vec![];
    train(
        &options,
        &tiles,
        &taught,
        &tiles[..1],
        &[],
        serde_json::json!({"test": true}),
        &mut |_, loss, _| losses.push(loss),
    )
    .expect("training runs");
    // Batches draw all four tiles under random symmetries: compare means.
    let mean = |l: &[f32]| l.iter().sum::<f32>() / l.len() as f32;
    let (first, last) = (mean(&losses[..5]), mean(&losses[35..]));
    assert!(first > 0.0, "{losses:?}");
    assert!(last < 0.5 * first, "{first} -> {last}: {losses:?}");
}
