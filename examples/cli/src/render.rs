//! `matmip render`: the perspective example scene. A camera looks across a
//! large plane tiled with the material; each filter's pyramid is sampled
//! trilinearly and compared with a supersampled ground truth of level 0.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use glam::Vec3;
use matmip::eval::metrics::{compare, flip_heat_map, to_rgb8};
use matmip::eval::perspective::{Camera, DirectionalLight};
use matmip::eval::protocol::{evaluation_configs, LIGHT_RADIUS};
use matmip::eval::{figures, Metrics, PerspectiveRenderer};
use matmip::material::{check_output_dir, load_folder, write_atomically, LoadOptions};
use matmip::{Context, ContextOptions, Error, Result};

use crate::eval::{write_png, BrdfArg};
use crate::methods::{methods, parse_method_name, pyramids};
use crate::sample::parse_size;

#[derive(Args)]
pub struct RenderArgs {
    /// Material folder.
    material: PathBuf,
    /// Comma-separated filters to compare: mipnet, box, toksvig, toksvig-godot, toksvig-ea, lean, sggx-linear, sggx-weighted, albedo-weighted.
    #[arg(long, default_value = crate::methods::COMPARED_BY_DEFAULT, value_delimiter = ',', value_parser = parse_method_name)]
    filters: Vec<String>,
    /// MIPNet model (.safetensors with its .json beside it) instead of the built-in one.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Output folder for the images, FLIP maps and render.json.
    #[arg(long)]
    out: PathBuf,
    /// BRDF of the renderer.
    #[arg(long, value_enum, default_value = "ggx")]
    brdf: BrdfArg,
    /// Image size as WIDTHxHEIGHT.
    #[arg(long, default_value = "320x180")]
    size: String,
    /// Ground truth rays per pixel side (n x n stratified samples).
    #[arg(long, default_value_t = 16)]
    spp_side: u32,
}

/// The lights: the directions of the evaluation set's 9 distinct lights (8
/// Hammersley ones and the head-on one) seen from the plane centre, with the
/// irradiance they give there.
fn lights() -> Vec<DirectionalLight> {
    let mut out: Vec<DirectionalLight> = vec![];
    for c in evaluation_configs() {
        let l = DirectionalLight {
            direction: c.light.position.normalize(),
            irradiance: c.light.intensity / (LIGHT_RADIUS * LIGHT_RADIUS),
        };
        if !out.contains(&l) {
            out.push(l);
        }
    }
    out
}

fn rgb_image(w: u32, h: u32, pixels: &[u8]) -> image::RgbImage {
    image::RgbImage::from_raw(w, h, pixels.to_vec()).unwrap_or_else(|| image::RgbImage::new(w, h))
}

pub fn run(args: &RenderArgs) -> Result<()> {
    let started = Instant::now();
    check_output_dir(&args.out)?;
    if args.spp_side < 2 {
        return Err(Error::InvalidArgument(
            "--spp-side must be at least 2 (convergence is checked against half of it)".into(),
        ));
    }
    let size = parse_size(&args.size)?;
    let ctx = Context::new(&ContextOptions::default())?;
    let (material, report) = load_folder(&args.material, &LoadOptions::default())?;
    let methods = methods(&args.filters, args.model.as_deref(), args.brdf.model())?;
    let pyramids = pyramids(&ctx, &methods, &material)?;
    let camera = Camera::scene(size.0, size.1);
    let mut renderer = PerspectiveRenderer::new(&ctx, args.brdf.model(), camera, &pyramids)?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::Output {
        path: args.out.clone(),
        reason: e.to_string(),
    })?;
    let lights = lights();
    let mut per_filter = vec![vec![]; args.filters.len()];
    let mut convergence = vec![];
    for (li, light) in lights.iter().enumerate() {
        let title = format!("{}: perspective, light {li}", report.name);
        let (converged, metrics) = render_light(&mut renderer, args, li, light, &title, size)?;
        convergence.push(converged);
        for (all, m) in per_filter.iter_mut().zip(metrics) {
            all.push(m);
        }
    }
    println!(
        "{} on {}: {}x{}, {} lights, ground truth {} rays per pixel",
        report.name,
        ctx.device_info().name,
        size.0,
        size.1,
        lights.len(),
        args.spp_side * args.spp_side
    );
    let summary = Summary {
        material: &report.name,
        size,
        lights: &lights,
        convergence: Metrics::mean(&convergence),
        filters: per_filter.iter().map(|m| Metrics::mean(m)).collect(),
    };
    summary.print(args);
    summary.write_json(args)?;
    println!(
        "images in {} ({:.1} s)",
        args.out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Renders one light: writes the truth, each filter's image and FLIP map,
/// and the side-by-side figure `title`; returns the truth's convergence
/// (against half the rays) and each filter's metrics.
fn render_light(
    renderer: &mut PerspectiveRenderer,
    args: &RenderArgs,
    li: usize,
    light: &DirectionalLight,
    title: &str,
    (w, h): (u32, u32),
) -> Result<(Metrics, Vec<Metrics>)> {
    let truth = renderer.truth(light, args.spp_side)?;
    let half = renderer.truth(light, args.spp_side / 2)?;
    let gt8 = to_rgb8(&truth);
    write_png(
        &args.out.join(format!("light{li}_truth.png")),
        &rgb_image(w, h, &gt8),
    )?;
    let mut panels = vec![(
        format!("truth {}spp", args.spp_side * args.spp_side),
        gt8.clone(),
    )];
    let mut heat = vec![];
    let mut metrics = vec![];
    for (f, name) in args.filters.iter().enumerate() {
        let image = renderer.mips(f, light)?;
        metrics.push(compare(&truth, &image, w, h));
        let px = to_rgb8(&image);
        let flip = flip_heat_map(&gt8, &px, w, h);
        write_png(
            &args.out.join(format!("light{li}_{name}.png")),
            &rgb_image(w, h, &px),
        )?;
        write_png(
            &args.out.join(format!("light{li}_{name}_flip.png")),
            &rgb_image(w, h, &flip),
        )?;
        heat.push(flip);
        panels.push((name.clone(), px));
    }
    write_png(
        &args.out.join(format!("light{li}.png")),
        &figures::side_by_side(title, w, h, &panels, &heat),
    )?;
    Ok((compare(&truth, &half, w, h), metrics))
}

/// The means over all lights, as printed and written to render.json.
struct Summary<'a> {
    material: &'a str,
    size: (u32, u32),
    lights: &'a [DirectionalLight],
    convergence: Metrics,
    /// Per filter of `--filters`, in order.
    filters: Vec<Metrics>,
}

impl Summary<'_> {
    fn print(&self, args: &RenderArgs) {
        let conv = &self.convergence;
        println!(
            "ground truth convergence ({} vs {} rays): FLIP {:.4}, L1 {:.5}, MSE {:.2e}",
            args.spp_side.pow(2),
            (args.spp_side / 2).pow(2),
            conv.flip,
            conv.l1,
            conv.mse
        );
        println!(
            "{:<14} {:>10} {:>10} {:>10}   (x 1e-3)",
            "filter", "FLIP", "L1", "MSE"
        );
        for (name, m) in args.filters.iter().zip(&self.filters) {
            println!(
                "{:<14} {:>10.2} {:>10.2} {:>10.3}",
                name,
                1e3 * m.flip,
                1e3 * m.l1,
                1e3 * m.mse
            );
        }
    }

    fn write_json(&self, args: &RenderArgs) -> Result<()> {
        let metrics = |m: &Metrics| serde_json::json!({"flip": m.flip, "l1": m.l1, "mse": m.mse});
        let filters: serde_json::Map<String, serde_json::Value> = args
            .filters
            .iter()
            .zip(&self.filters)
            .map(|(name, m)| (name.clone(), metrics(m)))
            .collect();
        let out = serde_json::json!({
            "material": self.material, "brdf": args.brdf.model().name(),
            "width": self.size.0, "height": self.size.1,
            "truth_rays_per_pixel": args.spp_side.pow(2), "convergence": metrics(&self.convergence),
            "lights": self.lights.iter().map(|l| { let d: Vec3 = l.direction; [d.x, d.y, d.z] }).collect::<Vec<_>>(),
            "filters": filters,
        });
        write_atomically(
            &args.out.join("render.json"),
            serde_json::to_string_pretty(&out)
                .unwrap_or_default()
                .as_bytes(),
        )
    }
}
