//! `matmip-bench`: benchmarks of matmip's kernels against their CPU
//! references and the device's own limits (memcpy, FMA peak), each in one
//! run on one device. Prints a table (or JSON).
//!
//! Run in release:
//! - `cargo run --release -p matmip-bench -- box --size 4096`
//! - `cargo run --release -p matmip-bench -- mipnet --sizes 1024,2048,4096`
//! - `cargo run --release -p matmip-bench -- morph --sizes 1024,2048`
//! - `cargo run --release -p matmip-bench -- peak`
//! - `cargo run --release -p matmip-bench -- gltf` (builds the `matmip` binary first)

mod banded;
mod box_pyramid;
mod gltf;
mod mipnet;
mod morph;

use clap::{Parser, Subcommand};
use matmip::{Context, ContextOptions, Validation};

#[derive(Parser)]
#[command(name = "matmip-bench", about = "Benchmarks of matmip kernels")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Box pyramid: GPU vs CPU reference vs memcpy bandwidth.
    Box {
        /// Side of the square material.
        #[arg(long, default_value_t = 4096)]
        size: u32,
        /// Repetitions; the best is reported.
        #[arg(long, default_value_t = 3)]
        runs: usize,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// MIPNet pyramid vs box on the same device, GFLOP/s vs the measured FMA peak, vs the CPU backend and reference.
    Mipnet(mipnet::MipnetArgs),
    /// Morph precompute (contours + grids) and the morph pass vs a linear-blend pass.
    Morph {
        /// Side of the square pair whose grid is precomputed.
        #[arg(long, default_value_t = 1024)]
        precompute_size: u32,
        /// Sides of the square materials of the pass.
        #[arg(long, value_delimiter = ',', default_value = "1024,2048")]
        sizes: Vec<u32>,
        /// Repetitions of the passes; the best is reported.
        #[arg(long, default_value_t = 3)]
        runs: usize,
    },
    /// The device's FMA throughput and the CPU's SGEMM ceiling.
    Peak,
    /// Peak memory and time of `matmip mips` on large materials, whole and in bands.
    Banded(banded::BandedArgs),
    /// Time of `matmip gltf IN.glb` on a glTF of several materials, and its UASTC share.
    Gltf(gltf::GltfArgs),
}

/// The best (smallest) of `runs` measurements.
pub fn best_ms(runs: usize, mut f: impl FnMut() -> f64) -> f64 {
    (0..runs.max(1)).map(|_| f()).fold(f64::INFINITY, f64::min)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let context = || {
        Context::new(&ContextOptions {
            validation: Validation::Off,
            ..ContextOptions::default()
        })
    };
    match Cli::parse().command {
        Command::Box { size, runs, json } => box_pyramid::run(&context()?, size, runs, json),
        Command::Mipnet(args) => mipnet::run(&context()?, &args),
        Command::Morph {
            precompute_size,
            sizes,
            runs,
        } => morph::run(&context()?, precompute_size, &sizes, runs),
        Command::Peak => {
            let ctx = context()?;
            let gflops = mipnet::peak(&ctx)?;
            println!(
                "FMA peak on {}: {gflops:.1} GFLOP/s",
                ctx.device_info().name
            );
            println!(
                "CPU SGEMM ceiling ({}, 1024^3 per thread): {:.1} GFLOP/s",
                matmip::Backend::Cpu.description(),
                matmip::backend::measure_cpu_peak(1024, 3)
            );
            Ok(())
        }
        Command::Banded(args) => banded::run(&args),
        Command::Gltf(args) => gltf::run(&args),
    }
}
