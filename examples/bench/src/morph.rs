//! `matmip-bench morph`: the precompute of a pair (contours + both transport
//! grids) and the morph pass vs a plain linear-blend pass, on the Vulkan
//! device and on the CPU backend, in one run.

use std::time::Instant;

use matmip::material::procedural::{generate, Pattern};
use matmip::morph::{
    contours_of, linear_blend_cpu, linear_blend_gpu, morph_cpu, morph_gpu, warp_grid, Alpha,
    ColorSpace, ContourOptions, Pair, TransportOptions,
};
use matmip::Context;

use crate::best_ms;

pub fn run(
    ctx: &Context,
    precompute_size: u32,
    sizes: &[u32],
    runs: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let device = &ctx.device_info().name;
    let (a, b) = (
        generate(Pattern::Tiles, precompute_size, precompute_size, 1),
        generate(Pattern::Bricks, precompute_size, precompute_size, 2),
    );
    let clock = Instant::now();
    let w = warp_grid(
        &a,
        &b,
        ("tiles", "bricks"),
        &ContourOptions::default(),
        &TransportOptions::default(),
    )?;
    let seconds = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    let options = ContourOptions::default();
    let _ = (
        contours_of(&a, "tiles", &options)?,
        contours_of(&b, "bricks", &options)?,
    );
    let contours = clock.elapsed().as_secs_f64();
    println!("precompute, {precompute_size}^2 tiles -> bricks (contours + A->B and B->A grids, 128^2, T = 10), on the CPU:");
    println!(
        "  {seconds:.2} s ({contours:.2} s of it contours), {} + {} points, distortion A->B {:.5} B->A {:.5}, kept {}",
        w.points.0,
        w.points.1,
        w.forward.distortion,
        w.backward.distortion,
        if w.grid.reversed { "B->A" } else { "A->B" }
    );
    println!("\nmorph pass vs linear blend at alpha 0.5 on {device} (GPU ms) and on the CPU backend (wall ms), best of {runs}:");
    println!("| size | linear ms | morph ms | ratio | CPU linear ms | CPU morph ms | CPU ratio |");
    println!("|---|---|---|---|---|---|---|");
    for &size in sizes {
        let (a, b) = (
            generate(Pattern::Tiles, size, size, 1),
            generate(Pattern::Bricks, size, size, 2),
        );
        let pair = Pair::with_grid(a.clone(), b.clone(), w.grid.clone(), ColorSpace::Rgb);
        let linear = best_ms(runs, || {
            linear_blend_gpu(ctx, &a, &b, 0.5)
                .map(|r| r.1)
                .unwrap_or(f64::NAN)
        });
        let morph = match morph_gpu(ctx, &pair, &Alpha::Uniform(0.5)) {
            Ok(_) => best_ms(runs, || {
                morph_gpu(ctx, &pair, &Alpha::Uniform(0.5))
                    .map(|r| r.1)
                    .unwrap_or(f64::NAN)
            }),
            Err(e) => {
                println!("| {size} | {linear:.1} | {e} | - | - | - | - |");
                continue;
            }
        };
        let wall = |f: &dyn Fn()| {
            best_ms(runs, || {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64() * 1e3
            })
        };
        let cpu_linear = wall(&|| {
            std::hint::black_box(linear_blend_cpu(&a, &b, 0.5));
        });
        let cpu_morph = wall(&|| {
            std::hint::black_box(morph_cpu(&pair, &Alpha::Uniform(0.5)).ok());
        });
        println!(
            "| {size} | {linear:.1} | {morph:.1} | {:.2}x | {cpu_linear:.1} | {cpu_morph:.1} | {:.2}x |",
            morph / linear,
            cpu_morph / cpu_linear
        );
    }
    Ok(())
}
