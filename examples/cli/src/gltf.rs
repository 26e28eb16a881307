//! `matmip gltf IN.(gltf|glb) --out OUT.(gltf|glb)`: an existing glTF's
//! materials rebuilt with matmip's chains; `matmip gltf --material DIR
//! --out OUT.glb`: a material folder's chain on a plane. Either way every
//! texture holds every level (UASTC KTX2 under KHR_texture_basisu) and the
//! roughness tensor is KHR_materials_anisotropy.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use matmip::gltf::rebuild::{rebuild, RebuildOptions};
use matmip::gltf::{material_planes, Document, GltfFile, PlaneImages, PlaneOptions};
use matmip::material::ktx2::UastcLevel;
use matmip::material::{load_folder, LoadOptions, OutputSet};
use matmip::{Error, Result};

use crate::mips::{bar, parse_uastc_level, peak_memory_bytes, MethodArgs};

#[derive(Args)]
pub struct GltfArgs {
    /// A glTF (.gltf with its files or data URIs, or .glb) whose materials are rebuilt.
    #[arg(required_unless_present = "material", conflicts_with = "material")]
    input: Option<PathBuf>,
    /// Instead of an input glTF: a material folder to put on a plane (repeat it for a row of planes).
    #[arg(long)]
    material: Vec<PathBuf>,
    /// With --material: level 0 alone as plain PNG textures, as an exporter writes them (viewers make their own mips).
    #[arg(long, requires = "material", conflicts_with_all = ["fallback_png", "zstd"])]
    png: bool,
    /// Output file: .glb (binary), or .gltf with its buffer in a .bin beside it.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    chain: MethodArgs,
    /// Texture repeats across the 1 m plane (with --material); down it, as many as keep texels square.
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
    match &args.input {
        Some(input) => run_rebuild(args, input),
        None => run_plane(args, &args.material),
    }
}

/// Stages `document` as `name` (GLB, or .gltf with its buffer in `bin`);
/// the path and the bytes written.
fn stage_document(
    out: &mut OutputSet,
    name: &str,
    bin: Option<&str>,
    document: &Document,
) -> Result<(PathBuf, usize)> {
    let (bytes, bin_bytes) = match bin {
        Some(bin) if document.has_own_buffer() => {
            out.stage_bytes(bin, &document.bin)?;
            (document.to_gltf(bin), document.bin.len())
        }
        Some(bin) => (document.to_gltf(bin), 0),
        None => (document.to_glb(), 0),
    };
    let path = out.stage_bytes(name, &bytes)?;
    Ok((path, bytes.len() + bin_bytes))
}

/// The folder `path` is in.
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// `matmip gltf IN --out OUT`.
fn run_rebuild(args: &GltfArgs, input: &Path) -> Result<()> {
    let (name, bin_name) = output_names(&args.out)?;
    let method = args.chain.method()?;
    let folder = folder_of(&args.out);
    let mut out = OutputSet::begin(&folder)?;
    let visible = !args.quiet && !args.json;
    let started = Instant::now();
    let file = GltfFile::read(input)?;
    let backend = args.chain.open_backend(visible)?;
    let materials = bar(visible, 1, "materials");
    let rebuilt = rebuild(
        &file,
        &backend,
        &method,
        &RebuildOptions {
            zstd: args.zstd,
            uastc_level: args.uastc_level,
            fallback_png: args.fallback_png,
        },
        &mut |done, total, name| {
            materials.set_length(total as u64);
            materials.set_position(done as u64);
            materials.set_message(name.to_string());
        },
    )?;
    materials.finish_and_clear();
    let t = Instant::now();
    // Files the output still refers to, copied when it is written elsewhere.
    let same_folder =
        std::fs::canonicalize(folder_of(input)).ok() == std::fs::canonicalize(&folder).ok();
    let mut copied = vec![];
    if !same_folder {
        for uri in &rebuilt.external_uris {
            let relative = GltfFile::uri_relative_path(uri);
            if relative.is_absolute()
                || relative
                    .components()
                    .any(|c| c == std::path::Component::ParentDir)
            {
                return Err(Error::InvalidArgument(format!(
                    "{} refers to {uri} outside its folder: write the output beside the input",
                    input.display()
                )));
            }
            let bytes = std::fs::read(file.uri_path(uri))
                .map_err(|e| Error::decode(file.uri_path(uri), e))?;
            out.stage_bytes(&relative.to_string_lossy(), &bytes)?;
            copied.push(uri.clone());
        }
    }
    let document = &rebuilt.document;
    let bin_name = bin_name.map(|bin| {
        // A .bin the input still refers to keeps its name; ours takes another.
        match rebuilt.external_uris.contains(&bin) {
            true => bin.replace(".bin", "-mips.bin"),
            false => bin,
        }
    });
    let (path, bytes) = stage_document(&mut out, &name, bin_name.as_deref(), document)?;
    out.commit()?;
    let write = t.elapsed().as_secs_f64();
    let total = started.elapsed().as_secs_f64();
    let filter: f64 = rebuilt.materials.iter().map(|m| m.filter_seconds).sum();
    let uastc: f64 = rebuilt.materials.iter().map(|m| m.uastc_seconds).sum();
    if args.json {
        let summary = serde_json::json!({
            "input": input.to_string_lossy(),
            "out": path.to_string_lossy(),
            "filter": method.name(),
            "device": backend.description(),
            "materials": rebuilt.materials,
            "rebuilt": rebuilt.materials.iter().filter(|m| m.rebuilt).count(),
            "copied": copied,
            "bytes": bytes,
            "seconds": {"filter": filter, "uastc": uastc, "write": write, "total": total},
            "peak_memory_bytes": peak_memory_bytes(),
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).unwrap_or_default()
        );
    } else if !args.quiet {
        for m in &rebuilt.materials {
            let what = match m.rebuilt {
                true => format!(
                    "{} ({} levels{})",
                    m.textures.join(", "),
                    m.levels,
                    if m.shared.is_empty() {
                        String::new()
                    } else {
                        format!("; shared: {}", m.shared.join(", "))
                    }
                ),
                false => "unchanged".into(),
            };
            println!("{}: {what}", m.name);
            for notice in &m.notices {
                println!("  notice: {notice}");
            }
        }
        println!(
            "{} of {} materials rebuilt with {} on {} in {}",
            rebuilt.materials.iter().filter(|m| m.rebuilt).count(),
            rebuilt.materials.len(),
            method.name(),
            backend.description(),
            path.display()
        );
        println!(
            "time: filter {filter:.2} s, UASTC {uastc:.2} s ({:.0} %), write {write:.2} s, total {total:.2} s",
            100.0 * uastc / total.max(1e-9)
        );
    }
    Ok(())
}

/// `matmip gltf --material DIR... --out OUT`.
fn run_plane(args: &GltfArgs, folders: &[PathBuf]) -> Result<()> {
    // Arguments and the output folder first, before any work.
    if !(args.repeats.is_finite() && args.repeats > 0.0) {
        return Err(Error::InvalidArgument(format!(
            "--repeats {} must be a positive number",
            args.repeats
        )));
    }
    let (name, bin_name) = output_names(&args.out)?;
    let method = args.chain.method()?;
    let mut out = OutputSet::begin(&folder_of(&args.out))?;
    let visible = !args.quiet && !args.json;
    let backend = match args.png {
        true => None,
        false => Some(args.chain.open_backend(visible)?),
    };
    let started = Instant::now();
    let (mut load, mut filter) = (0.0, 0.0);
    let mut materials = vec![];
    let mut reports = vec![];
    let filtering = bar(visible, folders.len() as u64, "filtering");
    for folder in folders {
        let t = Instant::now();
        let (material, report) = load_folder(folder, &LoadOptions::default())?;
        load += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let levels = match &backend {
            Some(backend) => backend.pyramid(&method, material, &mut |_, _| {})?.levels,
            None => vec![material],
        };
        filter += t.elapsed().as_secs_f64();
        materials.push((report.name.clone(), levels));
        reports.push(report);
        filtering.inc(1);
    }
    filtering.finish_and_clear();
    let t = Instant::now();
    let encoding = bar(visible, 1, "encoding");
    let document = material_planes(
        &materials,
        &PlaneOptions {
            repeats: args.repeats,
            images: match args.png {
                true => PlaneImages::Png,
                false => PlaneImages::Ktx2 {
                    fallback_png: args.fallback_png,
                },
            },
            zstd: args.zstd,
            uastc_level: args.uastc_level,
        },
    )?;
    encoding.finish_and_clear();
    let encode = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let (path, bytes) = stage_document(&mut out, &name, bin_name.as_deref(), &document)?;
    out.commit()?;
    let write = t.elapsed().as_secs_f64();
    let total = started.elapsed().as_secs_f64();
    let levels = materials.first().map_or(0, |(_, l)| l.len());
    let device = backend
        .as_ref()
        .map_or_else(|| "none (PNG level 0)".into(), |b| b.description());
    if args.json {
        let summary = serde_json::json!({
            "out": path.to_string_lossy(),
            "materials": reports,
            "filter": method.name(),
            "device": device,
            "levels": levels,
            "bytes": bytes,
            "seconds": {"load": load, "filter": filter, "encode": encode, "write": write, "total": total},
            "peak_memory_bytes": peak_memory_bytes(),
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).unwrap_or_default()
        );
    } else if !args.quiet {
        let names: Vec<&str> = reports.iter().map(|r| r.name.as_str()).collect();
        println!(
            "{} on planes ({levels} levels of {} on {device}) in {}",
            names.join(", "),
            method.name(),
            path.display()
        );
        println!(
            "time: load {load:.2} s, filter {filter:.2} s, encoding {encode:.2} s ({:.0} %), write {write:.2} s, total {total:.2} s",
            100.0 * encode / total.max(1e-9)
        );
    }
    Ok(())
}
