//! The evaluation renderer and ground truth on the GPU vs the CPU reference,
//! and properties of the protocol.

use glam::Vec3;
use matmip::brdf::BrdfModel;
use matmip::eval::protocol::evaluation_configs;
use matmip::eval::{cpu_images, evaluate, Backend, GpuRenderer};
use matmip::material::procedural::bricks;
use matmip::mip::{pyramid_cpu, Filter};
use matmip::{Material, RoughnessTensor};
use matmip_tests::{test_options, with_context};

/// Relative error of radiance, values below 1e-3 compared absolutely.
fn worst_relative(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| ((*x - *y).abs() / y.abs().max(Vec3::splat(1e-3))).max_element())
        .fold(0.0, f32::max)
}

#[test]
fn gpu_renderer_matches_cpu_for_every_brdf() {
    let m = bricks(512, 384, 2);
    let pyramids = vec![
        pyramid_cpu(Filter::Box, &m),
        pyramid_cpu(Filter::SggxLinear, &m),
    ];
    let configs = evaluation_configs();
    with_context(test_options(), |ctx| {
        for model in [
            BrdfModel::Ggx,
            BrdfModel::Beckmann,
            BrdfModel::AshikhminShirley,
        ] {
            let mut gpu = GpuRenderer::new(ctx, model, &m, &pyramids, 5).expect("renderer");
            for config in [configs[0], configs[27], configs[64]] {
                let (gt, renders) = gpu.images(&config).expect("GPU images");
                let (gt_cpu, renders_cpu) = cpu_images(model, &m, &pyramids, 5, &config);
                for k in 0..5 {
                    let e = worst_relative(&gt[k], &gt_cpu[k]);
                    assert!(
                        e < 2e-4,
                        "{model:?} truth level {}: relative error {e}",
                        k + 1
                    );
                    for f in 0..2 {
                        let e = worst_relative(&renders[f][k], &renders_cpu[f][k]);
                        assert!(
                            e < 2e-4,
                            "{model:?} filter {f} level {}: relative error {e}",
                            k + 1
                        );
                    }
                }
            }
        }
    });
}

/// Reports of `filters` on `m` (CPU reference, a few configurations).
fn reports(m: &Material, filters: &[Filter]) -> Vec<matmip::eval::FilterReport> {
    let pyramids: Vec<Vec<Material>> = filters.iter().map(|&f| pyramid_cpu(f, m)).collect();
    let names: Vec<String> = filters.iter().map(|f| f.name().to_string()).collect();
    evaluate(
        Backend::Cpu,
        BrdfModel::Ggx,
        m,
        &names,
        &pyramids,
        &evaluation_configs()[..6],
        None,
        &mut |_, _| {},
    )
    .unwrap()
    .reports
}

fn assert_same_as_first(reports: &[matmip::eval::FilterReport], relative: f64) {
    for r in &reports[1..] {
        for (a, b) in r.levels.iter().zip(&reports[0].levels) {
            let close = |x: f64, y: f64| (x - y).abs() <= relative * y.abs() + 1e-9;
            assert!(
                close(a.metrics.mse, b.metrics.mse) && close(a.metrics.l1, b.metrics.l1),
                "{}: {a:?} vs {} {b:?}",
                r.filter,
                reports[0].filter
            );
        }
    }
}

#[test]
fn a_flat_material_gives_identical_results_for_box_toksvig_and_lean() {
    // Flat normals and one roughness: the filters differ only in how they
    // fold normal variation into roughness, and there is none.
    let mut m = bricks(128, 128, 3);
    m.normal = vec![[0.0, 0.0, 1.0]; m.texels()];
    m.height_map = vec![0.5; m.texels()];
    m.roughness = vec![RoughnessTensor::from_perceptual(0.4); m.texels()];
    let r = reports(
        &m,
        &[
            Filter::Box,
            Filter::Toksvig(matmip::mip::ToksvigVariant::Filament),
            Filter::Lean,
        ],
    );
    assert!(
        r[0].mean.mse > 0.0,
        "the ground truth differs from the mips somewhere"
    );
    assert_same_as_first(&r, 1e-5);
}

#[test]
fn every_filter_agrees_on_a_constant_material() {
    let n = Vec3::new(0.3, 0.1, 0.95).normalize().to_array();
    let m = Material::constant(
        256,
        192,
        [0.5, 0.3, 0.2],
        n,
        RoughnessTensor::from_perceptual(0.5),
        0.3,
        0.5,
    );
    let r = reports(&m, &Filter::ALL);
    // Not zero: a mip texel is shaded at its centre, the ground truth averages
    // the shading over its footprint, and the point light varies over it.
    assert!(r[0].mean.mse < 1e-5, "{:?}", r[0].mean);
    // Equal up to f32 rounding of each encoding (the errors themselves are
    // ~1e-10 MSE, so rounding shows relatively), and LEAN keeps its tensor in
    // the slope frame of the tilted normal rather than the shading frame.
    assert_same_as_first(&r, 5e-3);
}

#[test]
fn perspective_scene_on_the_gpu_matches_the_cpu() {
    use matmip::eval::perspective::{render_mips_cpu, render_truth_cpu, Camera, DirectionalLight};
    use matmip::eval::PerspectiveRenderer;
    let m = bricks(256, 256, 8);
    let pyramids = vec![
        pyramid_cpu(Filter::Box, &m),
        pyramid_cpu(Filter::SggxLinear, &m),
    ];
    let camera = Camera::scene(128, 72);
    let light = DirectionalLight {
        direction: Vec3::new(0.3, 0.5, 0.8).normalize(),
        irradiance: 2.0,
    };
    with_context(test_options(), |ctx| {
        // Ashikhmin-Shirley raises n.h to exponents in the hundreds, where the
        // GPU's pow (exp2 of a log2) loses more relative precision.
        for (model, tolerance) in [(BrdfModel::Ggx, 1e-3), (BrdfModel::AshikhminShirley, 3e-3)] {
            let mut r = PerspectiveRenderer::new(ctx, model, camera, &pyramids).expect("renderer");
            for (f, pyramid) in pyramids.iter().enumerate().take(2) {
                let e = worst_relative(
                    &r.mips(f, &light).expect("mips"),
                    &render_mips_cpu(model, &camera, pyramid, &light),
                );
                assert!(e < tolerance, "{model:?} filter {f}: relative error {e}");
            }
            let e = worst_relative(
                &r.truth(&light, 3).expect("truth"),
                &render_truth_cpu(model, &camera, &m, &light, 3),
            );
            assert!(e < tolerance, "{model:?} truth: relative error {e}");
        }
    });
}
