//! `matmip-bench box`: the box pyramid of a procedural material on the GPU
//! (timestamps and wall clock) against the CPU reference and a plain memcpy
//! of the same machine, in one run.

use std::hint::black_box;
use std::time::Instant;

use matmip::material::{level_sizes, procedural};
use matmip::mip::{downsample_cpu, pyramid_cpu, pyramid_gpu, Filter};
use matmip::Context;

use crate::best_ms;

/// Bytes the kernels read and write over the whole chain: 48 bytes per texel
/// (three vec4 planes) read at each source level and written at each output level.
fn pyramid_traffic(size: u32) -> f64 {
    let sizes = level_sizes(size, size);
    let texels = |(w, h): (u32, u32)| w as f64 * h as f64;
    sizes
        .windows(2)
        .map(|p| 48.0 * (texels(p[0]) + texels(p[1])))
        .sum()
}

/// Runs the box benchmark and prints its table or JSON.
pub fn run(
    ctx: &Context,
    size: u32,
    runs: usize,
    json: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let material = procedural::bricks(size, size, 1);
    let device = ctx.device_info().name.clone();

    // Warm-up builds the pipeline; then the best of `runs`.
    pyramid_gpu(ctx, Filter::Box, &material)?;
    let mut kernel_ms = f64::INFINITY;
    let mut phases = Default::default();
    let gpu_wall_ms = best_ms(runs, || {
        let t = Instant::now();
        let p = pyramid_gpu(ctx, Filter::Box, &material).expect("GPU pyramid");
        let wall = t.elapsed().as_secs_f64() * 1e3;
        if p.gpu_milliseconds() < kernel_ms {
            kernel_ms = p.gpu_milliseconds();
            phases = p.wall;
        }
        black_box(p);
        wall
    });
    let cpu_ms = best_ms(runs, || {
        let t = Instant::now();
        black_box(pyramid_cpu(Filter::Box, &material));
        t.elapsed().as_secs_f64() * 1e3
    });
    // The same chain on the GPU's three-plane layout, without the conversions
    // from and to `Material`: what the kernels do, on the CPU.
    let planes = matmip::mip::to_planes(&material);
    let sizes = level_sizes(size, size);
    let cpu_chain_ms = best_ms(runs, || {
        let t = Instant::now();
        let mut level = downsample_cpu(&planes, size, size, true);
        for &(w, h) in &sizes[1..sizes.len() - 1] {
            level = downsample_cpu(&level, w, h, true);
        }
        black_box(level);
        t.elapsed().as_secs_f64() * 1e3
    });
    // memcpy of one full-size plane set (level 0's 48 bytes per texel).
    let bytes = 48 * size as usize * size as usize;
    let src = vec![1u8; bytes];
    let mut dst = vec![0u8; bytes];
    let memcpy_ms = best_ms(runs.max(3), || {
        let t = Instant::now();
        dst.copy_from_slice(black_box(&src));
        black_box(&dst);
        t.elapsed().as_secs_f64() * 1e3
    });
    let traffic = pyramid_traffic(size);
    let gbs = |b: f64, ms: f64| b / (ms * 1e-3) / 1e9;
    let memcpy_gbs = gbs(2.0 * bytes as f64, memcpy_ms);
    let kernel_gbs = gbs(traffic, kernel_ms);
    let rows = serde_json::json!({
        "device": device,
        "size": size,
        "traffic_bytes": traffic,
        "gpu_kernels_ms": kernel_ms,
        "gpu_wall_ms": gpu_wall_ms,
        "gpu_phases_ms": phases,
        "cpu_reference_ms": cpu_ms,
        "cpu_chain_ms": cpu_chain_ms,
        "memcpy_ms": memcpy_ms,
        "kernel_gbs": kernel_gbs,
        "memcpy_gbs": memcpy_gbs,
        "cpu_threads": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    println!("box pyramid of a {size}x{size} material (all maps, {} levels), best of {runs}, on {device}", level_sizes(size, size).len());
    println!("{:<34} {:>10} {:>12}", "", "ms", "GB/s");
    println!(
        "{:<34} {:>10.1} {:>12.2}",
        "GPU kernels (timestamps)", kernel_ms, kernel_gbs
    );
    println!(
        "{:<34} {:>10.1} {:>12}",
        "GPU wall (upload+kernels+download)", gpu_wall_ms, ""
    );
    println!(
        "{:<34} {:>10}",
        "  upload / execute / download",
        format!(
            "{:.0}/{:.0}/{:.0}",
            phases.upload_ms, phases.execute_ms, phases.download_ms
        )
    );
    println!(
        "{:<34} {:>10.1} {:>12.2}",
        "CPU reference chain (rayon)",
        cpu_chain_ms,
        gbs(traffic, cpu_chain_ms)
    );
    println!(
        "{:<34} {:>10.1} {:>12}",
        "CPU reference incl. conversions", cpu_ms, ""
    );
    println!(
        "{:<34} {:>10.1} {:>12.2}",
        format!("memcpy of {} MiB", bytes >> 20),
        memcpy_ms,
        memcpy_gbs
    );
    println!("GB/s counts bytes read + written. Kernel bandwidth is {:.0} % of memcpy; GPU kernels take {:.2}x the time of the CPU chain.", 100.0 * kernel_gbs / memcpy_gbs, kernel_ms / cpu_chain_ms);
    Ok(())
}
