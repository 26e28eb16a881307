//! `matmip mips`: load a material folder, build its mip chain (Vulkan or
//! the CPU backend), write every level and print a summary.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use matmip::banded::{build_banded, BandPlan};
use matmip::material::ktx2::UastcLevel;
use matmip::material::{
    write_levels, written_maps, EdgeMode, FolderReader, LoadOptions, LoadReport, NormalConvention,
    OutputFormat, OutputSet, PngCompression, PngDepth, WriteOptions, WrittenFile,
};
use matmip::mip::{Method, WallTimes};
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

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum PackArg {
    /// glTF's occlusion-roughness-metallic texture (R occlusion, G roughness, B metallic).
    Orm,
}

#[derive(Clone, Copy, ValueEnum)]
enum DepthArg {
    /// 8-bit color and metallic, 16-bit normal, roughness and height.
    Auto,
    #[value(name = "8")]
    Eight,
    #[value(name = "16")]
    Sixteen,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum CompressionArg {
    /// PNG-tuned deflate: an order of magnitude faster to write, files about 40 % larger.
    Fast,
    /// zlib's default level.
    Balanced,
    /// The smallest files, slower than balanced.
    High,
}

/// Which chain is built and where: shared by `mips`, `batch` and `gltf`.
#[derive(Args, Clone)]
pub struct MethodArgs {
    /// Mip filter: mipnet (MIPNet, the default), box, toksvig (Filament), toksvig-godot, toksvig-ea, lean, sggx-linear, sggx-weighted, albedo-weighted.
    #[arg(long, default_value = Method::MIPNET, value_parser = parse_method_name)]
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
}

impl MethodArgs {
    /// The method (its model loaded and checked).
    pub fn method(&self) -> Result<Method> {
        Method::from_name(&self.filter, self.model.as_deref(), self.brdf.model())
    }

    /// Opens the backend these arguments ask for.
    pub fn open_backend(&self, show_compiling: bool) -> Result<Backend> {
        open_backend(self.backend.kind(), show_compiling)
    }
}

/// What decides a material's outputs: shared by `mips` and `batch`.
#[derive(Args, Clone)]
pub struct BuildArgs {
    #[command(flatten)]
    chain: MethodArgs,
    /// Output file format.
    #[arg(long, value_enum, default_value = "png")]
    format: FormatArg,
    /// Zstandard-supercompress the levels (KTX2 only).
    #[arg(long)]
    zstd: bool,
    /// UASTC blocks encoded by Basis Universal (KHR_texture_basisu, for glTF
    /// viewers) instead of plain texels (KTX2 only).
    #[arg(long)]
    uastc: bool,
    /// The UASTC encoder's level: fastest, faster, default, slower, veryslow.
    #[arg(long, default_value = "default", value_parser = parse_uastc_level)]
    uastc_level: UastcLevel,
    /// Normal-map convention of the input (auto: from the file name, else from the height map).
    #[arg(long, value_enum, default_value = "auto")]
    normal_convention: ConventionArg,
    /// Normal-map convention of the output.
    #[arg(long, value_enum, default_value = "same")]
    out_normal_convention: OutConventionArg,
    /// Bit depth of PNG output.
    #[arg(long, value_enum, default_value = "auto")]
    png_depth: DepthArg,
    /// Deflate effort of PNG output (the texels are the same at every setting).
    #[arg(long, value_enum, default_value = "fast")]
    png_compression: CompressionArg,
    /// Also write a packed texture per level: orm (`orm_mip<k>`, glTF's occlusionTexture and metallicRoughnessTexture in one).
    #[arg(long, value_enum)]
    pack: Option<PackArg>,
    /// Border handling where neighbours are read: repeat (tileable maps) or clamp.
    #[arg(long, value_enum, default_value = "repeat")]
    edge: EdgeArg,
    /// Refuse maps of more texels than this (checked from the headers before
    /// decoding; exit 8), to bound memory on a farm: a material takes about
    /// 44 bytes per texel while it is built.
    #[arg(long, value_name = "N")]
    max_texels: Option<u64>,
    /// Memory to stay within (bytes; K, M, G suffixes). A material whose
    /// whole build would take more is built in bands of rows, read and
    /// written as it goes (PNG output), with the same levels.
    #[arg(long, value_name = "BYTES", default_value = "4G", value_parser = parse_bytes)]
    memory_budget: u64,
}

/// A UASTC encoder level by name.
pub fn parse_uastc_level(text: &str) -> std::result::Result<UastcLevel, String> {
    UastcLevel::from_name(text).ok_or_else(|| {
        let names: Vec<&str> = UastcLevel::ALL.iter().map(|l| l.name()).collect();
        format!("{text:?} is not a UASTC level ({})", names.join(", "))
    })
}

/// A byte count such as 512M or 4G (binary multiples).
fn parse_bytes(text: &str) -> std::result::Result<u64, String> {
    let upper = text.trim().to_ascii_uppercase();
    let digits = upper.trim_end_matches(['B', 'I']);
    let (number, shift) = match digits.chars().last() {
        Some('K') => (&digits[..digits.len() - 1], 10),
        Some('M') => (&digits[..digits.len() - 1], 20),
        Some('G') => (&digits[..digits.len() - 1], 30),
        Some('T') => (&digits[..digits.len() - 1], 40),
        _ => (digits, 0),
    };
    number
        .trim()
        .parse::<u64>()
        .ok()
        .and_then(|n| n.checked_mul(1u64 << shift))
        .filter(|&n| n > 0)
        .ok_or_else(|| format!("{text:?} is not a byte count such as 512M or 4G"))
}

#[derive(Args)]
pub struct MipsArgs {
    /// Folder of one material's maps (ambientCG, Poly Haven, Substance or plain names).
    material: PathBuf,
    /// Output folder for `<map>_mip<k>.<ext>` files.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    build: BuildArgs,
    /// Print the summary as JSON on stdout (no progress bar, notices in the JSON).
    #[arg(long)]
    json: bool,
    /// No progress bar and no notices.
    #[arg(long, short)]
    quiet: bool,
}

/// A progress bar on stderr, or a hidden one when `visible` is false.
pub fn bar(visible: bool, len: u64, message: &'static str) -> ProgressBar {
    if !visible {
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
pub fn compile_progress(visible: bool) -> matmip::gpu::CompileProgress {
    let bar = bar(visible, 1, "compiling kernels (first run)");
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

impl BuildArgs {
    /// Checks the arguments that need no input (the model included) and
    /// returns the method.
    pub fn method(&self) -> Result<Method> {
        for (given, flag) in [(self.zstd, "--zstd"), (self.uastc, "--uastc")] {
            if given && !matches!(self.format, FormatArg::Ktx2) {
                return Err(matmip::Error::InvalidArgument(format!(
                    "{flag} applies to --format ktx2 only"
                )));
            }
        }
        self.chain.method()
    }

    /// Opens the backend these arguments ask for.
    pub fn open_backend(&self, show_compiling: bool) -> Result<Backend> {
        self.chain.open_backend(show_compiling)
    }

    fn load_options(&self) -> LoadOptions {
        LoadOptions {
            normal_convention: match self.normal_convention {
                ConventionArg::Auto => None,
                ConventionArg::Gl => Some(NormalConvention::Gl),
                ConventionArg::Dx => Some(NormalConvention::Dx),
            },
            edge: match self.edge {
                EdgeArg::Repeat => EdgeMode::Repeat,
                EdgeArg::Clamp => EdgeMode::Clamp,
            },
            max_texels: self.max_texels,
        }
    }

    fn write_options(&self, input: NormalConvention) -> WriteOptions {
        WriteOptions {
            format: match self.format {
                FormatArg::Png => OutputFormat::Png,
                FormatArg::Exr => OutputFormat::Exr,
                FormatArg::Ktx2 => OutputFormat::Ktx2 {
                    zstd: self.zstd,
                    uastc: self.uastc.then_some(self.uastc_level),
                },
            },
            png_depth: match self.png_depth {
                DepthArg::Auto => PngDepth::Auto,
                DepthArg::Eight => PngDepth::Eight,
                DepthArg::Sixteen => PngDepth::Sixteen,
            },
            png_compression: match self.png_compression {
                CompressionArg::Fast => PngCompression::Fast,
                CompressionArg::Balanced => PngCompression::Balanced,
                CompressionArg::High => PngCompression::High,
            },
            normal_convention: match self.out_normal_convention {
                OutConventionArg::Same => input,
                OutConventionArg::Gl => NormalConvention::Gl,
                OutConventionArg::Dx => NormalConvention::Dx,
            },
            pack_orm: self.pack == Some(PackArg::Orm),
        }
    }

    fn format_name(&self) -> &'static str {
        match self.format {
            FormatArg::Png => "png",
            FormatArg::Exr => "exr",
            FormatArg::Ktx2 => "ktx2",
        }
    }

    /// Every option that changes the files written, by name (the backend
    /// is not one: both give the same levels to 1e-4).
    pub fn output_options(&self) -> serde_json::Value {
        let mut options = serde_json::json!({
            "filter": self.chain.filter,
            "brdf": self.chain.brdf.model().name(),
            "format": self.format_name(),
            "zstd": self.zstd,
            "uastc": self.uastc.then(|| self.uastc_level.name()),
            "normal_convention": value_name(&self.normal_convention),
            "out_normal_convention": value_name(&self.out_normal_convention),
            "png_depth": value_name(&self.png_depth),
            "edge": value_name(&self.edge),
        });
        // Only when given, so that the build keys of earlier outputs hold.
        if let Some(pack) = &self.pack {
            options["pack"] = serde_json::json!(value_name(pack));
        }
        if self.png_compression != CompressionArg::Fast {
            options["png_compression"] = serde_json::json!(value_name(&self.png_compression));
        }
        options
    }
}

/// The clap name of an argument's value.
fn value_name<T: ValueEnum>(v: &T) -> String {
    v.to_possible_value()
        .map_or_else(String::new, |v| v.get_name().to_owned())
}

/// Seconds spent in each stage of one material.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Seconds {
    pub load: f64,
    pub filter: f64,
    pub upload: f64,
    pub execute: f64,
    pub kernels: f64,
    pub download: f64,
    pub write: f64,
    pub total: f64,
}

/// What building one material gave.
pub struct Built {
    pub report: LoadReport,
    pub method: String,
    /// (width, height) of every level.
    pub levels: Vec<(u32, u32)>,
    pub files: Vec<WrittenFile>,
    pub manifest: PathBuf,
    pub seconds: Seconds,
    /// The bands of rows it was built in, if the whole build was over the memory budget.
    pub bands: Option<BandPlan>,
}

/// Loads the material in `dir`, builds its chain by `method` on `backend`
/// and writes every level and `manifest.json` (with `extra`'s fields added)
/// into `out`, all or nothing. `visible` shows the progress bars;
/// `on_loaded` sees what loading found and the size before the build.
#[allow(clippy::too_many_arguments)]
pub fn build_material(
    dir: &Path,
    mut out: OutputSet,
    args: &BuildArgs,
    method: &Method,
    backend: &Backend,
    mut extra: serde_json::Map<String, serde_json::Value>,
    visible: bool,
    on_loaded: &mut dyn FnMut(&LoadReport, (u32, u32)),
) -> Result<Built> {
    let started = Instant::now();
    let loading = bar(visible, 1, "loading");
    let png = matches!(args.format, FormatArg::Png);
    let mut plan = None;
    let mut reader = FolderReader::open(dir, &args.load_options(), &mut |w, h| {
        plan = BandPlan::for_budget(w, h, method, args.memory_budget);
        plan.is_some() && png
    })?;
    loading.finish_and_clear();
    let load = started.elapsed().as_secs_f64();
    on_loaded(reader.report(), reader.size());
    let write = args.write_options(reader.report().normal_convention);
    let maps = written_maps(reader.has_occlusion(), &write);

    let t = Instant::now();
    let mut banded = None;
    let (levels, files, wall, kernels, write_seconds) = match plan.filter(|_| png) {
        Some(plan) => {
            let banding = bar(visible, plan.bands as u64, "bands");
            let build = build_banded(
                &mut reader,
                backend,
                method,
                &plan,
                &mut out,
                &write,
                &mut |done, _| banding.set_position(done as u64),
            )?;
            banding.finish_and_clear();
            extra.insert("bands".into(), serde_json::json!(plan));
            banded = Some(plan);
            (build.sizes, build.files, WallTimes::default(), 0.0, 0.0)
        }
        None => {
            if plan.is_some() && visible {
                eprintln!(
                    "  notice: {} writes whole levels: the build takes more than --memory-budget",
                    args.format_name()
                );
            }
            let material = reader.read_rows(reader.size().1)?;
            let filtering = bar(visible, 1, "filtering");
            let pyramid = backend.pyramid(method, material, &mut |done, total| {
                filtering.set_length(total as u64);
                filtering.set_position(done as u64);
            })?;
            filtering.finish_and_clear();
            let t = Instant::now();
            let file_count = match args.format {
                FormatArg::Ktx2 => 1,
                _ => pyramid.levels.len(),
            } * maps.len();
            let writing = bar(visible, file_count as u64, "writing");
            let files = write_levels(&pyramid.levels, &mut out, &write, &mut |done, _| {
                writing.set_position(done as u64)
            })?;
            writing.finish_and_clear();
            let sizes = pyramid.levels.iter().map(|l| (l.width, l.height)).collect();
            let write_seconds = t.elapsed().as_secs_f64();
            (
                sizes,
                files,
                pyramid.wall,
                pyramid.gpu_milliseconds(),
                write_seconds,
            )
        }
    };
    let filter = t.elapsed().as_secs_f64() - write_seconds;
    let report = reader.report().clone();
    let mut manifest = serde_json::json!({
        "material": report.name,
        "source": dir.to_string_lossy(),
        "filter": method.name(),
        "model": model_json(method),
        "brdf": args.chain.brdf.model().name(),
        "device": backend.description(),
        "normal_convention": write.normal_convention.name(),
        "format": args.format_name(),
        "supercompression": if args.zstd { "zstd" } else { "none" },
        "ktx2_formats": matches!(args.format, FormatArg::Ktx2).then(|| maps.iter().map(|m| serde_json::json!({"map": m, "vk_format": if args.uastc { "VK_FORMAT_UNDEFINED (UASTC, KHR_texture_basisu)" } else { matmip::material::ktx2::Ktx2Format::of_map(*m).name() }})).collect::<Vec<_>>()),
        "maps": maps.iter().map(|map| serde_json::json!({"map": map, "encoding": map.encoding()})).collect::<Vec<_>>(),
        "levels": levels_json(&levels),
        "files": files,
    });
    if let Some(fields) = manifest.as_object_mut() {
        fields.extend(extra);
    }
    let manifest_path = out.stage_bytes(
        "manifest.json",
        serde_json::to_string_pretty(&manifest)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    out.commit()?;
    let seconds = Seconds {
        load,
        filter,
        upload: wall.upload_ms / 1e3,
        execute: wall.execute_ms / 1e3,
        kernels: kernels / 1e3,
        download: wall.download_ms / 1e3,
        write: write_seconds,
        total: started.elapsed().as_secs_f64(),
    };
    Ok(Built {
        report,
        method: method.name().to_string(),
        levels,
        files,
        manifest: manifest_path,
        seconds,
        bands: banded,
    })
}

fn levels_json(levels: &[(u32, u32)]) -> serde_json::Value {
    levels
        .iter()
        .enumerate()
        .map(|(k, (w, h))| serde_json::json!({"level": k, "width": w, "height": h}))
        .collect()
}

/// Prints what loading found (the material, its maps, notices).
fn print_report(report: &LoadReport, (width, height): (u32, u32)) {
    eprintln!("material {} ({width}x{height})", report.name);
    for m in &report.maps {
        eprintln!(
            "  {:<17} {} ({} ch, {}-bit)",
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

pub fn run(args: &MipsArgs) -> Result<()> {
    // Every argument (the model included) and the output folder are checked
    // before any work; the previous output stays whole until the commit.
    let method = args.build.method()?;
    let out = OutputSet::begin(&args.out)?;
    let visible = !args.quiet && !args.json;
    let backend = args.build.open_backend(visible)?;
    let built = build_material(
        &args.material,
        out,
        &args.build,
        &method,
        &backend,
        serde_json::Map::new(),
        visible,
        &mut |report, size| {
            if visible {
                print_report(report, size);
            }
        },
    )?;
    let s = built.seconds;
    if args.json {
        let summary = serde_json::json!({
            "material": built.report,
            "filter": built.method,
            "model": model_json(&method),
            "manifest": built.manifest.to_string_lossy(),
            "device": backend.description(),
            "levels": levels_json(&built.levels),
            "files": built.files,
            "bands": built.bands,
            "seconds": s,
            "peak_memory_bytes": peak_memory_bytes(),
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
    let sizes: Vec<String> = built
        .levels
        .iter()
        .map(|(w, h)| format!("{w}x{h}"))
        .collect();
    println!(
        "{} levels ({}) with {} on {}",
        built.levels.len(),
        sizes.join(", "),
        built.method,
        backend.description()
    );
    println!(
        "{} files and manifest.json in {}",
        built.files.len(),
        args.out.display()
    );
    if let Some(plan) = built.bands {
        println!(
            "built in {} bands of {} rows (levels 0-{} band by band) to stay within --memory-budget",
            plan.bands, plan.band_rows, plan.band_levels
        );
    }
    let kernels = match backend {
        Backend::Vulkan(_) => format!(" ({:.1} ms in kernels)", s.kernels * 1e3),
        Backend::Cpu => String::new(),
    };
    println!(
        "time: load {:.2} s, filter {:.2} s wall{kernels}, write {:.2} s, total {:.2} s",
        s.load, s.filter, s.write, s.total
    );
    Ok(())
}

/// Opens the backend `kind`, with the pipeline cache on disk and the
/// "compiling kernels" bar when `show_compiling`.
pub fn open_backend(kind: matmip::BackendKind, show_compiling: bool) -> Result<Backend> {
    let backend = Backend::open(
        kind,
        &ContextOptions {
            pipeline_cache_dir: cache_dir(),
            ..ContextOptions::default()
        },
    )?;
    if let Some(ctx) = backend.context() {
        ctx.on_compile(compile_progress(show_compiling))?;
    }
    Ok(backend)
}

/// This process's peak resident memory (Linux: VmHWM), if the platform says.
pub fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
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
