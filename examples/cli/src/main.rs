//! `matmip`: build appearance-preserving mip chains of PBR materials on
//! Vulkan compute, and inspect the device they run on.
//!
//! Exit codes: one meaning each, listed by `matmip exit-codes` (the table
//! is in `exit.rs`).

mod backend;
mod batch;
mod eval;
mod exit;
mod frames;
mod gltf;
mod info;
mod methods;
mod mips;
mod morph;
mod render;
mod sample;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "matmip", version, about = "Appearance-preserving mipmaps of PBR materials on Vulkan compute", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Build the mip chain of a material folder and write every level.
    Mips(mips::MipsArgs),
    /// Build every material of a library: skips what is up to date, shards over a farm.
    Batch(batch::BatchArgs),
    /// Merge the event logs of batch runs into one report.
    BatchReport(batch::report::BatchReportArgs),
    /// Measure mip filters against supersampled ground truth (FLIP, L1, MSE per level).
    Eval(eval::EvalArgs),
    /// Rebuild a glTF's materials, or put material folders on planes: UASTC KTX2 textures with every level, anisotropy.
    Gltf(gltf::GltfArgs),
    /// Compare frames another renderer made of a `matmip gltf` plane with matmip's ground truth of the view (FLIP).
    CompareFrames(frames::CompareFramesArgs),
    /// Print the Vulkan device matmip would use, its driver, limits and features.
    Info(info::InfoArgs),
    /// Render the perspective scene: each filter's mips vs supersampled ground truth.
    Render(render::RenderArgs),
    /// Write a procedural, tileable sample material (all five maps).
    Sample(sample::SampleArgs),
    /// Compute the transport grid that moves A's contours onto B's.
    Warpgrid(morph::WarpgridArgs),
    /// Morph material A into B (all maps) and write a contact sheet against linear blending.
    Morph(morph::MorphArgs),
    /// Write the halfway morph of every pair of materials in a folder.
    Amplify(morph::AmplifyArgs),
    /// Print the table of exit codes (Markdown).
    ExitCodes,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = std::panic::catch_unwind(|| match cli.command {
        Command::Batch(args) => batch::run(&args),
        Command::Mips(args) => mips::run(&args).map(|()| 0),
        Command::Gltf(args) => gltf::run(&args).map(|()| 0),
        Command::CompareFrames(args) => frames::run(&args).map(|()| 0),
        Command::BatchReport(args) => batch::report::run(&args).map(|()| 0),
        Command::Eval(args) => eval::run(&args).map(|()| 0),
        Command::Info(args) => info::run(&args).map(|()| 0),
        Command::Render(args) => render::run(&args).map(|()| 0),
        Command::Sample(args) => sample::run(&args).map(|()| 0),
        Command::Warpgrid(args) => morph::run_warpgrid(&args).map(|()| 0),
        Command::Morph(args) => morph::run_morph(&args).map(|()| 0),
        Command::Amplify(args) => morph::run_amplify(&args).map(|()| 0),
        Command::ExitCodes => {
            print!("{}", exit::markdown());
            Ok(0)
        }
    });
    match result {
        Ok(Ok(code)) => ExitCode::from(code),
        Ok(Err(e)) => {
            eprintln!("matmip: error: {e}");
            ExitCode::from(exit::code_of(e.kind()))
        }
        Err(_) => {
            eprintln!("matmip: internal error (a bug: please report it with the command line)");
            ExitCode::from(1)
        }
    }
}
