//! The trainer's forward pass and the SDK's MIPNet inference (the reference
//! and the CPU backend) agree: on the shipped models, and after an export
//! from the trainer (a gate over two bases, H_A with and without its
//! neighbours) loaded by the SDK.

use burn::store::{ModuleSnapshot, SafetensorsStore};
use matmip::brdf::BrdfModel;
use matmip::material::procedural::{generate, Pattern};
use matmip::mipnet::{pyramid_batched, pyramid_cpu, Model, Neighbours};
use matmip::Material;
use matmip_trainer::infer::mipnet_levels;
use matmip_trainer::model::{MipNet, FAST};
use matmip_trainer::tiles::TILE;

mod common;
use common::tiny_run;

/// Both run the same f32 maths with different summation orders (burn's
/// matmul vs the SDK's loops), carried down five levels.
const TOLERANCE: f32 = 1e-4;

fn worst(a: &Material, b: &Material) -> f32 {
    let n = a
        .normal
        .iter()
        .zip(&b.normal)
        .map(|(x, y)| (0..3).map(|i| (x[i] - y[i]).abs()).fold(0.0, f32::max));
    let t = a.roughness.iter().zip(&b.roughness).map(|(x, y)| {
        (x.a - y.a)
            .abs()
            .max((x.b - y.b).abs())
            .max((x.c - y.c).abs())
    });
    n.chain(t).fold(0.0, f32::max)
}

fn assert_agree(net: &MipNet, model: &Model, m: &Material) {
    let device = matmip_trainer::cpu_device();
    let trainer = mipnet_levels(net, &model.bases, m, &device);
    let reference = pyramid_cpu(model, m);
    let backend = pyramid_batched(model, m.clone(), &mut |_, _| {});
    for (what, sdk) in [("reference", reference), ("CPU backend", backend)] {
        for k in 1..=5 {
            let d = worst(&trainer[k], &sdk[k]);
            assert!(
                d <= TOLERANCE,
                "{what}, level {k} ({}x{}): max difference {d} > {TOLERANCE}",
                sdk[k].width,
                sdk[k].height
            );
        }
    }
}

#[test]
fn shipped_models_run_the_same_in_trainer_and_sdk() {
    let device = matmip_trainer::cpu_device();
    for brdf in [
        BrdfModel::Ggx,
        BrdfModel::Beckmann,
        BrdfModel::AshikhminShirley,
    ] {
        let (net, model) = MipNet::builtin(brdf, &device).expect("the built-in model");
        assert_agree(&net, &model, &generate(Pattern::Grooves, 128, 128, 11));
    }
}

#[test]
fn a_trainer_export_loads_in_the_sdk_with_the_same_outputs() {
    for neighbours in [Neighbours::NONE, Neighbours::A, Neighbours::BOTH] {
        export_and_compare(neighbours);
    }
}

fn export_and_compare(neighbours: Neighbours) {
    use matmip_trainer::train::{train, TrainOptions};
    let out = std::env::temp_dir().join(format!(
        "matmip-parity-{}-{}{}",
        std::process::id(),
        neighbours.a as u8,
        neighbours.b as u8
    ));
    let _ = std::fs::remove_dir_all(&out);
    let tiles: Vec<_> =
        matmip_trainer::data::material_tiles(&generate(Pattern::Weave, 64, 64, 2), TILE);
    // Two bases: the gate's softmax runs in both, after three steps away from zero.
    let bases = vec![
        matmip::mip::Filter::from_name("toksvig").unwrap(),
        matmip::mip::Filter::SggxLinear,
    ];
    let options = TrainOptions {
        bases: bases.clone(),
        steps: 3,
        learning_rate: 1e-2,
        final_learning_rate: 1e-2,
        gate_bias: 1.0,
        neighbours,
        seed: 3,
        checkpoint_every: 10,
        validate_every: 10,
        ..tiny_run(&out)
    };
    train(
        &options,
        &tiles,
        &[],
        &tiles[..2],
        &[],
        serde_json::json!({"test": true}),
        &mut |_, _, _| {},
    )
    .expect("train");
    let weights = out.join("mipnet-ggx-fast.safetensors");
    let model = Model::load(&weights).expect("the SDK loads the trainer's export");
    assert_eq!((&model.bases, model.neighbours), (&bases, neighbours));
    let device = matmip_trainer::cpu_device();
    let mut net = MipNet::new(FAST, bases.len(), neighbours, 1, &device);
    net.load_from(&mut SafetensorsStore::from_file(&weights))
        .expect("reload");
    // Three 32x32 tiles by two: the neighbours' seams at the tiles' edges.
    assert_agree(&net, &model, &generate(Pattern::Cellular, 96, 64, 5));
    let _ = std::fs::remove_dir_all(&out);
}
