//! `matmip-bench mipnet`: the MIPNet pyramid against the box pyramid on the
//! same device, its GFLOP/s against the device's measured FMA peak, and the
//! CPU reference, for several sizes in one run.

use std::hint::black_box;
use std::time::Instant;

use matmip::brdf::BrdfModel;
use matmip::material::{level_sizes, procedural};
use matmip::mip::{pyramid_gpu as box_gpu, Filter};
use matmip::mipnet::{pyramid_cpu, pyramid_gpu, GpuOptions, Model, Precision};
use matmip::Context;

use crate::best_ms;

/// The FMA peak of the device: enough work for a few hundred milliseconds.
pub fn peak(ctx: &Context) -> matmip::Result<f64> {
    matmip::gpu::measure_fma_peak(ctx, 64 * 1024, 4096)
}

/// Network FLOPs of a whole pyramid (an FMA counts 2): H_A at every level,
/// H_B from level 2 on.
fn pyramid_flops(model: &Model, size: u32) -> f64 {
    let sizes = level_sizes(size, size);
    let (a, b) = (model.a.macs() as f64, model.b.macs() as f64);
    sizes
        .iter()
        .enumerate()
        .skip(1)
        .map(|(k, &(w, h))| 2.0 * w as f64 * h as f64 * if k >= 2 { a + b } else { a })
        .sum()
}

pub fn run(
    ctx: &Context,
    sizes: &[u32],
    cpu_max: u32,
    runs: usize,
    model: Option<&std::path::Path>,
    f16: bool,
    json: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let model = match model {
        Some(path) => Model::load(path)?,
        None => Model::builtin(BrdfModel::Ggx)?,
    };
    let device = ctx.device_info().name.clone();
    let peak = peak(ctx)?;
    let mut rows = vec![];
    for &size in sizes {
        let material = procedural::bricks(size, size, 1);
        // Warm-up builds the pipelines.
        box_gpu(ctx, Filter::Box, &material)?;
        let f32_run = GpuOptions {
            precision: Some(Precision::F32),
            ..GpuOptions::default()
        };
        let f16_run = GpuOptions {
            precision: Some(Precision::F16),
            ..GpuOptions::default()
        };
        pyramid_gpu(ctx, &model, &material, &f32_run, &mut |_, _| {})?;
        let (mut box_kernels, mut mipnet_kernels) = (f64::INFINITY, f64::INFINITY);
        let box_wall = best_ms(runs, || {
            let t = Instant::now();
            let p = box_gpu(ctx, Filter::Box, &material).expect("box pyramid");
            box_kernels = box_kernels.min(p.gpu_milliseconds());
            t.elapsed().as_secs_f64() * 1e3
        });
        let mipnet_wall = best_ms(runs, || {
            let t = Instant::now();
            let p = pyramid_gpu(ctx, &model, &material, &f32_run, &mut |_, _| {})
                .expect("MIPNet pyramid");
            mipnet_kernels = mipnet_kernels.min(p.gpu_milliseconds());
            t.elapsed().as_secs_f64() * 1e3
        });
        let f16_kernels = if f16 {
            pyramid_gpu(ctx, &model, &material, &f16_run, &mut |_, _| {})?;
            let mut best = f64::INFINITY;
            for _ in 0..runs.max(1) {
                best = best.min(
                    pyramid_gpu(ctx, &model, &material, &f16_run, &mut |_, _| {})?
                        .gpu_milliseconds(),
                );
            }
            Some(best)
        } else {
            None
        };
        let cpu_ms = (size <= cpu_max).then(|| {
            let t = Instant::now();
            black_box(pyramid_cpu(&model, &material));
            t.elapsed().as_secs_f64() * 1e3
        });
        let flops = pyramid_flops(&model, size);
        let gflops = flops / (mipnet_kernels * 1e-3) / 1e9;
        rows.push(serde_json::json!({
            "size": size,
            "box_kernels_ms": box_kernels,
            "box_wall_ms": box_wall,
            "mipnet_kernels_ms": mipnet_kernels,
            "mipnet_wall_ms": mipnet_wall,
            "kernel_ratio": mipnet_kernels / box_kernels,
            "wall_ratio": mipnet_wall / box_wall,
            "network_gflop": flops / 1e9,
            "mipnet_gflops": gflops,
            "fraction_of_peak": gflops / peak,
            "cpu_reference_ms": cpu_ms,
            "mipnet_f16_kernels_ms": f16_kernels,
        }));
    }
    let report = serde_json::json!({"device": device, "model": model.source, "widths": [model.width_a, model.width_b], "fma_peak_gflops": peak, "rows": rows});
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "MIPNet ({}, W_A {} / W_B {}) vs box, bricks materials, best of {runs}, on {device}",
        model.source, model.width_a, model.width_b
    );
    println!("measured FMA peak: {peak:.1} GFLOP/s");
    println!(
        "{:>6} {:>10} {:>10} {:>12} {:>12} {:>8} {:>8} {:>8} {:>8} {:>7} {:>10} {:>10}",
        "size",
        "box ms",
        "box wall",
        "mipnet ms",
        "mipnet wall",
        "ratio",
        "wall x",
        "GFLOP",
        "GFLOP/s",
        "% peak",
        "CPU ms",
        "f16 ms"
    );
    for r in &rows {
        let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
        let opt = |k: &str| {
            r[k].as_f64()
                .map(|v| format!("{v:.0}"))
                .unwrap_or_else(|| "-".into())
        };
        println!(
            "{:>6} {:>10.1} {:>10.1} {:>12.1} {:>12.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>7.1} {:>10} {:>10}",
            r["size"], f("box_kernels_ms"), f("box_wall_ms"), f("mipnet_kernels_ms"), f("mipnet_wall_ms"), f("kernel_ratio"), f("wall_ratio"), f("network_gflop"), f("mipnet_gflops"), 100.0 * f("fraction_of_peak"), opt("cpu_reference_ms"), opt("mipnet_f16_kernels_ms")
        );
    }
    println!("ms: GPU timestamps of all dispatches (f32 path); wall: upload + kernels + download into Materials; ratio = mipnet / box;");
    println!(
        "GFLOP counts the networks' multiply-adds x 2; f16 ms: the 16-bit storage path's kernels."
    );
    Ok(())
}
