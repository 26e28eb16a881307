//! `matmip gltf --material DIR --out OUT.glb`: a material folder's chain on
//! a plane, as a glTF whose textures hold every level (UASTC KTX2 under
//! KHR_texture_basisu, with KHR_materials_anisotropy).

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use matmip::gltf::{material_plane, PlaneOptions};
use matmip::material::ktx2::UastcLevel;
use matmip::material::{load_folder, LoadOptions, OutputSet};
use matmip::{Error, Result};

use crate::mips::{bar, parse_uastc_level, peak_memory_bytes, MethodArgs};

#[derive(Args)]
pub struct GltfArgs {
    /// The material folder to put on the plane.
    #[arg(long)]
    material: PathBuf,
    /// Output file: .glb (binary), or .gltf with its buffer in a .bin beside it.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    chain: MethodArgs,
    /// Texture repeats across each side of the 1 m plane.
    #[arg(long, default_value_t = 4.0)]
    repeats: f32,
    /// Zstandard-supercompress the KTX2 levels.
    #[arg(long)]
    zstd: bool,
    /// The UASTC encoder's level: fastest, faster, default, slower, veryslow.
    #[arg(long, default_value = "default", value_parser = parse_uastc_level)]
    uastc_level: UastcLevel,
    /// Also a PNG of each texture's level 0 for viewers without KTX2 (they make their own mips).
    #[arg(long)]
    fallback_png: bool,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

/// The file names the output takes: the main file, and the buffer's if separate.
fn output_names(out: &Path) -> Result<(String, Option<String>)> {
    let bad = |why: &str| Error::InvalidArgument(format!("--out {}: {why}", out.display()));
    let name = out
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| bad("not a file name"))?
        .to_string();
    let extension = out.extension().and_then(|e| e.to_str()).unwrap_or("");
    match extension.to_ascii_lowercase().as_str() {
        "glb" => Ok((name, None)),
        "gltf" => {
            let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
            Ok((name, Some(format!("{stem}.bin"))))
        }
        _ => Err(bad("the file must end in .glb or .gltf")),
    }
}

pub fn run(args: &GltfArgs) -> Result<()> {
    // Arguments and the output folder first, before any work.
    if !(args.repeats.is_finite() && args.repeats > 0.0) {
        return Err(Error::InvalidArgument(format!(
            "--repeats {} must be a positive number",
            args.repeats
        )));
    }
    let (name, bin_name) = output_names(&args.out)?;
    let method = args.chain.method()?;
    let folder = match args.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut out = OutputSet::begin(&folder)?;
    let visible = !args.quiet && !args.json;
    let backend = args.chain.open_backend(visible)?;
    let started = Instant::now();
    let (material, report) = load_folder(&args.material, &LoadOptions::default())?;
    let load = started.elapsed().as_secs_f64();
    let t = Instant::now();
    let filtering = bar(visible, 1, "filtering");
    let pyramid = backend.pyramid(&method, &material, &mut |done, total| {
        filtering.set_length(total as u64);
        filtering.set_position(done as u64);
    })?;
    filtering.finish_and_clear();
    let filter = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let encoding = bar(visible, 1, "UASTC encoding");
    let document = material_plane(
        &pyramid.levels,
        &PlaneOptions {
            name: report.name.clone(),
            repeats: args.repeats,
            zstd: args.zstd,
            uastc_level: args.uastc_level,
            fallback_png: args.fallback_png,
        },
    )?;
    encoding.finish_and_clear();
    let encode = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let bytes = match &bin_name {
        Some(bin) => {
            out.stage_bytes(bin, &document.bin)?;
            document.to_gltf(bin)
        }
        None => document.to_glb(),
    };
    let path = out.stage_bytes(&name, &bytes)?;
    out.commit()?;
    let write = t.elapsed().as_secs_f64();
    let total = started.elapsed().as_secs_f64();
    if args.json {
        let summary = serde_json::json!({
            "out": path.to_string_lossy(),
            "material": report,
            "filter": method.name(),
            "device": backend.description(),
            "levels": pyramid.levels.len(),
            "bytes": bytes.len() + bin_name.as_ref().map_or(0, |_| document.bin.len()),
            "seconds": {"load": load, "filter": filter, "uastc": encode, "write": write, "total": total},
            "peak_memory_bytes": peak_memory_bytes(),
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).unwrap_or_default()
        );
    } else if !args.quiet {
        println!(
            "{} on a plane ({} levels of {} on {}) in {}",
            report.name,
            pyramid.levels.len(),
            method.name(),
            backend.description(),
            path.display()
        );
        println!(
            "time: load {load:.2} s, filter {filter:.2} s, UASTC {encode:.2} s ({:.0} %), write {write:.2} s, total {total:.2} s",
            100.0 * encode / total.max(1e-9)
        );
    }
    Ok(())
}
