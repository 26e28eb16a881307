//! The morph passes on the GPU vs their CPU references, at real sizes, with
//! a solved transport grid, a per-texel ratio map and both color spaces.

use matmip::material::procedural::{generate, Pattern};
use matmip::morph::{
    linear_blend_cpu, linear_blend_gpu, morph_cpu, morph_gpu, warp_grid, Alpha, ColorSpace,
    ContourOptions, Grey, Pair, TransportOptions,
};
use matmip_tests::{max_difference, test_options, with_context};

/// The same f32 operations; differences come from FMA contraction and the
/// GPU's acos/sin, above all in the 16 fixed-point steps of the inverse warp:
/// a position that differs by 1e-6 in uv (f32 rounding) is 5e-4 texels at
/// 512, and the procedural maps step by up to 1 from one texel to the next.
const TOLERANCE: f32 = 2e-3;

#[test]
fn the_morph_pass_matches_its_cpu_reference() {
    let a = generate(Pattern::Bricks, 512, 256, 3);
    let b = generate(Pattern::Tiles, 384, 384, 4);
    let warp = warp_grid(
        &a,
        &b,
        ("bricks", "tiles"),
        &ContourOptions::default(),
        &TransportOptions {
            n: 65,
            ..Default::default()
        },
    )
    .expect("warp grid");
    let ratio_map = Alpha::Map(Grey {
        width: 64,
        height: 32,
        values: (0..64 * 32).map(|i| (i % 64) as f32 / 63.0).collect(),
    });
    for space in [ColorSpace::Rgb, ColorSpace::YCbCr] {
        let pair = Pair::with_grid(a.clone(), b.clone(), warp.grid.clone(), space);
        for (name, alpha) in [
            ("0", Alpha::Uniform(0.0)),
            ("0.5", Alpha::Uniform(0.5)),
            ("1", Alpha::Uniform(1.0)),
            ("map", ratio_map.clone()),
        ] {
            let cpu = morph_cpu(&pair, &alpha).expect("CPU morph");
            let gpu = with_context(test_options(), |ctx| {
                morph_gpu(ctx, &pair, &alpha).expect("GPU morph").0
            });
            let d = max_difference(&gpu, &cpu);
            assert!(
                d <= TOLERANCE,
                "{space:?} alpha {name}: max difference {d} > {TOLERANCE}"
            );
        }
    }
}

#[test]
fn the_linear_blend_matches_its_cpu_reference() {
    let a = generate(Pattern::Weave, 300, 200, 1);
    let b = generate(Pattern::Noise, 150, 100, 2);
    let cpu = linear_blend_cpu(&a, &b, 0.4);
    let gpu = with_context(test_options(), |ctx| {
        linear_blend_gpu(ctx, &a, &b, 0.4).expect("GPU blend").0
    });
    let d = max_difference(&gpu, &cpu);
    assert!(d <= 1e-5, "max difference {d}");
}

#[test]
fn bands_under_a_small_binding_limit_give_the_whole_map_result() {
    let a = generate(Pattern::Weave, 256, 192, 3);
    let b = generate(Pattern::Cellular, 200, 200, 4);
    let warp = warp_grid(
        &a,
        &b,
        ("weave", "cellular"),
        &ContourOptions::default(),
        &TransportOptions {
            n: 33,
            ..Default::default()
        },
    )
    .expect("warp grid");
    let pair = Pair::with_grid(a, b, warp.grid, ColorSpace::Rgb);
    let alpha = Alpha::Uniform(0.6);
    let whole = with_context(test_options(), |ctx| {
        morph_gpu(ctx, &pair, &alpha).expect("GPU morph").0
    });
    // 64 KiB: 4096 texels per binding, so bands of a few rows.
    let small = matmip::ContextOptions {
        max_binding_bytes: Some(64 << 10),
        ..test_options()
    };
    let banded = with_context(small, |ctx| {
        morph_gpu(ctx, &pair, &alpha).expect("banded GPU morph").0
    });
    let d = max_difference(&banded, &whole);
    assert!(d <= 1e-6, "banded vs whole: max difference {d}");
    let d = max_difference(&whole, &morph_cpu(&pair, &alpha).expect("CPU morph"));
    assert!(d <= TOLERANCE, "GPU vs CPU: max difference {d}");
    let (a, b) = (&pair.a.material, &pair.b.material);
    let banded = with_context(
        matmip::ContextOptions {
            max_binding_bytes: Some(64 << 10),
            ..test_options()
        },
        |ctx| linear_blend_gpu(ctx, a, b, 0.3).expect("banded blend").0,
    );
    let d = max_difference(&banded, &linear_blend_cpu(a, b, 0.3));
    assert!(d <= 1e-5, "banded linear blend vs CPU: max difference {d}");
}
