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

/// The materials of the endpoint test: every loadable material of the data
/// sets in `MATMIP_MORPH_DATA` (folders holding the `index.json` of
/// `scripts/fetch-training-data`, separated by `:`), else the bundled
/// sample and every procedural pattern; each cut to its top-left `side^2`.
fn endpoint_materials(side: u32) -> Vec<(String, matmip::Material)> {
    use matmip::material::{load_folder, LoadOptions};
    let cut = |m: matmip::Material| m.crop(0, 0, side.min(m.width), side.min(m.height));
    let Ok(sets) = std::env::var("MATMIP_MORPH_DATA") else {
        let sample =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/data/bricks");
        let (bricks, _) = load_folder(&sample, &LoadOptions::default()).expect("bundled sample");
        let mut all = vec![("bricks".to_string(), cut(bricks))];
        for (i, p) in Pattern::ALL.iter().enumerate() {
            all.push((p.name().to_string(), generate(*p, side, side, 7 + i as u32)));
        }
        return all;
    };
    let mut all = vec![];
    for set in sets.split(':') {
        let index: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(std::path::Path::new(set).join("index.json"))
                .expect("the data set's index.json"),
        )
        .expect("index.json is JSON");
        for m in index["materials"].as_array().expect("a materials list") {
            let folder = m["folder"].as_str().expect("a folder");
            if let Ok((material, _)) = load_folder(folder.as_ref(), &LoadOptions::default()) {
                all.push((folder.to_string(), cut(material)));
            }
        }
    }
    all
}

/// The largest difference between the 8-bit sRGB codes of two materials'
/// colors, and between their heights and metallic values.
fn endpoint_errors(out: &matmip::Material, want: &matmip::Material) -> (f32, f32) {
    use matmip::material::linear_to_srgb;
    let codes = out
        .base_color
        .iter()
        .zip(&want.base_color)
        .flat_map(|(x, y)| {
            (0..3).map(move |c| 255.0 * (linear_to_srgb(x[c]) - linear_to_srgb(y[c])).abs())
        })
        .fold(0.0, f32::max);
    let scalars = out
        .height_map
        .iter()
        .zip(&want.height_map)
        .chain(out.metallic.iter().zip(&want.metallic))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    (codes, scalars)
}

/// Alpha 0 gives A and alpha 1 gives B, on the CPU and the GPU, in both
/// directions of a pair, over real materials (see [`endpoint_materials`]);
/// each material is paired with the next under a smooth non-trivial grid.
/// Colors stay within one 8-bit code, heights and metallic within 1e-3.
#[test]
fn alpha_zero_and_one_give_the_inputs_on_every_material() {
    use matmip::morph::Grid;
    let materials = endpoint_materials(128);
    assert!(materials.len() >= 2, "{} materials", materials.len());
    let mut grid = Grid::identity(9);
    let tau = std::f32::consts::TAU;
    grid.nodes.iter_mut().for_each(|p| {
        let s = (tau * p.x * 0.5).sin() * (tau * p.y * 0.5).sin();
        *p += 0.03 * s * glam::Vec2::new((tau * p.y).cos(), (tau * p.x).sin());
    });
    let mut failures = vec![];
    with_context(test_options(), |ctx| {
        for (i, (name_a, a)) in materials.iter().enumerate() {
            let (name_b, b) = &materials[(i + 1) % materials.len()];
            let b = b.crop(0, 0, b.width.min(a.width), b.height.min(a.height));
            let a = a.crop(0, 0, b.width, b.height);
            for (x, y, names) in [(&a, &b, (name_a, name_b)), (&b, &a, (name_b, name_a))] {
                let pair = Pair::with_grid(x.clone(), y.clone(), grid.clone(), ColorSpace::Rgb);
                for (alpha, want) in [(0.0, x), (1.0, y)] {
                    let alpha = Alpha::Uniform(alpha);
                    let cpu = morph_cpu(&pair, &alpha).expect("CPU morph");
                    let gpu = morph_gpu(ctx, &pair, &alpha).expect("GPU morph").0;
                    for (backend, out) in [("CPU", cpu), ("GPU", gpu)] {
                        let (codes, scalars) = endpoint_errors(&out, want);
                        if codes > 1.0 || scalars > 1e-3 {
                            failures.push(format!(
                                "{} -> {} at {alpha:?} on the {backend}: {codes} codes, {scalars} height/metallic",
                                names.0, names.1
                            ));
                        }
                    }
                }
            }
        }
    });
    assert!(
        failures.is_empty(),
        "{} of {} materials:\n{}",
        failures.len(),
        materials.len(),
        failures.join("\n")
    );
    println!(
        "{} materials, both directions, alpha 0 and 1, CPU and GPU",
        materials.len()
    );
}
