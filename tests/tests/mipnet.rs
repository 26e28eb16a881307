//! MIPNet on the GPU vs its CPU reference and the CPU backend, at real, odd
//! and tiled sizes.

use matmip::brdf::BrdfModel;
use matmip::material::procedural::{generate, Pattern};
use matmip::mip::Filter;
use matmip::mipnet::{
    pyramid_batched, pyramid_cpu, pyramid_gpu, GpuOptions, Model, Neighbours, Precision,
};
use matmip::{ContextOptions, Material};
use matmip_tests::{max_difference, test_options, with_context};

/// GPU vs CPU: the same f32 operations in nearly the same order; differences
/// come from FMA contraction and the GPU's sqrt/division, amplified through
/// up to four layers and carried down the cascade.
const TOLERANCE: f32 = 1e-4;

/// The f32 path, the reference.
const F32: GpuOptions = GpuOptions {
    tile: None,
    chunk: None,
    precision: Some(Precision::F32),
};

fn gpu(options: ContextOptions, model: &Model, m: &Material, run: GpuOptions) -> Vec<Material> {
    with_context(options, |ctx| {
        pyramid_gpu(ctx, model, m, &run, &mut |_, _| {})
            .expect("GPU MIPNet")
            .levels
    })
}

fn assert_close(a: &[Material], b: &[Material], tolerance: f32, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: level count");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        let d = max_difference(x, y);
        assert!(
            d <= tolerance,
            "{what}: level {k} ({}x{}): max difference {d} > {tolerance}",
            x.width,
            x.height
        );
    }
}

#[test]
fn gpu_matches_the_cpu_reference_on_a_real_sized_material() {
    let model = Model::builtin(BrdfModel::Ggx).unwrap();
    let m = generate(Pattern::Grooves, 512, 256, 7);
    assert_close(
        &gpu(test_options(), &model, &m, F32),
        &pyramid_cpu(&model, &m),
        TOLERANCE,
        "grooves 512x256",
    );
}

#[test]
fn odd_and_thin_sizes_match_the_cpu_reference() {
    let model = Model::builtin(BrdfModel::Ggx).unwrap();
    for (w, h) in [(333, 171), (37, 5), (9, 1)] {
        let m = generate(Pattern::Bricks, w, h, 3);
        assert_close(
            &gpu(test_options(), &model, &m, F32),
            &pyramid_cpu(&model, &m),
            TOLERANCE,
            &format!("bricks {w}x{h}"),
        );
    }
}

#[test]
fn tiles_give_the_whole_map_result() {
    let model = Model::builtin(BrdfModel::Ggx).unwrap();
    let m = generate(Pattern::ScratchedMetal, 300, 200, 5);
    let whole = gpu(test_options(), &model, &m, F32);
    for tile in [32, 64] {
        // The same kernels on the same texels: equal up to the last bit is expected, 1e-6 allowed.
        assert_close(
            &gpu(
                test_options(),
                &model,
                &m,
                GpuOptions {
                    tile: Some(tile),
                    ..F32
                },
            ),
            &whole,
            1e-6,
            &format!("tile {tile}"),
        );
    }
    // Levels in chunks of 128 texels, and a device binding limit small enough to force tiles and chunks.
    assert_close(
        &gpu(
            test_options(),
            &model,
            &m,
            GpuOptions {
                chunk: Some(128),
                ..F32
            },
        ),
        &whole,
        1e-6,
        "chunks of 128",
    );
    let small = ContextOptions {
        max_binding_bytes: Some(256 << 10),
        ..test_options()
    };
    assert_close(
        &gpu(small, &model, &m, F32),
        &whole,
        1e-6,
        "256 KiB bindings",
    );
}

#[test]
fn the_cpu_backend_matches_the_gpu_and_the_reference() {
    let model = Model::builtin(BrdfModel::Ggx).unwrap();
    for (pattern, w, h) in [
        (Pattern::Grooves, 512, 256),
        (Pattern::Bricks, 333, 171),
        (Pattern::Weave, 9, 1),
    ] {
        let m = generate(pattern, w, h, 4);
        let backend = pyramid_batched(&model, m.clone(), &mut |_, _| {});
        assert_close(
            &backend,
            &pyramid_cpu(&model, &m),
            TOLERANCE,
            &format!("{w}x{h} vs the reference"),
        );
        let tiled = GpuOptions {
            tile: Some(64),
            ..F32
        };
        assert_close(
            &backend,
            &gpu(test_options(), &model, &m, tiled),
            TOLERANCE,
            &format!("{w}x{h} vs the GPU in 64-texel tiles"),
        );
    }
}

/// The CPU backend and the GPU (32-texel tiles, 64-texel chunks) against
/// the CPU reference on `m`.
fn assert_every_path_agrees(model: &Model, m: &Material, what: &str) {
    let reference = pyramid_cpu(model, m);
    assert_close(
        &pyramid_batched(model, m.clone(), &mut |_, _| {}),
        &reference,
        TOLERANCE,
        &format!("{what}: CPU backend vs the reference"),
    );
    let tiled = GpuOptions {
        tile: Some(32),
        chunk: Some(64),
        ..F32
    };
    assert_close(
        &gpu(test_options(), model, m, tiled),
        &reference,
        TOLERANCE,
        &format!("{what}: GPU in 32-texel tiles vs the reference"),
    );
}

#[test]
fn gated_models_of_two_and_four_bases_agree_on_every_path() {
    let toksvig = Filter::from_name("toksvig").unwrap();
    let sggx = Filter::from_name("sggx-linear").unwrap();
    let lean = Filter::from_name("lean").unwrap();
    for bases in [vec![toksvig, sggx], vec![Filter::Box, toksvig, lean, sggx]] {
        let model = Model::random(bases.clone(), Neighbours::NONE, bases.len() as u64).unwrap();
        for (pattern, w, h) in [(Pattern::Grooves, 256, 128), (Pattern::Bricks, 67, 37)] {
            let what = format!("{} bases, {w}x{h}", bases.len());
            assert_every_path_agrees(&model, &generate(pattern, w, h, 5), &what);
        }
    }
}

#[test]
fn models_that_see_their_neighbours_agree_on_every_path_and_in_tiles() {
    let bases = vec![Filter::AlbedoWeighted, Filter::SggxWeighted];
    for (neighbours, seed) in [(Neighbours::A, 11), (Neighbours::BOTH, 12)] {
        let model = Model::random(bases.clone(), neighbours, seed).unwrap();
        assert_eq!(model.neighbours, neighbours);
        for (pattern, w, h) in [(Pattern::Grooves, 256, 128), (Pattern::Bricks, 101, 67)] {
            let m = generate(pattern, w, h, 6);
            let what = format!("{neighbours:?}, {w}x{h}");
            assert_every_path_agrees(&model, &m, &what);
            // Neighbours stay in their 32x32 tile: 32-texel tiles give the
            // whole map's result on the same kernels.
            assert_close(
                &gpu(test_options(), &model, &m, F32),
                &gpu(
                    test_options(),
                    &model,
                    &m,
                    GpuOptions {
                        tile: Some(32),
                        ..F32
                    },
                ),
                1e-6,
                &format!("{what}: the whole map vs 32-texel tiles"),
            );
        }
        // Tiles narrower than the neighbours' would cut them.
        let m = generate(Pattern::Noise, 64, 64, 1);
        with_context(test_options(), |ctx| {
            let run = GpuOptions {
                tile: Some(16),
                ..F32
            };
            let Err(e) = pyramid_gpu(ctx, &model, &m, &run, &mut |_, _| {}) else {
                panic!("{neighbours:?}: 16-texel tiles gave a pyramid, not an error");
            };
            assert!(e.to_string().contains("neighbours"), "{e}");
        });
    }
}

#[test]
fn bad_tile_and_chunk_sizes_are_errors() {
    let model = Model::builtin(BrdfModel::Ggx).unwrap();
    let m = generate(Pattern::Noise, 64, 64, 1);
    with_context(test_options(), |ctx| {
        for run in [
            GpuOptions {
                tile: Some(48),
                ..F32
            },
            GpuOptions {
                chunk: Some(100),
                ..F32
            },
        ] {
            let Err(e) = pyramid_gpu(ctx, &model, &m, &run, &mut |_, _| {}) else {
                panic!("{run:?} gave a pyramid, not an error");
            };
            assert!(matches!(e, matmip::Error::InvalidArgument(_)), "{e}");
        }
    });
}

#[test]
fn f16_storage_stays_close_to_the_f32_reference() {
    let model = Model::builtin(BrdfModel::Ggx).unwrap();
    let m = generate(Pattern::Grooves, 256, 192, 7);
    let f16 = GpuOptions {
        precision: Some(Precision::F16),
        ..F32
    };
    // Weights and activations rounded to half precision (relative 2^-11),
    // carried through four layers and down the cascade: 1e-2 absolute
    // (measured with the shipped model: 1.6e-4 at level 1, 5.5e-3 at level 4).
    assert_close(
        &gpu(test_options(), &model, &m, f16),
        &pyramid_cpu(&model, &m),
        F16_TOLERANCE,
        "f16 grooves 256x192",
    );
}

/// Tolerance of the f16 storage path against the CPU reference.
const F16_TOLERANCE: f32 = 1e-2;
