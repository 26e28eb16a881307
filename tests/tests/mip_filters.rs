//! GPU mip chains vs their CPU references, for every filter.

use matmip::material::procedural::bricks;
use matmip::mip::{pyramid_cpu, pyramid_gpu, Filter};
use matmip::{ContextOptions, Material, RoughnessTensor};
use matmip_tests::{max_difference, test_options, with_context};

/// Tolerance of the box chain: both sum in f32 in nearly the same order;
/// differences come from FMA contraction and the GPU's normalize/division.
const TOLERANCE: f32 = 2e-6;

/// Tolerance of the encoded filters, whose decoding takes square roots,
/// divisions and (SGGX) a Jacobi eigen-solve in f32 on both sides.
const ENCODED_TOLERANCE: f32 = 1e-4;

fn compare_filter(options: ContextOptions, filter: Filter, m: &Material, tolerance: f32) {
    let cpu = pyramid_cpu(filter, m);
    let gpu = with_context(options, |ctx| {
        pyramid_gpu(ctx, filter, m).expect("GPU pyramid")
    });
    assert_eq!(gpu.levels.len(), cpu.len());
    for (k, (g, c)) in gpu.levels.iter().zip(&cpu).enumerate() {
        let d = max_difference(g, c);
        assert!(
            d <= tolerance,
            "{}: level {k} ({}x{}): max difference {d} > {tolerance}",
            filter.name(),
            g.width,
            g.height
        );
    }
}

fn compare(options: ContextOptions, m: &Material) {
    compare_filter(options, Filter::Box, m, TOLERANCE);
}

#[test]
fn every_filter_matches_its_cpu_reference() {
    let m = bricks(1024, 512, 21);
    for filter in Filter::ALL.into_iter().filter(|&f| f != Filter::Box) {
        compare_filter(test_options(), filter, &m, ENCODED_TOLERANCE);
    }
}

#[test]
fn encoded_filters_handle_odd_sizes_and_bands() {
    let options = ContextOptions {
        max_binding_bytes: Some(32 << 10),
        ..test_options()
    };
    for filter in [
        Filter::Toksvig(matmip::mip::ToksvigVariant::Filament),
        Filter::Lean,
        Filter::SggxLinear,
        Filter::SggxWeighted,
        Filter::AlbedoWeighted,
    ] {
        compare_filter(
            options.clone(),
            filter,
            &bricks(333, 171, 4),
            ENCODED_TOLERANCE,
        );
    }
}

#[test]
fn gpu_matches_cpu_on_a_2k_material() {
    compare(test_options(), &bricks(2048, 1024, 11));
}

#[test]
fn gpu_matches_cpu_on_odd_non_square_sizes() {
    compare(test_options(), &bricks(1001, 333, 5));
    compare(test_options(), &bricks(7, 1, 2));
}

#[test]
fn banded_dispatches_match_whole_ones() {
    // A 64 KiB binding cap splits every large level into many bands.
    let options = ContextOptions {
        max_binding_bytes: Some(64 << 10),
        ..test_options()
    };
    compare(options, &bricks(777, 515, 3));
}

#[test]
fn staging_transfers_match_direct_ones() {
    // The discrete-GPU path: every upload and download through a staging buffer.
    let options = ContextOptions {
        force_staging: true,
        ..test_options()
    };
    compare(options, &bricks(640, 360, 8));
}

#[test]
fn box_of_a_constant_material_is_the_material() {
    let m = Material::constant(
        97,
        64,
        [0.2, 0.4, 0.6],
        [0.6, 0.0, 0.8],
        RoughnessTensor {
            a: 0.3,
            b: 0.1,
            c: 0.05,
        },
        0.25,
        0.7,
    );
    let pyramid = with_context(test_options(), |ctx| {
        pyramid_gpu(ctx, Filter::Box, &m).expect("GPU box pyramid")
    });
    for level in &pyramid.levels {
        let c = Material::constant(
            level.width,
            level.height,
            [0.2, 0.4, 0.6],
            [0.6, 0.0, 0.8],
            RoughnessTensor {
                a: 0.3,
                b: 0.1,
                c: 0.05,
            },
            0.25,
            0.7,
        );
        assert!(max_difference(level, &c) < 1e-6);
    }
}

#[test]
fn normals_are_averaged_then_renormalised() {
    // Two columns of opposite tilts average to straight up, at unit length.
    let mut m = Material::constant(
        2,
        2,
        [0.5; 3],
        [0.0, 0.0, 1.0],
        RoughnessTensor::isotropic(0.25),
        0.0,
        0.5,
    );
    let t = 0.6f32;
    m.normal = vec![[t, 0.0, 0.8], [-t, 0.0, 0.8], [t, 0.0, 0.8], [-t, 0.0, 0.8]];
    m.roughness = vec![
        RoughnessTensor::from_perceptual(0.2),
        RoughnessTensor::from_perceptual(0.8),
        RoughnessTensor::from_perceptual(0.2),
        RoughnessTensor::from_perceptual(0.8),
    ];
    let p = with_context(test_options(), |ctx| {
        pyramid_gpu(ctx, Filter::Box, &m).expect("GPU box pyramid")
    });
    let top = &p.levels[1];
    assert!((top.normal[0][2] - 1.0).abs() < 1e-6 && top.normal[0][0].abs() < 1e-6);
    // Roughness averages as alpha = r^2: (0.04 + 0.64) / 2 = 0.34, not 0.5^2.
    assert!((top.roughness[0].a - 0.34).abs() < 1e-6);
}

#[test]
fn toksvig_widens_roughness_at_coarse_levels_of_strong_normal_detail() {
    use matmip::mip::ToksvigVariant;
    let m = bricks(512, 512, 6);
    let boxed = pyramid_cpu(Filter::Box, &m);
    let widened = pyramid_cpu(Filter::Toksvig(ToksvigVariant::Filament), &m);
    let mean_iso = |l: &Material| {
        l.roughness
            .iter()
            .map(|t| t.perceptual_isotropic() as f64)
            .sum::<f64>()
            / l.texels() as f64
    };
    for k in [3, 5, 7] {
        let (b, t) = (mean_iso(&boxed[k]), mean_iso(&widened[k]));
        assert!(
            t > b + 0.01,
            "level {k}: toksvig roughness {t} not above box {b}"
        );
        assert!(widened[k]
            .roughness
            .iter()
            .zip(&boxed[k].roughness)
            .all(|(w, b)| w.a >= b.a - 1e-6 && w.b >= b.b - 1e-6));
    }
}
