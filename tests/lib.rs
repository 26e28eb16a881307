//! Shared helpers of the headless Vulkan integration tests: every test runs
//! on a context with the validation layer required, and fails on any
//! validation message, including leak reports at teardown.

use matmip::{Context, ContextOptions, Material, Validation};

/// Options of a test context: validation required.
pub fn test_options() -> ContextOptions {
    ContextOptions {
        validation: Validation::Required,
        ..ContextOptions::default()
    }
}

/// Runs `f` on a fresh validated context, then tears it down and fails if
/// the validation layer reported anything.
pub fn with_context<T>(options: ContextOptions, f: impl FnOnce(&Context) -> T) -> T {
    let ctx = Context::new(&options).expect("a Vulkan device (lavapipe) with the validation layer");
    assert!(
        ctx.validation_enabled(),
        "the validation layer must be active in tests"
    );
    let log = ctx.validation_log();
    let out = f(&ctx);
    drop(ctx);
    let messages = log.messages();
    assert!(
        messages.is_empty(),
        "validation reported {} message(s):\n{}",
        messages.len(),
        messages.join("\n")
    );
    out
}

/// Largest absolute difference between two materials over every channel.
pub fn max_difference(a: &Material, b: &Material) -> f32 {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "level sizes differ"
    );
    let mut d = 0.0f32;
    for i in 0..a.texels() {
        for k in 0..3 {
            d = d.max((a.base_color[i][k] - b.base_color[i][k]).abs());
            d = d.max((a.normal[i][k] - b.normal[i][k]).abs());
        }
        let (s, t) = (a.roughness[i], b.roughness[i]);
        d = d
            .max((s.a - t.a).abs())
            .max((s.b - t.b).abs())
            .max((s.c - t.c).abs());
        d = d.max((a.metallic[i] - b.metallic[i]).abs());
        d = d.max((a.height_map[i] - b.height_map[i]).abs());
    }
    d
}

/// A MIPNet over `bases` with every layer drawn uniform in +-1/sqrt(fan-in)
/// from `seed`, the output layer included, so that its gates and deltas
/// vary from texel to texel (what a trained blend of bases does).
pub fn random_model(bases: &[matmip::mip::Filter], seed: u64) -> matmip::mipnet::Model {
    use matmip::mipnet::{a_inputs, b_inputs, net_outputs, Layer, Mlp, Model};
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut uniform = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut mlp = |dims: &[usize]| Mlp {
        layers: dims
            .windows(2)
            .map(|d| {
                let bound = 1.0 / (d[0] as f32).sqrt();
                let mut draw = |n| (0..n).map(|_| bound * (2.0 * uniform() - 1.0)).collect();
                Layer {
                    inputs: d[0],
                    outputs: d[1],
                    weight: draw(d[0] * d[1]),
                    bias: draw(d[1]),
                }
            })
            .collect(),
    };
    let k = bases.len();
    let a = mlp(&[a_inputs(k), 16, 16, net_outputs(k)]);
    let b = mlp(&[b_inputs(k), 32, 32, 32, net_outputs(k)]);
    Model::from_networks(matmip::brdf::BrdfModel::Ggx, bases.to_vec(), a, b, "random")
        .expect("the shapes of the format")
}
