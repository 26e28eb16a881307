//! `matmip eval`: measure mip filters against the supersampled ground truth
//! of the orthographic protocol, per level, with FLIP, L1 and MSE.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use matmip::brdf::BrdfModel;
use matmip::eval::protocol::evaluation_configs;
use matmip::eval::metrics::{flip_heat_map, to_rgb8};
use matmip::eval::{evaluate, figures, Backend, ConfigImages, FilterReport, Metrics, PROTOCOL};
use matmip::material::{load_folder, LoadOptions};
use matmip::{Context, ContextOptions, Error, Result};

use crate::methods::{methods, parse_method_name, pyramids};

#[derive(Clone, Copy, ValueEnum)]
pub enum BrdfArg {
    Ggx,
    Beckmann,
    /// Ashikhmin-Shirley.
    As,
}

impl BrdfArg {
    pub fn model(self) -> BrdfModel {
        match self {
            BrdfArg::Ggx => BrdfModel::Ggx,
            BrdfArg::Beckmann => BrdfModel::Beckmann,
            BrdfArg::As => BrdfModel::AshikhminShirley,
        }
    }
}

#[derive(Args)]
pub struct EvalArgs {
    /// Material folders.
    #[arg(required = true)]
    materials: Vec<PathBuf>,
    /// Comma-separated filters to compare: mipnet, box, toksvig, toksvig-godot, toksvig-ea, lean, sggx-linear.
    #[arg(long, default_value = "box,toksvig,lean,sggx-linear,mipnet", value_delimiter = ',', value_parser = parse_method_name)]
    filters: Vec<String>,
    /// BRDF of the renderer (and of the built-in MIPNet model).
    #[arg(long, value_enum, default_value = "ggx")]
    brdf: BrdfArg,
    /// MIPNet model (.safetensors with its .json beside it) instead of the built-in one.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Also write the report as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write side-by-side images (ground truth | each filter, FLIP heat maps)
    /// per level and error-vs-level plots into this folder.
    #[arg(long)]
    images: Option<PathBuf>,
    /// The light-view pair (0..=64) the side-by-side images show.
    #[arg(long, default_value_t = 27)]
    image_config: usize,
    /// Render on the CPU reference instead of the GPU (slow; for checking).
    #[arg(long)]
    cpu: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

/// One material's reports.
struct MaterialReport {
    name: String,
    filters: Vec<FilterReport>,
}

fn metrics_json(m: &Metrics) -> serde_json::Value {
    serde_json::json!({"flip": m.flip, "l1": m.l1, "mse": m.mse})
}

fn report_json(args: &EvalArgs, materials: &[MaterialReport]) -> serde_json::Value {
    let mut mean: BTreeMap<String, Vec<Metrics>> = BTreeMap::new();
    let mats: Vec<serde_json::Value> = materials
        .iter()
        .map(|m| {
            let filters: serde_json::Map<String, serde_json::Value> = m
                .filters
                .iter()
                .map(|f| {
                    mean.entry(f.filter.clone()).or_default().push(f.mean);
                    let mut v = metrics_json(&f.mean);
                    v["levels"] = f.levels.iter().map(|l| serde_json::json!({"level": l.level, "flip": l.metrics.flip, "l1": l.metrics.l1, "mse": l.metrics.mse})).collect();
                    (f.filter.clone(), v)
                })
                .collect();
            serde_json::json!({"name": m.name, "filters": filters})
        })
        .collect();
    let mean: serde_json::Map<String, serde_json::Value> = mean.iter().map(|(k, v)| (k.clone(), metrics_json(&Metrics::mean(v)))).collect();
    serde_json::json!({"protocol": PROTOCOL, "brdf": args.brdf.model().name(), "materials": mats, "mean": mean})
}

fn print_table(m: &MaterialReport) {
    let levels = m.filters.first().map_or(0, |f| f.levels.len());
    println!("{} (errors x 1e-3; FLIP / L1 / MSE)", m.name);
    print!("{:<14} {:>24}", "filter", "mean");
    for k in 1..=levels {
        print!(" {:>24}", format!("level {k}"));
    }
    println!();
    let cell = |x: &Metrics| format!("{:.2} / {:.2} / {:.3}", 1e3 * x.flip, 1e3 * x.l1, 1e3 * x.mse);
    for f in &m.filters {
        print!("{:<14} {:>24}", f.filter, cell(&f.mean));
        for l in &f.levels {
            print!(" {:>24}", cell(&l.metrics));
        }
        println!();
    }
}

pub fn write_png(path: &std::path::Path, img: &image::RgbImage) -> Result<()> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png).map_err(|e| Error::Output { path: path.into(), reason: e.to_string() })?;
    matmip::material::write_atomically(path, bytes.get_ref())
}

/// `<material>_level<k>.png` side by side with FLIP maps, and `<material>_<metric>.png` plots.
fn write_figures(dir: &std::path::Path, m: &MaterialReport, names: &[String], pyramids: &[Vec<matmip::Material>], images: &ConfigImages, config: usize) -> Result<()> {
    matmip::material::check_output_dir(dir)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::Output { path: dir.into(), reason: e.to_string() })?;
    let (truth, renders) = images;
    for k in 0..truth.len() {
        let level = &pyramids[0][k + 1];
        let (w, h) = (level.width, level.height);
        let gt = to_rgb8(&truth[k]);
        let mut panels = vec![("ground truth".to_string(), gt.clone())];
        let mut heat = vec![];
        for (f, name) in names.iter().enumerate() {
            let px = to_rgb8(&renders[f][k]);
            heat.push(flip_heat_map(&gt, &px, w, h));
            panels.push((name.clone(), px));
        }
        let title = format!("{} level {} ({w}x{h}), configuration {config}", m.name, k + 1);
        write_png(&dir.join(format!("{}_level{}.png", m.name, k + 1)), &figures::side_by_side(&title, w, h, &panels, &heat))?;
    }
    let plots: [(&str, fn(&Metrics) -> f64); 3] = [("flip", |x| x.flip), ("l1", |x| x.l1), ("mse", |x| x.mse)];
    for (metric, get) in plots {
        let img = figures::error_plot(&format!("{}: {metric} per level", m.name), &m.filters, get, metric);
        write_png(&dir.join(format!("{}_{metric}.png", m.name)), &img)?;
    }
    Ok(())
}

pub fn run(args: &EvalArgs) -> Result<()> {
    let started = Instant::now();
    let ctx = Context::new(&ContextOptions::default())?;
    let configs = evaluation_configs();
    let names = args.filters.clone();
    let methods = methods(&names, args.model.as_deref(), args.brdf.model())?;
    let mut reports = vec![];
    for dir in &args.materials {
        let (material, report) = load_folder(dir, &LoadOptions::default())?;
        let pyramids = pyramids(&ctx, &methods, &material)?;
        if pyramids.first().is_none_or(|p| p.len() < 2) {
            return Err(Error::InvalidArgument(format!("{}: a 1x1 material has no mip levels to evaluate", dir.display())));
        }
        let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(configs.len() as u64) };
        bar.set_style(ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} configurations {elapsed}").unwrap_or_else(|_| ProgressStyle::default_bar()));
        bar.set_message(report.name.clone());
        let backend = if args.cpu { Backend::Cpu } else { Backend::Gpu(&ctx) };
        if args.image_config >= configs.len() {
            return Err(Error::InvalidArgument(format!("--image-config {} is outside 0..={}", args.image_config, configs.len() - 1)));
        }
        let keep = args.images.as_ref().map(|_| args.image_config);
        let result = evaluate(backend, args.brdf.model(), &material, &names, &pyramids, &configs, keep, &mut |done, _| bar.set_position(done as u64))?;
        bar.finish_and_clear();
        let m = MaterialReport { name: report.name, filters: result.reports };
        if let (Some(dir), Some(images)) = (&args.images, &result.kept) {
            write_figures(dir, &m, &names, &pyramids, images, args.image_config)?;
        }
        print_table(&m);
        reports.push(m);
    }
    let device = if args.cpu { "CPU reference".to_string() } else { ctx.device_info().name.clone() };
    println!("{} material(s), {} configurations, {} BRDF, on {device}, {:.1} s", reports.len(), configs.len(), args.brdf.model().name(), started.elapsed().as_secs_f64());
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report_json(args, &reports)).unwrap_or_default();
        matmip::material::write_atomically(path, text.as_bytes())?;
    }
    Ok(())
}
