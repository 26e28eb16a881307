//! `matmip-bench mipnet`: the MIPNet pyramid against the box pyramid on the
//! same device, its GFLOP/s against the device's measured FMA peak, and the
//! CPU backend (batched GEMMs) and the CPU reference, for several sizes in
//! one run.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use matmip::brdf::BrdfModel;
use matmip::material::{level_sizes, procedural};
use matmip::mip::{pyramid_gpu as box_gpu, Filter};
use matmip::mipnet::{pyramid_batched, pyramid_cpu, pyramid_gpu, GpuOptions, Model, Precision};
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

#[derive(clap::Args)]
pub struct MipnetArgs {
    /// Sides of the square materials.
    #[arg(long, value_delimiter = ',', default_value = "1024,2048,4096")]
    sizes: Vec<u32>,
    /// Largest side also run on the CPU reference (it is slow).
    #[arg(long, default_value_t = 1024)]
    cpu_max: u32,
    /// Largest side also run on the Vulkan device.
    #[arg(long, default_value_t = 4096)]
    vulkan_max: u32,
    /// Repetitions of each run; the best is reported.
    #[arg(long, default_value_t = 2)]
    runs: usize,
    /// A model file (.safetensors with its .json) instead of the built-in GGX model.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Also time the f16 storage path (needs storageBuffer16BitAccess).
    #[arg(long)]
    f16: bool,
    /// Also time the ONNX Runtime anchor (examples/bench/anchors/onnx-mipnet)
    /// with this Python, which has onnxruntime, onnx and numpy.
    #[arg(long)]
    onnx_python: Option<PathBuf>,
    /// Intra-op threads of the ONNX Runtime anchor.
    #[arg(long, default_value_t = 1)]
    onnx_threads: usize,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Seconds of the ONNX Runtime anchor's whole pyramid at `size`.
fn onnx_seconds(
    python: &Path,
    size: u32,
    threads: usize,
    runs: usize,
) -> Result<f64, Box<dyn std::error::Error>> {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/anchors/onnx-mipnet");
    let out = Command::new(python)
        .args([
            script,
            "--sizes",
            &size.to_string(),
            "--threads",
            &threads.to_string(),
            "--runs",
            &runs.max(1).to_string(),
        ])
        .output()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let seconds = text
        .lines()
        .last()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|s| s.parse().ok());
    match (out.status.success(), seconds) {
        (true, Some(s)) => Ok(s),
        _ => Err(format!(
            "{script} failed: {}{}",
            text,
            String::from_utf8_lossy(&out.stderr)
        )
        .into()),
    }
}

/// Best-of-`runs` times of the box and MIPNet pyramids on the Vulkan device, in ms.
struct VulkanTimes {
    box_kernels: f64,
    box_wall: f64,
    mipnet_kernels: f64,
    mipnet_wall: f64,
    f16_kernels: Option<f64>,
}

fn vulkan_times(
    ctx: &Context,
    model: &Model,
    material: &matmip::Material,
    runs: usize,
    f16: bool,
) -> matmip::Result<VulkanTimes> {
    let f32_run = GpuOptions {
        precision: Some(Precision::F32),
        ..GpuOptions::default()
    };
    let gpu_best = |options: &GpuOptions| -> matmip::Result<(f64, f64)> {
        let (mut kernels, mut wall) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..runs.max(1) {
            let t = Instant::now();
            let p = pyramid_gpu(ctx, model, material, options, &mut |_, _| {})?;
            wall = wall.min(t.elapsed().as_secs_f64() * 1e3);
            kernels = kernels.min(p.gpu_milliseconds());
        }
        Ok((kernels, wall))
    };
    let (mut box_kernels, mut box_wall) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        let p = box_gpu(ctx, Filter::Box, material)?;
        box_wall = box_wall.min(t.elapsed().as_secs_f64() * 1e3);
        box_kernels = box_kernels.min(p.gpu_milliseconds());
    }
    let (mipnet_kernels, mipnet_wall) = gpu_best(&f32_run)?;
    let f16_kernels = if f16 {
        Some(
            gpu_best(&GpuOptions {
                precision: Some(Precision::F16),
                ..f32_run
            })?
            .0,
        )
    } else {
        None
    };
    Ok(VulkanTimes {
        box_kernels,
        box_wall,
        mipnet_kernels,
        mipnet_wall,
        f16_kernels,
    })
}

pub fn run(ctx: &Context, args: &MipnetArgs) -> Result<(), Box<dyn std::error::Error>> {
    let MipnetArgs {
        ref sizes,
        runs,
        ref model,
        json,
        ..
    } = *args;
    let model = model.as_deref();
    let model = match model {
        Some(path) => Model::load(path)?,
        None => Model::builtin(BrdfModel::Ggx)?,
    };
    let device = ctx.device_info().name.clone();
    let peak = peak(ctx)?;
    let cpu_peak = matmip::backend::measure_cpu_peak(1024, 2);
    // A first MIPNet call on this context builds its pipelines (the pipeline
    // cache is empty); skipped when no size runs on Vulkan.
    let first_call_ms = if sizes.iter().any(|&s| s <= args.vulkan_max) {
        let t = Instant::now();
        pyramid_gpu(
            ctx,
            &model,
            &procedural::bricks(8, 8, 1),
            &GpuOptions::default(),
            &mut |_, _| {},
        )?;
        Some(t.elapsed().as_secs_f64() * 1e3)
    } else {
        None
    };
    let mut rows = vec![];
    for &size in sizes {
        rows.push(size_row(ctx, args, &model, size, peak, cpu_peak)?);
    }
    let report = serde_json::json!({"device": device, "model": model.source, "widths": [model.width_a, model.width_b], "fma_peak_gflops": peak, "cpu_peak_gflops": cpu_peak, "first_call_ms": first_call_ms, "rows": rows});
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "MIPNet ({}, W_A {} / W_B {}) vs box, bricks materials, best of {runs}, on {device}",
            model.source, model.width_a, model.width_b
        );
        println!("measured FMA peak: {peak:.1} GFLOP/s; CPU SGEMM ceiling: {cpu_peak:.1} GFLOP/s; first MIPNet call (pipelines built, empty cache): {}",
            first_call_ms.map_or("-".into(), |ms| format!("{ms:.0} ms"))
        );
        print_table(&rows);
    }
    Ok(())
}

/// One size's measurements: Vulkan (up to `--vulkan-max`), the CPU box
/// filter and backend, ONNX Runtime (with `--onnx-python`) and the CPU
/// reference (up to `--cpu-max`).
fn size_row(
    ctx: &Context,
    args: &MipnetArgs,
    model: &Model,
    size: u32,
    peak: f64,
    cpu_peak: f64,
) -> Result<serde_json::Value, Box<dyn std::error::Error>> {
    let (runs, cpu_max, f16) = (args.runs, args.cpu_max, args.f16);
    let material = procedural::bricks(size, size, 1);
    let vulkan = if size <= args.vulkan_max {
        Some(vulkan_times(ctx, model, &material, runs, f16)?)
    } else {
        None
    };
    let cpu_box_ms = best_ms(runs, || {
        let level0 = material.clone();
        let t = Instant::now();
        black_box(matmip::mip::chain_cpu(Filter::Box, level0));
        t.elapsed().as_secs_f64() * 1e3
    });
    let backend_ms = best_ms(runs, || {
        // The backend keeps the material it is given as level 0: a copy
        // per run, made before the clock starts.
        let level0 = material.clone();
        let t = Instant::now();
        black_box(pyramid_batched(model, level0, &mut |_, _| {}));
        t.elapsed().as_secs_f64() * 1e3
    });
    let onnx_s = args.onnx_python.as_ref().and_then(|python| {
        onnx_seconds(python, size, args.onnx_threads, runs)
            .map_err(|e| eprintln!("ONNX Runtime anchor at {size}: {e}"))
            .ok()
    });
    let cpu_ms = (size <= cpu_max).then(|| {
        let t = Instant::now();
        black_box(pyramid_cpu(model, &material));
        t.elapsed().as_secs_f64() * 1e3
    });
    let flops = pyramid_flops(model, size);
    let v = |f: fn(&VulkanTimes) -> f64| vulkan.as_ref().map(f);
    let gflops = v(|t| t.mipnet_kernels).map(|ms| flops / (ms * 1e-3) / 1e9);
    Ok(serde_json::json!({
        "size": size,
        "box_kernels_ms": v(|t| t.box_kernels),
        "box_wall_ms": v(|t| t.box_wall),
        "mipnet_kernels_ms": v(|t| t.mipnet_kernels),
        "mipnet_wall_ms": v(|t| t.mipnet_wall),
        "kernel_ratio": v(|t| t.mipnet_kernels / t.box_kernels),
        "wall_ratio": v(|t| t.mipnet_wall / t.box_wall),
        "network_gflop": flops / 1e9,
        "mipnet_gflops": gflops,
        "fraction_of_peak": gflops.map(|g| g / peak),
        "cpu_box_ms": cpu_box_ms,
        "cpu_backend_ms": backend_ms,
        "cpu_backend_over_box": backend_ms / cpu_box_ms,
        "cpu_backend_gflops": flops / (backend_ms * 1e-3) / 1e9,
        "cpu_backend_fraction_of_peak": flops / (backend_ms * 1e-3) / 1e9 / cpu_peak,
        "onnx_runtime_ms": onnx_s.map(|s| s * 1e3),
        "onnx_over_cpu_backend": onnx_s.map(|s| s * 1e3 / backend_ms),
        // What a backend doing nothing but the networks' GEMMs at the
        // SGEMM ceiling would reach against ONNX Runtime.
        "onnx_over_ceiling": onnx_s.map(|s| s / (flops / 1e9 / cpu_peak)),
        "cpu_reference_ms": cpu_ms,
        "mipnet_f16_kernels_ms": vulkan.as_ref().and_then(|t| t.f16_kernels),
    }))
}

/// The rows as the table `matmip-bench mipnet` prints, with its legend.
fn print_table(rows: &[serde_json::Value]) {
    println!(
        "{:>6} {:>10} {:>10} {:>12} {:>12} {:>8} {:>8} {:>8} {:>8} {:>7} {:>10} {:>10} {:>9} {:>7} {:>10} {:>8} {:>8} {:>10} {:>10}",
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
        "CPU box ms",
        "CPU bk ms",
        "GFLOP/s",
        "% CPU",
        "ONNX ms",
        "ONNX x",
        "bound x",
        "CPU ref ms",
        "f16 ms"
    );
    for r in rows {
        let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
        let opt = |k: &str| {
            r[k].as_f64()
                .map(|v| format!("{v:.0}"))
                .unwrap_or_else(|| "-".into())
        };
        let opt1 = |k: &str| {
            r[k].as_f64()
                .map(|v| format!("{v:.1}"))
                .unwrap_or_else(|| "-".into())
        };
        println!(
            "{:>6} {:>10} {:>10} {:>12} {:>12} {:>8} {:>8} {:>8.1} {:>8} {:>7} {:>10.1} {:>10.1} {:>9.1} {:>7.1} {:>10} {:>8} {:>8} {:>10} {:>10}",
            r["size"], opt1("box_kernels_ms"), opt1("box_wall_ms"), opt1("mipnet_kernels_ms"), opt1("mipnet_wall_ms"), opt1("kernel_ratio"), opt1("wall_ratio"), f("network_gflop"), opt1("mipnet_gflops"), r["fraction_of_peak"].as_f64().map(|v| format!("{:.1}", 100.0 * v)).unwrap_or_else(|| "-".into()), f("cpu_box_ms"), f("cpu_backend_ms"), f("cpu_backend_gflops"), 100.0 * f("cpu_backend_fraction_of_peak"), opt("onnx_runtime_ms"), opt1("onnx_over_cpu_backend"), opt1("onnx_over_ceiling"), opt("cpu_reference_ms"), opt("mipnet_f16_kernels_ms")
        );
    }
    println!("ms: GPU timestamps of all dispatches (f32 path); wall: upload + kernels + download into Materials; ratio = mipnet / box;");
    println!("CPU box / CPU bk: the {}'s box and MIPNet pyramids (base filter + batched GEMMs), wall; % CPU: of the SGEMM ceiling;", matmip::Backend::Cpu.description());
    println!("ONNX: ONNX Runtime on the same weights (anchors/onnx-mipnet), whole pyramid, and its time over the CPU backend's;");
    println!("bound x: ONNX's time over the networks' GEMMs alone at the SGEMM ceiling, the most any f32 CPU backend could reach; CPU ref: the per-texel reference;");
    println!(
        "GFLOP counts the networks' multiply-adds x 2; f16 ms: the 16-bit storage path's kernels."
    );
}
