//! The oracle: without steps it is its start filter, and fitting lowers
//! the loss it fits. Distillation: the oracle's levels of a tile survive
//! the round trip through the run folder, a teacher of two start filters
//! keeps each tile's better fit, and training on the
//! distillation term alone pulls the cascade towards them.

use matmip::brdf::BrdfModel;
use matmip::material::procedural::{generate, Pattern};
use matmip::mip::{pyramid_cpu, Filter, ToksvigVariant};
use matmip_trainer::data::material_tiles;
use matmip_trainer::distill::{load, save, teach};
use matmip_trainer::loss::Objective;
use matmip_trainer::oracle::{fit_tiles_scored, oracle_levels, OracleOptions};
use matmip_trainer::tiles::TILE;
use matmip_trainer::train::{train, TrainOptions};

mod common;
use common::tiny_run;

fn options(steps: usize) -> OracleOptions {
    OracleOptions {
        objective: Objective {
            brdf: BrdfModel::Ggx,
            l1: 0.3,
            perceptual: 0.0,
            flip: 3.0,
            mse: 0.0,
            relative_to_box: 0.0,
            relative_terms: 0.0,
        },
        start: Filter::SggxWeighted,
        steps,
        pairs: 4,
        batches: 2,
        protocol_configs: false,
        learning_rate: 3e-3,
        seed: 7,
    }
}

#[test]
fn without_steps_the_oracle_is_its_start_filter() {
    let m = generate(Pattern::Rock, 64, 64, 3);
    let fitted = oracle_levels(&options(0), &m, &mut |_, _| {});
    let start = pyramid_cpu(Filter::SggxWeighted, &m);
    assert_eq!(fitted.len(), 6);
    for k in 1..=5 {
        for (f, s) in fitted[k].normal.iter().zip(&start[k].normal) {
            assert!(
                (0..3).all(|c| (f[c] - s[c]).abs() < 2e-3),
                "level {k}: {f:?} {s:?}"
            );
        }
        for (f, s) in fitted[k].roughness.iter().zip(&start[k].roughness) {
            let d = (f.a - s.a)
                .abs()
                .max((f.b - s.b).abs())
                .max((f.c - s.c).abs());
            assert!(d < 1e-5, "level {k}: {f:?} {s:?}");
        }
        assert_eq!(
            fitted[k].base_color, start[k].base_color,
            "level {k}: color is box filtered"
        );
    }
}

#[test]
fn fitting_lowers_the_loss() {
    let m = generate(Pattern::Gravel, 32, 32, 5);
    let mut losses = vec![];
    oracle_levels(&options(12), &m, &mut |_, loss| losses.push(loss));
    assert_eq!(losses.len(), 12);
    // Steps cycle through two batches of ground truth: compare like with like.
    assert!(
        losses[10] < losses[0] && losses[11] < losses[1],
        "{losses:?}"
    );
}

#[test]
fn fitting_under_the_protocol_configurations_lowers_the_loss() {
    let m = generate(Pattern::Pebbles, 32, 32, 6);
    let mut losses = vec![];
    let options = OracleOptions {
        protocol_configs: true,
        ..options(6)
    };
    oracle_levels(&options, &m, &mut |_, loss| losses.push(loss));
    assert!(losses[5] < losses[0], "{losses:?}");
}

#[test]
fn a_teacher_of_two_starts_keeps_each_tiles_better_fit() {
    // Rough and smoother tiles: without steps each fit is its start filter,
    // scored on the same pairs.
    let mut tiles = material_tiles(&generate(Pattern::Rock, 32, 32, 3), TILE);
    for (pattern, seed) in [(Pattern::Noise, 4), (Pattern::BrushedMetal, 6)] {
        tiles.extend(material_tiles(&generate(pattern, 32, 32, seed), TILE));
    }
    let starts = [Filter::Box, Filter::SggxWeighted];
    let scored = starts.map(|start| {
        fit_tiles_scored(
            &OracleOptions {
                start,
                ..options(0)
            },
            &tiles,
            &mut |_, _| {},
        )
    });
    let box_wins = |t: usize| scored[0].1[t] <= scored[1].1[t];
    assert!(
        (0..tiles.len()).any(box_wins) && !(0..tiles.len()).all(box_wins),
        "each start is the better one on some tile"
    );
    let taught = teach(&options(0), &starts, &tiles, &mut |_, _| {});
    assert_eq!(taught.len(), tiles.len());
    for (t, taught) in taught.iter().enumerate() {
        let better = if box_wins(t) {
            Filter::Box
        } else {
            Filter::SggxWeighted
        };
        let start = pyramid_cpu(better, &tiles[t].levels[0]);
        for (k, (fitted, start)) in taught.levels.iter().zip(&start[1..]).enumerate() {
            for (f, s) in fitted.normal.iter().zip(&start.normal) {
                assert!(
                    (0..3).all(|c| (f[c] - s[c]).abs() < 2e-3),
                    "tile {t} level {}, from {better:?}: {f:?} {s:?}",
                    k + 1
                );
            }
        }
    }
}

/// A fresh folder of this test process.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("matmip-distill-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

#[test]
fn taught_levels_round_trip_through_the_run_folder() {
    let tiles = material_tiles(&generate(Pattern::Gravel, 64, 32, 2), TILE);
    let taught = teach(&options(3), &[Filter::SggxWeighted], &tiles, &mut |_, _| {});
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
    let tiles = material_tiles(&generate(Pattern::Rock, 64, 64, 3), TILE);
    // Without steps the oracle's levels are its start filter's,
    // sggx-weighted: the second base, which the gate starts at 12 % of, so
    // the network can reach the targets.
    let taught = teach(&options(0), &[Filter::SggxWeighted], &tiles, &mut |_, _| {});
    let options = TrainOptions {
        bases: vec![
            Filter::Toksvig(ToksvigVariant::Filament),
            Filter::SggxWeighted,
        ],
        l1: 0.0,
        distill: 1.0,
        steps: 40,
        batch: 4,
        learning_rate: 1e-2,
        final_learning_rate: 1e-2,
        gate_bias: 2.0,
        seed: 2,
        checkpoint_every: 100,
        validate_every: 100,
        ..tiny_run(&scratch("train"))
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
