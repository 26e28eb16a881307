//! The cascade's shapes and invariants, and a tiny training run that must
//! lower the loss; export and reload give the same outputs.

use burn::optim::{AdamConfig, GradientsParams};
use burn::store::{ModuleSnapshot, SafetensorsStore};
use matmip::brdf::BrdfModel;
use matmip::material::procedural::{generate, Pattern};
use matmip::mip::{Filter, ToksvigVariant};
use matmip::mipnet::Neighbours;
use matmip_trainer::cascade::{cascade, EPS};
use matmip_trainer::data::{base_levels, batch, level_tensor, material_tiles, Batch, Rng, Tile};
use matmip_trainer::floats;
use matmip_trainer::infer::mipnet_levels;
use matmip_trainer::loss::{base_loss, box_loss, mipnet_loss, Objective};
use matmip_trainer::model::{MipNet, NeighbourStart, FAST};
use matmip_trainer::tiles::TILE;

mod common;
use common::tiny_run;

const TOKSVIG: Filter = Filter::Toksvig(ToksvigVariant::Filament);
const GGX: Objective = Objective {
    brdf: BrdfModel::Ggx,
    l1: 1.0,
    perceptual: 0.5,
    flip: 0.5,
    mse: 0.0,
    relative_to_box: 0.0,
    relative_terms: 0.0,
};

fn training_tiles(pattern: Pattern) -> Vec<Tile> {
    material_tiles(&generate(pattern, 64, 64, 4), TILE)
}

/// A batch of grooves tiles over Toksvig, 4 pairs each: grooves are where
/// Toksvig differs from box.
fn grooves_batch() -> Batch {
    let tiles = training_tiles(Pattern::Grooves);
    let device = matmip_trainer::cpu_device();
    batch(BrdfModel::Ggx, &[TOKSVIG], &tiles, 4, &mut Rng(3), &device)
}

/// Box's and Toksvig's loss under `objective` on `b`.
fn box_and_toksvig(objective: Objective, b: &Batch) -> (f32, f32) {
    (
        floats(box_loss(objective, b, 4))[0],
        floats(base_loss(objective, b, 4))[0],
    )
}

#[test]
fn cascade_levels_have_the_right_shapes_and_stay_valid() {
    let device = matmip_trainer::cpu_device();
    let tiles = training_tiles(Pattern::Grooves);
    let net = MipNet::new(FAST, 1, Neighbours::NONE, 1, &device);
    let inputs: Vec<_> = tiles.iter().map(|t| &t.levels[0]).collect();
    let levels = cascade(
        &net,
        &level_tensor(&inputs, &device),
        &base_levels(&[TOKSVIG], &inputs, &device),
    );
    for (k, level) in levels.iter().enumerate() {
        let s = 32 >> (k + 1);
        assert_eq!(level.dims(), [4, s, s, 6]);
        let v = floats(level.clone());
        for t in v.chunks(6) {
            let (a, b, c) = (t[2], t[3], t[4]);
            assert!(
                (EPS..=1.0).contains(&a)
                    && (EPS..=1.0).contains(&b)
                    && c * c <= (1.0 - a) * (1.0 - b) + 1e-6,
                "{t:?}"
            );
            assert!(t[0] * t[0] + t[1] * t[1] <= 0.999 * 0.999 + 1e-5);
        }
    }
}

/// The cascade is local to aligned 32x32 blocks, so a network trained on
/// larger tiles (`matmip-train --tile-side 64`) computes on them what
/// inference, tile by 32x32 tile, computes on the whole material.
#[test]
fn a_large_tiles_cascade_is_the_whole_materials_inference() {
    let device = matmip_trainer::cpu_device();
    let (net, model) = MipNet::builtin(BrdfModel::Ggx, &device).expect("the built-in model");
    let m = generate(Pattern::Rock, 64, 64, 7);
    let tile = &material_tiles(&m, 2 * TILE)[0].levels[0];
    let levels = cascade(
        &net,
        &level_tensor(&[tile], &device),
        &base_levels(&model.bases, &[tile], &device),
    );
    let inferred = mipnet_levels(&net, &model.bases, &m, &device);
    for (k, level) in levels.iter().enumerate() {
        let texels = floats(level.clone());
        let whole = &inferred[k + 1];
        for (i, (n, s)) in whole.normal.iter().zip(&whole.roughness).enumerate() {
            let expected = [n[0], n[1], s.a, s.b, s.c];
            for (c, e) in expected.iter().enumerate() {
                let d = (texels[6 * i + c] - e).abs();
                assert!(d < 1e-5, "level {} texel {i} channel {c}: {d}", k + 1);
            }
        }
    }
}

/// Box's loss against itself under `relative(f)`: `at_zero` for f near 0
/// (`zero`), `at_large` times 1/f for a large f; and at f = `middle`
/// Toksvig's loss on the grooves, where it differs from box, is not box's.
fn check_relative_limits(
    relative: impl Fn(f32) -> Objective,
    zero: f32,
    at_zero: f32,
    at_large: f32,
    middle: f32,
) {
    let b = grooves_batch();
    let near_zero = floats(box_loss(relative(zero), &b, 4))[0];
    assert!(
        (near_zero - at_zero).abs() < 1e-4 * at_zero,
        "box relative to itself: {near_zero} against {at_zero}"
    );
    let large = floats(box_loss(relative(1e4), &b, 4))[0] * 1e4;
    assert!(
        (large - at_large).abs() < 1e-3 * at_large,
        "{large} against {at_large}"
    );
    let (boxed, toksvig) = box_and_toksvig(relative(middle), &b);
    assert!(
        (toksvig - boxed).abs() > 1e-4,
        "Toksvig {toksvig} against box {boxed}"
    );
}

#[test]
fn the_loss_relative_to_box_divides_each_tile_by_its_box_loss() {
    let relative = |floor| Objective {
        relative_to_box: floor,
        ..GGX
    };
    // Each tile and level is b / (b + floor): 1 for a floor near 0, the
    // plain mean over the floor for a large one.
    let plain = floats(box_loss(GGX, &grooves_batch(), 4))[0];
    check_relative_limits(relative, 1e-9, 1.0, plain, 0.02);
}

#[test]
fn relative_terms_divide_each_term_by_boxs() {
    let relative = |fraction| Objective {
        mse: 2.0,
        relative_terms: fraction,
        ..GGX
    };
    // Each term is b / (b + fraction mean(b)): the loss is the sum of the
    // weights for a fraction near 0, and over the fraction for a large one.
    let weights = GGX.l1 + GGX.perceptual + GGX.flip + 2.0;
    check_relative_limits(relative, 1e-7, weights, weights, 0.1);
}

#[test]
fn the_squared_error_term_squares_the_l1_terms_differences() {
    let b = grooves_batch();
    let only = |l1, mse| Objective {
        l1,
        perceptual: 0.0,
        flip: 0.0,
        mse,
        ..GGX
    };
    let l1 = floats(base_loss(only(1.0, 0.0), &b, 4))[0];
    let mse = floats(base_loss(only(0.0, 1.0), &b, 4))[0];
    let both = floats(base_loss(only(1.0, 1.0), &b, 4))[0];
    // Tone-mapped differences lie in (-1, 1): their squares are smaller
    // but not zero where Toksvig differs from the truth.
    assert!(mse > 0.0 && mse < l1, "MSE term {mse} against L1 term {l1}");
    assert!(
        (both - (l1 + mse)).abs() < 1e-5,
        "{both} against {l1} + {mse}"
    );
}

#[test]
fn a_tiny_run_lowers_the_loss() {
    let device = matmip_trainer::cpu_device().autodiff();
    let tiles = training_tiles(Pattern::Grooves);
    let b = batch(BrdfModel::Ggx, &[TOKSVIG], &tiles, 4, &mut Rng(3), &device);
    let mut net = MipNet::new(FAST, 1, Neighbours::NONE, 1, &device);
    let mut optim = AdamConfig::new().init();
    let first = floats(mipnet_loss(GGX, &net, &b, 4))[0];
    let baseline = floats(base_loss(GGX, &b, 4))[0];
    for _ in 0..80 {
        let loss = mipnet_loss(GGX, &net, &b, 4);
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = optim.step(1e-3, net, grads);
    }
    let last = floats(mipnet_loss(GGX, &net, &b, 4))[0];
    eprintln!("loss {first} -> {last} (Toksvig {baseline})");
    // The output layers start at zero: the untrained cascade is its base filter.
    assert!(
        (first - baseline).abs() < 1e-6,
        "untrained {first} vs Toksvig {baseline}"
    );
    assert!(
        last < 0.95 * first,
        "loss {first} -> {last} (Toksvig {baseline})"
    );
}

#[test]
fn export_and_reload_give_the_same_outputs() {
    let device = matmip_trainer::cpu_device().autodiff();
    let tiles = training_tiles(Pattern::Noise);
    let b = batch(BrdfModel::Ggx, &[TOKSVIG], &tiles, 2, &mut Rng(9), &device);
    // A few steps, so the weights (and the output layer) are no longer their init.
    let mut net = MipNet::new(FAST, 1, Neighbours::NONE, 1, &device);
    let mut optim = AdamConfig::new().init();
    for _ in 0..5 {
        let grads = GradientsParams::from_grads(mipnet_loss(GGX, &net, &b, 2).backward(), &net);
        net = optim.step(1e-3, net, grads);
    }
    let tmp =
        std::env::temp_dir().join(format!("matmip-export-{}.safetensors", std::process::id()));
    let mut store = SafetensorsStore::from_file(&tmp).overwrite(true);
    net.save_into(&mut store).expect("save");
    let mut loaded = MipNet::new(FAST, 1, Neighbours::NONE, 1, &device);
    loaded
        .load_from(&mut SafetensorsStore::from_file(&tmp))
        .expect("load");
    let _ = std::fs::remove_file(&tmp);
    let out = |n: &MipNet| floats(cascade(n, &b.level0, &b.bases)[2].clone());
    assert_eq!(out(&net), out(&loaded));
    assert_ne!(
        out(&net),
        out(&MipNet::new(FAST, 1, Neighbours::NONE, 1, &device)),
        "trained weights change the output"
    );
}

#[test]
fn training_checkpoints_resumes_and_exports() {
    use matmip_trainer::train::{train, TrainOptions};
    let out = std::env::temp_dir().join(format!("matmip-train-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let tiles = training_tiles(Pattern::Tiles);
    let mut options = TrainOptions {
        perceptual: 0.5,
        flip: 0.5,
        steps: 3,
        final_learning_rate: 1e-4,
        ..tiny_run(&out)
    };
    let v = train(
        &options,
        &tiles,
        &[],
        &tiles[..2],
        &[],
        serde_json::json!({"test": true}),
        &mut |_, _, _| {},
    )
    .expect("train");
    assert_eq!(v.iter().map(|v| v.step).collect::<Vec<_>>(), vec![2, 3]);
    // A run cut off after its last checkpoint (step 3) had logged step 4.
    let csv_path = out.join("loss.csv");
    let mut cut_off = std::fs::read_to_string(&csv_path).unwrap();
    cut_off.push_str("4,0.5,,\n");
    std::fs::write(&csv_path, cut_off).unwrap();
    options.steps = 5;
    let mut seen = vec![];
    train(
        &options,
        &tiles,
        &[],
        &tiles[..2],
        &[],
        serde_json::json!({"test": true}),
        &mut |s, _, _| seen.push(s),
    )
    .expect("resume");
    assert_eq!(seen, vec![4, 5], "the second run resumes after step 3");
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let steps: Vec<&str> = csv.lines().skip(1).map(|l| &l[..1]).collect();
    assert_eq!(
        steps,
        ["1", "2", "3", "4", "5"],
        "each step logged once:\n{csv}"
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("mipnet-ggx-fast.json")).unwrap())
            .unwrap();
    assert_eq!(meta["format_version"], matmip::mipnet::FORMAT_VERSION);
    // The learning rate falls by a cosine from --lr at step 1 to --lr-final at the last.
    let rates = [1, 3, 5].map(|s| options.learning_rate_at(s));
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(
        close(rates[0], 1e-3) && close(rates[1], 5.5e-4) && close(rates[2], 1e-4),
        "{rates:?}"
    );
    assert_eq!(meta["training"]["final_learning_rate"], 1e-4);
    assert_eq!(meta["base_filters"], serde_json::json!(["toksvig"]));
    assert_eq!(
        (meta["width_a"].as_u64(), meta["width_b"].as_u64()),
        (Some(64), Some(128))
    );
    assert!(meta["input_order"]
        .as_str()
        .is_some_and(|s| s.contains("row-major")));
    let weights = std::fs::read(out.join("mipnet-ggx-fast.safetensors")).unwrap();
    let n = u64::from_le_bytes(weights[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&weights[8..8 + n]).unwrap();
    // Linear weights are stored [in, out]: H_A's first layer is 30 x 64.
    let first = header
        .as_object()
        .unwrap()
        .iter()
        .find(|(k, _)| k.contains("a.layers.0.weight"))
        .expect("H_A first layer")
        .1;
    assert_eq!(first["shape"], serde_json::json!([30, 64]));
    let _ = std::fs::remove_dir_all(&out);
}

/// The model a GGX fast run of `options` on `tiles` exports (the first two
/// tiles also validate), its run folder removed.
fn trained_model(
    options: &matmip_trainer::train::TrainOptions,
    tiles: &[Tile],
) -> matmip::mipnet::Model {
    let _ = std::fs::remove_dir_all(&options.out);
    let no_groups: &[(String, Vec<matmip::Material>)] = &[];
    matmip_trainer::train::train(
        options,
        tiles,
        &[],
        &tiles[..2],
        no_groups,
        serde_json::json!({}),
        &mut |_, _, _| {},
    )
    .expect("train");
    let model = matmip::mipnet::Model::load(&options.out.join("mipnet-ggx-fast.safetensors"))
        .expect("load");
    let _ = std::fs::remove_dir_all(&options.out);
    model
}

/// `--loss-levels 1` trains H_A on level 1 alone: H_B, outside the step,
/// keeps the zero output layer it starts with (its levels stay the gated
/// bases), while H_A's moves.
#[test]
fn a_level_one_loss_leaves_h_b_untrained() {
    let out = std::env::temp_dir().join(format!("matmip-level-one-{}", std::process::id()));
    let options = matmip_trainer::train::TrainOptions {
        loss_levels: 1,
        ..tiny_run(&out)
    };
    let model = trained_model(&options, &training_tiles(Pattern::Rock));
    let output = |mlp: &matmip::mipnet::Mlp| mlp.layers.last().expect("layers").weight.clone();
    assert!(output(&model.b).iter().all(|w| *w == 0.0), "H_B moved");
    assert!(
        output(&model.a).iter().any(|w| *w != 0.0),
        "H_A did not move"
    );
}

#[test]
fn untrained_whole_material_inference_is_the_base_filter() {
    use matmip_trainer::infer::mipnet_levels;
    let device = matmip_trainer::cpu_device();
    let m = generate(Pattern::Cellular, 96, 64, 2);
    let levels = mipnet_levels(
        &MipNet::new(FAST, 1, Neighbours::NONE, 1, &device),
        &[TOKSVIG],
        &m,
        &device,
    );
    let boxed = matmip::mip::pyramid_cpu(TOKSVIG, &m);
    for k in 1..=5 {
        let worst = levels[k]
            .normal
            .iter()
            .zip(&boxed[k].normal)
            .map(|(a, b)| (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f32::max))
            .fold(0.0, f32::max);
        assert!(worst < 1e-5, "level {k}: {worst}");
        let rough = levels[k]
            .roughness
            .iter()
            .zip(&boxed[k].roughness)
            .map(|(a, b)| {
                (a.a - b.a)
                    .abs()
                    .max((a.b - b.b).abs())
                    .max((a.c - b.c).abs())
            })
            .fold(0.0, f32::max);
        assert!(rough < 1e-5, "level {k}: roughness {rough}");
    }
}

/// The largest |weight| of H_A's first or last layer after `tiny_run`'s
/// two steps on rock, with `change` applied to its options; `run` names the
/// run folder.
fn largest_h_a_weight(
    run: &str,
    last_layer: bool,
    change: impl FnOnce(&mut matmip_trainer::train::TrainOptions),
) -> f32 {
    let out = std::env::temp_dir().join(format!("matmip-{run}-{}", std::process::id()));
    let mut options = tiny_run(&out);
    change(&mut options);
    let model = trained_model(&options, &training_tiles(Pattern::Rock));
    let layers = &model.a.layers;
    let layer = if last_layer {
        layers.last()
    } else {
        layers.first()
    };
    let weights = &layer.expect("layers").weight;
    weights.iter().fold(0.0f32, |m, w| m.max(w.abs()))
}

/// `--adam-epsilon` reaches the optimiser: with an epsilon far above every
/// gradient, Adam's steps shrink to the gradient over it, and H_A's output
/// layer (zero at the start) barely leaves zero, where the default moves it.
#[test]
fn a_large_adam_epsilon_shrinks_the_steps() {
    let output_weight = |epsilon: f32| {
        largest_h_a_weight(&format!("epsilon-{epsilon}"), true, |o| {
            o.adam_epsilon = epsilon
        })
    };
    let default = output_weight(matmip_trainer::train::ADAM_EPSILON);
    let large = output_weight(1e6);
    assert!(
        default > 1e-5 && large < default * 1e-3,
        "H_A's output layer after two steps: {default} (default epsilon), {large} (1e6)"
    );
}

/// `--weight-decay` reaches the optimiser: at learning rate 1e-3, a decay
/// of 500 halves every weight at each step, so after two steps H_A's first
/// layer is about a quarter of the plain run's (Adam's own steps are 1e-3).
#[test]
fn a_weight_decay_shrinks_the_weights() {
    let first_weight = |decay: f32| {
        largest_h_a_weight(&format!("decay-{decay}"), false, |o| o.weight_decay = decay)
    };
    let plain = first_weight(0.0);
    let decayed = first_weight(500.0);
    assert!(
        plain > 0.05 && (decayed / plain - 0.25).abs() < 0.05,
        "H_A's first layer after two steps: {plain} (Adam), {decayed} (decay 500)"
    );
}

#[test]
fn neighbours_come_from_the_texels_own_tile() {
    use matmip_trainer::cascade::neighbour_rows;
    let device = matmip_trainer::cpu_device();
    // Level 3 of two 32x32 tiles side by side: two 4x4 tiles, one channel
    // holding the texel's index x + 8 y.
    let values: Vec<f32> = (0..32).map(|i| i as f32).collect();
    let level =
        burn::tensor::Tensor::<1>::from_floats(values.as_slice(), &device).reshape([1, 4, 8, 1]);
    let rows = floats(neighbour_rows(&level, 3));
    let around = |x: usize, y: usize| rows[(y * 8 + x) * 8..(y * 8 + x + 1) * 8].to_vec();
    // Inside a tile: the 3x3 neighbourhood without its centre, row-major.
    assert_eq!(around(1, 1), [0., 1., 2., 8., 10., 16., 17., 18.]);
    // At the tile's corner the edge texel repeats.
    assert_eq!(around(0, 0), [0., 0., 1., 0., 1., 8., 8., 9.]);
    // The last column of the first tile does not see the second tile.
    assert_eq!(around(3, 1), [2., 3., 3., 10., 11., 18., 19., 19.]);
    // The first column of the second tile does not see the first.
    assert_eq!(around(4, 1), [4., 4., 5., 12., 13., 20., 20., 21.]);
}

/// `--neighbours-from-zero`: the first layers' weights of the neighbour
/// inputs start at zero and every other weight as the same seed's network
/// without neighbours draws it.
#[test]
fn a_zero_neighbour_start_is_the_network_without_neighbours() {
    let device = matmip_trainer::cpu_device();
    let plain = MipNet::new(FAST, 2, Neighbours::NONE, 4, &device);
    let zero = MipNet::starting(FAST, 2, Neighbours::BOTH, NeighbourStart::Zero, 4, &device);
    let drawn = MipNet::new(FAST, 2, Neighbours::BOTH, 4, &device);
    for (p, z, d) in [(&plain.a, &zero.a, &drawn.a), (&plain.b, &zero.b, &drawn.b)] {
        for (i, (lp, lz)) in p.layers.iter().zip(&z.layers).enumerate() {
            let (wp, wz) = (floats(lp.weight.val()), floats(lz.weight.val()));
            let kept = wp.len();
            assert_eq!(wp, wz[..kept], "layer {i}: the weights of the own inputs");
            assert!(
                wz[kept..].iter().all(|&w| w == 0.0),
                "layer {i}: neighbours"
            );
            let bias = |l: &burn::nn::Linear| floats(l.bias.as_ref().expect("bias").val());
            assert_eq!(bias(lp), bias(lz), "layer {i}: biases");
        }
        let first = floats(d.layers[0].weight.val());
        assert!(
            first[first.len() - 8..].iter().any(|&w| w != 0.0),
            "drawn neighbours"
        );
    }
}
