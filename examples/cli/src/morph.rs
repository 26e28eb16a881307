//! `matmip warpgrid`, `matmip morph` and `matmip amplify`: MatMorpher's
//! transport grid, morphs of two materials with a contact sheet, and the
//! halfway morph of every pair of a folder of materials.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use glam::Vec3;
use image::{Rgb, RgbImage};
use matmip::brdf::{BrdfModel, PointLight};
use matmip::eval::figures::side_by_side;
use matmip::eval::metrics::to_rgb8;
use matmip::eval::plane::{composed_footprints, Plane};
use matmip::eval::protocol::Config;
use matmip::eval::render_level_cpu;
use matmip::material::{
    check_output_dir, load_folder, write_material, LoadOptions, NormalConvention, OutputFormat,
    OutputSet, PngCompression, PngDepth, WriteOptions,
};
use matmip::mip::{pyramid_cpu, Filter};
use matmip::morph::{
    self, Alpha, Channel, ColorSpace, ContourOptions, Grey, Grid, Pair, TransportOptions,
};
use matmip::{Backend, ContextOptions, Error, Material, Result};

use crate::backend::BackendArg;
use crate::eval::write_png;

fn parse_channel(c: &str) -> std::result::Result<Channel, String> {
    Channel::from_name(c.trim()).ok_or_else(|| {
        format!(
            "unknown channel {c:?}; channels: {}",
            Channel::ALL.map(|c| c.name()).join(", ")
        )
    })
}

/// A morph ratio: a number in [0, 1] (NaN and infinities are refused).
fn parse_ratio(s: &str) -> std::result::Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(t) if (0.0..=1.0).contains(&t) => Ok(t),
        Ok(t) => Err(format!("ratio {t} is outside [0, 1]")),
        Err(e) => Err(format!("{s:?} is not a number: {e}")),
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum SpaceArg {
    Rgb,
    Ycbcr,
}

/// Contour and transport options shared by the three commands.
#[derive(Args, Clone)]
pub struct GridArgs {
    /// Channels the contours come from: color, height, metallic, normal, roughness (comma-separated).
    #[arg(long, default_value = "height", value_delimiter = ',', value_parser = parse_channel)]
    channels: Vec<Channel>,
    /// Grid side N.
    #[arg(long, default_value_t = 128)]
    n: usize,
    /// Transport iterations T.
    #[arg(long, default_value_t = 10)]
    iterations: usize,
    /// Most contour points kept per material.
    #[arg(long, default_value_t = 20_000)]
    max_points: usize,
    /// Weight of the grid's squared Laplacian against the matching term.
    #[arg(long, default_value_t = TransportOptions::default().lambda)]
    lambda: f64,
}

impl GridArgs {
    fn contour(&self) -> ContourOptions {
        ContourOptions {
            channels: self.channels.clone(),
            cap: self.max_points,
            ..Default::default()
        }
    }

    fn transport(&self) -> TransportOptions {
        TransportOptions {
            n: self.n,
            iterations: self.iterations,
            lambda: self.lambda,
            ..Default::default()
        }
    }
}

#[derive(Args)]
pub struct WarpgridArgs {
    /// First material folder (A).
    a: PathBuf,
    /// Second material folder (B).
    b: PathBuf,
    /// Grid file to write.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    grid: GridArgs,
    /// Write each material's contour points over its source image into this folder.
    #[arg(long)]
    debug_images: Option<PathBuf>,
}

#[derive(Args)]
pub struct MorphArgs {
    /// First material folder (alpha = 0).
    a: PathBuf,
    /// Second material folder (alpha = 1).
    b: PathBuf,
    /// Output folder: one material folder per ratio, contact-sheet.png, morph.json.
    #[arg(long)]
    out: PathBuf,
    /// Uniform ratio.
    #[arg(long, default_value_t = 0.5, value_parser = parse_ratio)]
    alpha: f32,
    /// Per-texel ratio: a greyscale image over A (black = A, white = B); overrides --alpha and --steps.
    #[arg(long)]
    alpha_map: Option<PathBuf>,
    /// Ratios to write (comma-separated), e.g. 0,0.25,0.5,0.75,1 (default: --alpha).
    #[arg(long, value_delimiter = ',', value_parser = parse_ratio)]
    steps: Vec<f32>,
    /// Transport grid file (from `matmip warpgrid`, or the reference viewer's text format); computed if absent.
    #[arg(long)]
    grid: Option<PathBuf>,
    #[command(flatten)]
    grid_options: GridArgs,
    /// Color space of the histogram blend.
    #[arg(long, value_enum, default_value = "rgb", alias = "colour-space")]
    color_space: SpaceArg,
    /// Where the pass runs.
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendArg,
}

#[derive(Args)]
pub struct AmplifyArgs {
    /// Folder whose subfolders are materials.
    materials: PathBuf,
    /// Output folder: one material folder per pair, `<a>+<b>`.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    grid: GridArgs,
    /// Where the pass runs.
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendArg,
}

fn load(dir: &Path) -> Result<Material> {
    Ok(load_folder(dir, &LoadOptions::default())?.0)
}

fn name(dir: &Path) -> String {
    dir.display().to_string()
}

fn write_options() -> WriteOptions {
    WriteOptions {
        format: OutputFormat::Png,
        png_depth: PngDepth::Auto,
        png_compression: PngCompression::Fast,
        normal_convention: NormalConvention::Gl,
        pack_orm: false,
    }
}

fn warp(
    a: &Material,
    b: &Material,
    names: (&str, &str),
    args: &GridArgs,
) -> Result<morph::WarpGrid> {
    let clock = Instant::now();
    let w = morph::warp_grid(a, b, names, &args.contour(), &args.transport())?;
    let kept = if w.grid.reversed {
        &w.backward
    } else {
        &w.forward
    };
    eprintln!(
        "warp grid {n}x{n}: {} + {} contour points, distortion A->B {:.5} B->A {:.5} (kept {}), mean contour distance {:.5} -> {:.5}, {:.2} s",
        w.points.0,
        w.points.1,
        w.forward.distortion,
        w.backward.distortion,
        if w.grid.reversed { "B->A" } else { "A->B" },
        kept.matching_before,
        kept.matching_after,
        clock.elapsed().as_secs_f64(),
        n = w.grid.n
    );
    Ok(w)
}

/// The contour points of `m` drawn in red over its first channel's greyscale.
fn debug_image(m: &Material, options: &ContourOptions) -> RgbImage {
    let channel = options.channels[0];
    let grey = Grey {
        width: m.width as usize,
        height: m.height as usize,
        values: channel.greyscale(m),
    }
    .resampled(options.max_side);
    let mut img = RgbImage::from_fn(grey.width as u32, grey.height as u32, |x, y| {
        let v = (grey.values[y as usize * grey.width + x as usize].clamp(0.0, 1.0) * 255.0) as u8;
        Rgb([v, v, v])
    });
    for p in morph::contours::contour_points(m, options) {
        let (x, y) = (
            (p.x * grey.width as f32) as u32,
            (p.y * grey.height as f32) as u32,
        );
        img.put_pixel(
            x.min(img.width() - 1),
            y.min(img.height() - 1),
            Rgb([255, 32, 32]),
        );
    }
    img
}

pub fn run_warpgrid(args: &WarpgridArgs) -> Result<()> {
    let (a, b) = (load(&args.a)?, load(&args.b)?);
    if let Some(dir) = &args.debug_images {
        check_output_dir(dir)?;
        std::fs::create_dir_all(dir).map_err(|e| Error::Output {
            path: dir.clone(),
            reason: e.to_string(),
        })?;
        write_png(
            &dir.join("contours-a.png"),
            &debug_image(&a, &args.grid.contour()),
        )?;
        write_png(
            &dir.join("contours-b.png"),
            &debug_image(&b, &args.grid.contour()),
        )?;
    }
    let w = warp(&a, &b, (&name(&args.a), &name(&args.b)), &args.grid)?;
    w.grid.save(&args.out)?;
    println!("{}", args.out.display());
    Ok(())
}

/// `m` rendered under one point light, at most 192 texels tall.
fn rendering(m: &Material) -> (u32, u32, Vec<u8>) {
    let levels = pyramid_cpu(Filter::Box, m);
    let level = levels
        .iter()
        .find(|l| l.height <= 192)
        .unwrap_or(&levels[levels.len() - 1]);
    let plane = Plane::of(level);
    let (xs, ys) = (
        plane.xs(&composed_footprints(level.width, 0)),
        plane.ys(&composed_footprints(level.height, 0)),
    );
    let config = Config {
        light: PointLight {
            position: Vec3::new(0.9, 0.7, 1.0),
            intensity: 4.0,
        },
        view: Vec3::Z,
    };
    (
        level.width,
        level.height,
        to_rgb8(&render_level_cpu(BrdfModel::Ggx, level, &xs, &ys, &config)),
    )
}

/// Rows of renderings (linear blend, morph) over the ratios, stacked.
fn contact_sheet(rows: &[(&str, Vec<(String, Material)>)]) -> RgbImage {
    let images: Vec<RgbImage> = rows
        .iter()
        .map(|(title, cells)| {
            let rendered: Vec<(String, u32, u32, Vec<u8>)> = cells
                .iter()
                .map(|(label, m)| {
                    let (w, h, px) = rendering(m);
                    (label.clone(), w, h, px)
                })
                .collect();
            let (w, h) = (rendered[0].1, rendered[0].2);
            side_by_side(
                title,
                w,
                h,
                &rendered
                    .into_iter()
                    .map(|(l, _, _, px)| (l, px))
                    .collect::<Vec<_>>(),
                &[],
            )
        })
        .collect();
    let width = images.iter().map(|i| i.width()).max().unwrap_or(1);
    let mut sheet = RgbImage::from_pixel(
        width,
        images.iter().map(|i| i.height()).sum(),
        Rgb([255, 255, 255]),
    );
    let mut y = 0;
    for img in &images {
        image::imageops::replace(&mut sheet, img, 0, y as i64);
        y += img.height();
    }
    sheet
}

/// Mean over R, G, B of the albedo's standard deviation.
fn albedo_contrast(m: &Material) -> f64 {
    (0..3)
        .map(|c| {
            let n = m.base_color.len() as f64;
            let mean = m.base_color.iter().map(|v| v[c] as f64).sum::<f64>() / n;
            (m.base_color
                .iter()
                .map(|v| (v[c] as f64 - mean).powi(2))
                .sum::<f64>()
                / n)
                .sqrt()
        })
        .sum::<f64>()
        / 3.0
}

/// A greyscale ratio map (PNG, JPEG or EXR; the first channel).
fn load_alpha_map(path: &Path) -> Result<Alpha> {
    let map = matmip::material::read_map(path)?;
    let (width, height) = (map.header.width as usize, map.header.height as usize);
    Ok(Alpha::Map(Grey {
        width,
        height,
        values: (0..width * height).map(|i| map.sample(i, 0)).collect(),
    }))
}

pub fn run_morph(args: &MorphArgs) -> Result<()> {
    let alpha_map = args.alpha_map.as_deref().map(load_alpha_map).transpose()?;
    let mut out = OutputSet::begin(&args.out)?;
    let (a, b) = (load(&args.a)?, load(&args.b)?);
    let clock = Instant::now();
    let grid = match &args.grid {
        Some(path) => Grid::load(path)?,
        None => warp(&a, &b, (&name(&args.a), &name(&args.b)), &args.grid_options)?.grid,
    };
    let space = match args.color_space {
        SpaceArg::Rgb => ColorSpace::Rgb,
        SpaceArg::Ycbcr => ColorSpace::YCbCr,
    };
    let pair = Pair::with_grid(a.clone(), b.clone(), grid, space);
    eprintln!(
        "prepared (height factors {:.4} and {:.4}) in {:.2} s",
        pair.a.height_factor,
        pair.b.height_factor,
        clock.elapsed().as_secs_f64()
    );
    let runner = Backend::open(args.backend.kind(), &ContextOptions::default())?;
    let ratios: Vec<(String, Alpha, f32)> = match alpha_map {
        Some(map) => vec![("alpha-map".into(), map, 0.5)],
        None => {
            let steps = if args.steps.is_empty() {
                vec![args.alpha]
            } else {
                args.steps.clone()
            };
            steps
                .into_iter()
                .map(|t| (format!("alpha-{t:.2}"), Alpha::Uniform(t), t))
                .collect()
        }
    };
    let (mut linear_row, mut morph_row, mut report) = (vec![], vec![], vec![]);
    let inputs = 0.5 * (albedo_contrast(&a) + albedo_contrast(&b));
    for (label, alpha, t) in &ratios {
        let clock = Instant::now();
        let m = runner.morph(&pair, alpha)?;
        let seconds = clock.elapsed().as_secs_f64();
        let files = write_material(&m, &mut out, &format!("{label}/morph"), &write_options())?;
        let linear = runner.linear_blend(&a, &b, *t)?;
        let (cm, cl) = (
            albedo_contrast(&m) / inputs,
            albedo_contrast(&linear) / inputs,
        );
        eprintln!("{label}: {} files, albedo contrast {:.0} % of the inputs' mean (linear blend {:.0} %), {seconds:.2} s", files.len(), 100.0 * cm, 100.0 * cl);
        report.push(serde_json::json!({"step": label, "files": files, "albedo_contrast": cm, "linear_albedo_contrast": cl, "seconds": seconds}));
        linear_row.push((label.clone(), linear));
        morph_row.push((label.clone(), m));
    }
    let sheet = contact_sheet(&[("linear blend", linear_row), ("morph", morph_row)]);
    out.stage("contact-sheet.png", |tmp| write_png(tmp, &sheet))?;
    let json = serde_json::json!({
        "a": args.a.to_string_lossy(), "b": args.b.to_string_lossy(), "grid_reversed": pair.reversed, "grid_n": pair.grid.n, "grid_distortion": pair.grid.distortion(),
        "device": runner.description(),
        "albedo_contrast": "mean over R, G, B of the albedo's standard deviation, relative to the mean of the two inputs'",
        "steps": report,
    });
    out.stage_bytes(
        "morph.json",
        serde_json::to_string_pretty(&json)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    out.commit()?;
    println!("{}", args.out.display());
    Ok(())
}

pub fn run_amplify(args: &AmplifyArgs) -> Result<()> {
    check_output_dir(&args.out)?;
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(&args.materials)
        .map_err(|_| Error::NotFound {
            path: args.materials.clone(),
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    let materials: Vec<(String, Material)> = dirs
        .iter()
        .map(|d| {
            Ok((
                d.file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned(),
                load(d)?,
            ))
        })
        .collect::<Result<_>>()?;
    if materials.len() < 2 {
        return Err(Error::InvalidArgument(format!(
            "{}: amplify needs at least two material folders",
            args.materials.display()
        )));
    }
    let runner = Backend::open(args.backend.kind(), &ContextOptions::default())?;
    for i in 0..materials.len() {
        for j in i + 1..materials.len() {
            let ((na, a), (nb, b)) = (&materials[i], &materials[j]);
            let w = warp(a, b, (na, nb), &args.grid)?;
            let pair = Pair::with_grid(a.clone(), b.clone(), w.grid, ColorSpace::Rgb);
            let m = runner.morph(&pair, &Alpha::Uniform(0.5))?;
            let dir = args.out.join(format!("{na}+{nb}"));
            let mut out = OutputSet::begin(&dir)?;
            write_material(&m, &mut out, "morph", &write_options())?;
            out.commit()?;
            println!("{}", dir.display());
        }
    }
    Ok(())
}
