//! `matmip mips`: load a material folder, build its mip chain (Vulkan or
//! the CPU backend), write every level and print a summary.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use matmip::material::{
    load_folder, write_levels, EdgeMode, LoadOptions, NormalConvention, OutputFormat, OutputSet,
    PngDepth, WriteOptions, MAP_ENCODINGS,
};
use matmip::mip::Method;
use matmip::{Backend, ContextOptions, Result};

use crate::backend::BackendArg;
use crate::eval::BrdfArg;
use crate::methods::parse_method_name;

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    Png,
    Exr,
    /// KTX 2.0: one file per map with the whole chain.
    Ktx2,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum ConventionArg {
    Auto,
    Gl,
    Dx,
}

#[derive(Clone, Copy, ValueEnum)]
enum OutConventionArg {
    /// The convention of the input normal map.
    Same,
    Gl,
    Dx,
}

#[derive(Clone, Copy, ValueEnum)]
enum EdgeArg {
    Repeat,
    Clamp,
}

#[derive(Clone, Copy, ValueEnum)]
enum DepthArg {
    /// 8-bit colour and metallic, 16-bit normal, roughness and height.
    Auto,
    #[value(name = "8")]
    Eight,
    #[value(name = "16")]
    Sixteen,
}

#[derive(Args)]
pub struct MipsArgs {
    /// Folder of one material's maps (ambientCG, Poly Haven, Substance or plain names).
    material: PathBuf,
    /// Output folder for `<map>_mip<k>.<ext>` files.
    #[arg(long)]
    out: PathBuf,
    /// Mip filter: mipnet (MIPNet, the default), box, toksvig (Filament), toksvig-godot, toksvig-ea, lean, sggx-linear.
    #[arg(long, default_value = "mipnet", value_parser = parse_method_name)]
    filter: String,
    /// BRDF the mips are made for (picks the built-in MIPNet model).
    #[arg(long, value_enum, default_value = "ggx")]
    brdf: BrdfArg,
    /// MIPNet model (.safetensors with its .json beside it) instead of the built-in one.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Where the chain is built.
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendArg,
    /// Output file format.
    #[arg(long, value_enum, default_value = "png")]
    format: FormatArg,
    /// Zstandard-supercompress the levels (KTX2 only).
    #[arg(long)]
    zstd: bool,
    /// Normal-map convention of the input (auto: from the file name, else from the height map).
    #[arg(long, value_enum, default_value = "auto")]
    normal_convention: ConventionArg,
    /// Normal-map convention of the output.
    #[arg(long, value_enum, default_value = "same")]
    out_normal_convention: OutConventionArg,
    /// Bit depth of PNG output.
    #[arg(long, value_enum, default_value = "auto")]
    png_depth: DepthArg,
    /// Border handling where neighbours are read: repeat (tileable maps) or clamp.
    #[arg(long, value_enum, default_value = "repeat")]
    edge: EdgeArg,
    /// Print the summary as JSON on stdout (no progress bar, notices in the JSON).
    #[arg(long)]
    json: bool,
    /// No progress bar and no notices.
    #[arg(long, short)]
    quiet: bool,
}

fn bar(args: &MipsArgs, len: u64, message: &'static str) -> ProgressBar {
    if args.quiet || args.json {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len).with_message(message);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg:<12} [{bar:30}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

/// A "compiling kernels (first run)" bar that appears once building the
/// pipelines has taken more than a second (an empty pipeline cache).
fn compile_progress(args: &MipsArgs) -> matmip::gpu::CompileProgress {
    let bar = bar(args, 1, "compiling kernels (first run)");
    let visible = !bar.is_hidden();
    bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    let started = std::sync::OnceLock::new();
    Box::new(move |done, total| {
        let started = started.get_or_init(Instant::now);
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        if visible && bar.is_hidden() && started.elapsed().as_secs_f64() > 1.0 {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        if done == total {
            bar.finish_and_clear();
        }
    })
}

pub fn run(args: &MipsArgs) -> Result<()> {
    let started = Instant::now();
    if args.zstd && !matches!(args.format, FormatArg::Ktx2) {
        return Err(matmip::Error::InvalidArgument(
            "--zstd applies to --format ktx2 only".into(),
        ));
    }
    // Every argument (the model included) and the output folder are checked
    // before any work; the previous output stays whole until the commit.
    let method = Method::from_name(&args.filter, args.model.as_deref(), args.brdf.model())?;
    let mut out = OutputSet::begin(&args.out)?;
    let options = LoadOptions {
        normal_convention: match args.normal_convention {
            ConventionArg::Auto => None,
            ConventionArg::Gl => Some(NormalConvention::Gl),
            ConventionArg::Dx => Some(NormalConvention::Dx),
        },
        edge: match args.edge {
            EdgeArg::Repeat => EdgeMode::Repeat,
            EdgeArg::Clamp => EdgeMode::Clamp,
        },
    };
    let loading = bar(args, 1, "loading");
    let (material, report) = load_folder(&args.material, &options)?;
    loading.finish_and_clear();
    let load_s = started.elapsed().as_secs_f64();
    if !args.quiet && !args.json {
        eprintln!(
            "material {} ({}x{})",
            report.name, material.width, material.height
        );
        for m in &report.maps {
            eprintln!(
                "  {:<16} {} ({} ch, {}-bit)",
                m.kind.name(),
                m.path.display(),
                m.channels,
                m.bits
            );
        }
        eprintln!(
            "  normal convention {} ({})",
            report.normal_convention.name(),
            report.convention_source
        );
        for n in &report.notices {
            eprintln!("  notice: {n}");
        }
        for p in &report.ignored {
            eprintln!("  ignored: {}", p.display());
        }
    }

    let t = Instant::now();
    let backend = Backend::open(
        args.backend.kind(),
        &ContextOptions {
            pipeline_cache_dir: cache_dir(),
            ..ContextOptions::default()
        },
    )?;
    if let Some(ctx) = backend.context() {
        ctx.on_compile(compile_progress(args))?;
    }
    let filtering = bar(args, 1, "filtering");
    let pyramid = backend.pyramid(&method, &material, &mut |done, total| {
        filtering.set_length(total as u64);
        filtering.set_position(done as u64);
    })?;
    filtering.finish_and_clear();
    let filter_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let write = WriteOptions {
        format: match args.format {
            FormatArg::Png => OutputFormat::Png,
            FormatArg::Exr => OutputFormat::Exr,
            FormatArg::Ktx2 => OutputFormat::Ktx2 { zstd: args.zstd },
        },
        png_depth: match args.png_depth {
            DepthArg::Auto => PngDepth::Auto,
            DepthArg::Eight => PngDepth::Eight,
            DepthArg::Sixteen => PngDepth::Sixteen,
        },
        normal_convention: match args.out_normal_convention {
            OutConventionArg::Same => report.normal_convention,
            OutConventionArg::Gl => NormalConvention::Gl,
            OutConventionArg::Dx => NormalConvention::Dx,
        },
    };
    let file_count = match args.format {
        FormatArg::Ktx2 => 1,
        _ => pyramid.levels.len(),
    } * matmip::material::LEVEL_MAP_NAMES.len();
    let writing = bar(args, file_count as u64, "writing");
    let files = write_levels(&pyramid.levels, &mut out, &write, &mut |done, _| {
        writing.set_position(done as u64)
    })?;
    writing.finish_and_clear();
    let manifest = serde_json::json!({
        "material": report.name,
        "source": args.material.to_string_lossy(),
        "filter": method.name(),
        "model": model_json(&method),
        "brdf": args.brdf.model().name(),
        "device": backend.description(),
        "normal_convention": write.normal_convention.name(),
        "format": match args.format { FormatArg::Png => "png", FormatArg::Exr => "exr", FormatArg::Ktx2 => "ktx2" },
        "supercompression": if args.zstd { "zstd" } else { "none" },
        "ktx2_formats": matches!(args.format, FormatArg::Ktx2).then(|| matmip::material::LEVEL_MAP_NAMES.iter().map(|m| serde_json::json!({"map": m, "vk_format": matmip::material::ktx2::Ktx2Format::of_map(m).name()})).collect::<Vec<_>>()),
        "maps": MAP_ENCODINGS.iter().map(|(map, encoding)| serde_json::json!({"map": map, "encoding": encoding})).collect::<Vec<_>>(),
        "levels": pyramid.levels.iter().enumerate().map(|(k, l)| serde_json::json!({"level": k, "width": l.width, "height": l.height})).collect::<Vec<_>>(),
        "files": files,
    });
    let manifest_path = out.stage_bytes(
        "manifest.json",
        serde_json::to_string_pretty(&manifest)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    out.commit()?;
    let write_s = t.elapsed().as_secs_f64();
    let total_s = started.elapsed().as_secs_f64();

    if args.json {
        let summary = serde_json::json!({
            "material": report,
            "filter": method.name(),
            "model": model_json(&method),
            "manifest": manifest_path.to_string_lossy(),
            "device": backend.description(),
            "levels": pyramid.levels.iter().enumerate().map(|(k, l)| serde_json::json!({"level": k, "width": l.width, "height": l.height})).collect::<Vec<_>>(),
            "files": files,
            "seconds": {"load": load_s, "filter": filter_s, "upload": pyramid.wall.upload_ms / 1e3, "execute": pyramid.wall.execute_ms / 1e3, "kernels": pyramid.gpu_milliseconds() / 1e3, "download": pyramid.wall.download_ms / 1e3, "write": write_s, "total": total_s},
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).unwrap_or_default()
        );
        return Ok(());
    }
    if args.quiet {
        return Ok(());
    }
    let sizes: Vec<String> = pyramid
        .levels
        .iter()
        .map(|l| format!("{}x{}", l.width, l.height))
        .collect();
    println!(
        "{} levels ({}) with {} on {}",
        pyramid.levels.len(),
        sizes.join(", "),
        method.name(),
        backend.description()
    );
    println!(
        "{} files and manifest.json in {}",
        files.len(),
        args.out.display()
    );
    let kernels = match backend {
        Backend::Vulkan(_) => format!(" ({:.1} ms in kernels)", pyramid.gpu_milliseconds()),
        Backend::Cpu => String::new(),
    };
    println!(
        "time: load {load_s:.2} s, filter {filter_s:.2} s wall{kernels}, write {write_s:.2} s, total {total_s:.2} s"
    );
    Ok(())
}

/// `$XDG_CACHE_HOME/matmip` or `~/.cache/matmip`, where the pipeline cache persists.
fn cache_dir() -> Option<PathBuf> {
    std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .map(|d| d.join("matmip"))
}

/// What the manifest says of a MIPNet model.
fn model_json(method: &Method) -> serde_json::Value {
    match method {
        Method::MipNet(m) => {
            serde_json::json!({"source": m.source, "preset": m.preset, "width_a": m.width_a, "width_b": m.width_b, "brdf": m.brdf.name()})
        }
        Method::Filter(_) => serde_json::Value::Null,
    }
}
