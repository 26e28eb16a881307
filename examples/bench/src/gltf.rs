//! `matmip-bench gltf`: time of `matmip gltf IN.glb --out OUT.glb` on a
//! glTF of several materials with plain PNG textures, as an exporter
//! writes it, and the share of UASTC encoding in it. The input is made by
//! `matmip gltf --material ... --png` from the folders given, or from four
//! procedural materials; each UASTC level runs the `matmip` binary beside
//! this one.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::Args;
use matmip::material::procedural::{generate, Pattern};
use matmip::material::{
    write_material, NormalConvention, OutputFormat, OutputSet, PngCompression, PngDepth,
    WriteOptions,
};

#[derive(Args)]
pub struct GltfArgs {
    /// Material folders to put in the input (default: four procedural ones).
    #[arg(long)]
    materials: Vec<PathBuf>,
    /// Side of the procedural materials.
    #[arg(long, default_value_t = 1024)]
    size: u32,
    /// UASTC encoder levels to time.
    #[arg(long, value_delimiter = ',', default_value = "fastest,default")]
    uastc_levels: Vec<String>,
    /// Backend of the chains (auto, cpu, vulkan).
    #[arg(long, default_value = "auto")]
    backend: String,
    /// Where the input and outputs go.
    #[arg(long, default_value = "target/bench-gltf")]
    work: PathBuf,
}

type BoxError = Box<dyn std::error::Error>;

/// Runs `matmip` with `args`; its stdout.
fn matmip(binary: &Path, args: &[&str]) -> Result<Vec<u8>, BoxError> {
    let output = Command::new(binary).args(args).output()?;
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        return Err(format!("matmip {args:?} failed ({}): {stderr}", output.status).into());
    }
    Ok(output.stdout)
}

/// Four procedural materials of `size`, written as folders under `work`.
fn procedural_folders(work: &Path, size: u32) -> Result<Vec<PathBuf>, BoxError> {
    let options = WriteOptions {
        format: OutputFormat::Png,
        png_depth: PngDepth::Auto,
        png_compression: PngCompression::Fast,
        normal_convention: NormalConvention::Gl,
        pack_orm: false,
    };
    [
        Pattern::Bricks,
        Pattern::Rock,
        Pattern::Weave,
        Pattern::BrushedMetal,
    ]
    .iter()
    .map(|&pattern| {
        let dir = work.join(format!("{}-{size}", pattern.name()));
        let mut out = OutputSet::begin(&dir)?;
        write_material(
            &generate(pattern, size, size, 1),
            &mut out,
            pattern.name(),
            &options,
        )?;
        out.commit()?;
        Ok(dir)
    })
    .collect()
}

pub fn run(args: &GltfArgs) -> Result<(), BoxError> {
    let binary = std::env::current_exe()?.with_file_name("matmip");
    std::fs::create_dir_all(&args.work)?;
    let folders = match args.materials.is_empty() {
        true => procedural_folders(&args.work, args.size)?,
        false => args.materials.clone(),
    };
    let input = args.work.join("input.glb");
    let mut make = vec!["gltf", "--png", "--quiet", "--out"];
    make.push(input.to_str().ok_or("a non-UTF-8 work folder")?);
    for folder in &folders {
        make.extend(["--material", folder.to_str().ok_or("a non-UTF-8 folder")?]);
    }
    matmip(&binary, &make)?;
    let output = args.work.join("output.glb");
    println!(
        "matmip gltf of {} materials ({}), backend {}",
        folders.len(),
        input.display(),
        args.backend
    );
    println!("| UASTC level | materials rebuilt | chains s | UASTC s | UASTC share | total s | output MB |");
    println!("|---|---|---|---|---|---|---|");
    for level in &args.uastc_levels {
        let stdout = matmip(
            &binary,
            &[
                "gltf",
                input.to_str().unwrap_or_default(),
                "--out",
                output.to_str().unwrap_or_default(),
                "--json",
                "--backend",
                &args.backend,
                "--uastc-level",
                level,
            ],
        )?;
        let summary: serde_json::Value = serde_json::from_slice(&stdout)?;
        let seconds = |k: &str| summary["seconds"][k].as_f64().unwrap_or(f64::NAN);
        println!(
            "| {level} | {} | {:.2} | {:.2} | {:.0} % | {:.2} | {:.1} |",
            summary["rebuilt"],
            seconds("filter"),
            seconds("uastc"),
            100.0 * seconds("uastc") / seconds("total"),
            seconds("total"),
            summary["bytes"].as_f64().unwrap_or(0.0) / 1e6
        );
    }
    Ok(())
}
