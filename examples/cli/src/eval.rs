//! `matmip eval`: measure mip filters against the supersampled ground truth
//! of the orthographic protocol, per level, with FLIP, L1 and MSE.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use matmip::brdf::BrdfModel;
use matmip::eval::metrics::{flip_heat_map, to_rgb8};
use matmip::eval::protocol::evaluation_configs;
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
    /// Comma-separated filters to compare: mipnet, box, toksvig, toksvig-godot, toksvig-ea, lean, sggx-linear, sggx-weighted, albedo-weighted.
    #[arg(long, default_value = crate::methods::COMPARED_BY_DEFAULT, value_delimiter = ',', value_parser = parse_method_name)]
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

impl MaterialReport {
    /// The filter with the lowest mean FLIP.
    fn best(&self) -> Option<&FilterReport> {
        self.filters
            .iter()
            .min_by(|a, b| a.mean.flip.total_cmp(&b.mean.flip))
    }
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
            serde_json::json!({"name": m.name, "best": m.best().map(|b| b.filter.clone()), "filters": filters})
        })
        .collect();
    let mean: serde_json::Map<String, serde_json::Value> = mean
        .iter()
        .map(|(k, v)| (k.clone(), metrics_json(&Metrics::mean(v))))
        .collect();
    let wins: serde_json::Map<String, serde_json::Value> = summary(materials)
        .into_iter()
        .map(|s| (s.filter, s.lowest_flip.into()))
        .collect();
    serde_json::json!({"protocol": PROTOCOL, "brdf": args.brdf.model().name(), "materials": mats, "mean": mean, "lowest_flip_count": wins})
}

fn print_table(m: &MaterialReport) {
    let levels = m.filters.first().map_or(0, |f| f.levels.len());
    println!("{} (errors x 1e-3; FLIP / L1 / MSE)", m.name);
    print!("{:<15} {:>24}", "filter", "mean");
    for k in 1..=levels {
        print!(" {:>24}", format!("level {k}"));
    }
    println!();
    for f in &m.filters {
        print!("{:<15} {:>24}", f.filter, cell(&f.mean));
        for l in &f.levels {
            print!(" {:>24}", cell(&l.metrics));
        }
        println!();
    }
    if let Some(best) = m.best() {
        println!(
            "lowest FLIP on {}: {} ({:.2} x 1e-3)",
            m.name,
            best.filter,
            1e3 * best.mean.flip
        );
    }
}

/// `cell` of a report's metrics, in units of 1e-3.
fn cell(x: &Metrics) -> String {
    format!(
        "{:.2} / {:.2} / {:.3}",
        1e3 * x.flip,
        1e3 * x.l1,
        1e3 * x.mse
    )
}

/// One filter over all materials: the per-material means of levels 1.. and
/// of each level, and on how many materials it has the lowest FLIP.
struct FilterSummary {
    filter: String,
    mean: Metrics,
    levels: Vec<Metrics>,
    lowest_flip: usize,
}

fn summary(materials: &[MaterialReport]) -> Vec<FilterSummary> {
    let Some(first) = materials.first() else {
        return vec![];
    };
    first
        .filters
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let reports: Vec<&FilterReport> =
                materials.iter().filter_map(|m| m.filters.get(i)).collect();
            let levels = (0..f.levels.len())
                .map(|k| {
                    Metrics::mean(
                        &reports
                            .iter()
                            .filter_map(|r| r.levels.get(k).map(|l| l.metrics))
                            .collect::<Vec<_>>(),
                    )
                })
                .collect();
            let lowest_flip = materials
                .iter()
                .filter(|m| m.best().is_some_and(|b| b.filter == f.filter))
                .count();
            FilterSummary {
                filter: f.filter.clone(),
                mean: Metrics::mean(&reports.iter().map(|r| r.mean).collect::<Vec<_>>()),
                levels,
                lowest_flip,
            }
        })
        .collect()
}

/// The table over all materials, with each filter's change against box.
fn print_summary(materials: &[MaterialReport]) {
    let rows = summary(materials);
    let boxed = rows.iter().find(|r| r.filter == "box").map(|r| r.mean);
    println!(
        "all {} materials: mean of the per-material means (errors x 1e-3; FLIP / L1 / MSE)",
        materials.len()
    );
    print!(
        "{:<15} {:>24} {:>26} {:>8}",
        "filter", "mean", "vs box (FLIP / L1 / MSE)", "lowest"
    );
    for k in 1..=rows.first().map_or(0, |r| r.levels.len()) {
        print!(" {:>24}", format!("level {k}"));
    }
    println!();
    for r in &rows {
        let pct = |a: f64, b: f64| 100.0 * (a / b - 1.0);
        let change = boxed.map_or(String::new(), |b| {
            format!(
                "{:+.1} / {:+.1} / {:+.1} %",
                pct(r.mean.flip, b.flip),
                pct(r.mean.l1, b.l1),
                pct(r.mean.mse, b.mse)
            )
        });
        print!(
            "{:<15} {:>24} {:>26} {:>8}",
            r.filter,
            cell(&r.mean),
            change,
            format!("{}/{}", r.lowest_flip, materials.len())
        );
        for l in &r.levels {
            print!(" {:>24}", cell(l));
        }
        println!();
    }
}

pub fn write_png(path: &std::path::Path, img: &image::RgbImage) -> Result<()> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| Error::Output {
            path: path.into(),
            reason: e.to_string(),
        })?;
    matmip::material::write_atomically(path, bytes.get_ref())
}

/// `<material>_level<k>.png` side by side with FLIP maps, and `<material>_<metric>.png` plots.
fn write_figures(
    dir: &std::path::Path,
    m: &MaterialReport,
    names: &[String],
    pyramids: &[Vec<matmip::Material>],
    images: &ConfigImages,
    config: usize,
) -> Result<()> {
    matmip::material::check_output_dir(dir)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::Output {
        path: dir.into(),
        reason: e.to_string(),
    })?;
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
        let title = format!(
            "{} level {} ({w}x{h}), configuration {config}",
            m.name,
            k + 1
        );
        write_png(
            &dir.join(format!("{}_level{}.png", m.name, k + 1)),
            &figures::side_by_side(&title, w, h, &panels, &heat),
        )?;
    }
    type Plot = (&'static str, fn(&Metrics) -> f64);
    let plots: [Plot; 3] = [("flip", |x| x.flip), ("l1", |x| x.l1), ("mse", |x| x.mse)];
    for (metric, get) in plots {
        let img = figures::error_plot(
            &format!("{}: {metric} per level", m.name),
            &m.filters,
            get,
            metric,
        );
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
            return Err(Error::InvalidArgument(format!(
                "{}: a 1x1 material has no mip levels to evaluate",
                dir.display()
            )));
        }
        let bar = if args.quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(configs.len() as u64)
        };
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} configurations {elapsed}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_message(report.name.clone());
        let backend = if args.cpu {
            Backend::Cpu
        } else {
            Backend::Gpu(&ctx)
        };
        if args.image_config >= configs.len() {
            return Err(Error::InvalidArgument(format!(
                "--image-config {} is outside 0..={}",
                args.image_config,
                configs.len() - 1
            )));
        }
        let keep = args.images.as_ref().map(|_| args.image_config);
        let result = evaluate(
            backend,
            args.brdf.model(),
            &material,
            &names,
            &pyramids,
            &configs,
            keep,
            &mut |done, _| bar.set_position(done as u64),
        )?;
        bar.finish_and_clear();
        let m = MaterialReport {
            name: report.name,
            filters: result.reports,
        };
        if let (Some(dir), Some(images)) = (&args.images, &result.kept) {
            write_figures(dir, &m, &names, &pyramids, images, args.image_config)?;
        }
        print_table(&m);
        reports.push(m);
    }
    if reports.len() > 1 {
        print_summary(&reports);
    }
    let device = if args.cpu {
        "CPU reference".to_string()
    } else {
        ctx.device_info().name.clone()
    };
    println!(
        "{} material(s), {} configurations, {} BRDF, on {device}, {:.1} s",
        reports.len(),
        configs.len(),
        args.brdf.model().name(),
        started.elapsed().as_secs_f64()
    );
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report_json(args, &reports)).unwrap_or_default();
        matmip::material::write_atomically(path, text.as_bytes())?;
    }
    Ok(())
}
