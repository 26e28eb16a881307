//! `matmip compare-frames`: frames another renderer made of a material on
//! a `matmip gltf` plane (three.js in a browser: `scripts/browser-flip`),
//! each compared by FLIP with matmip's own supersampled ground truth of the
//! same view, rendered from the material's level 0.

use std::path::PathBuf;

use clap::Args;
use matmip::eval::metrics::{flip_heat_map, flip_map, to_rgb8};
use matmip::eval::perspective::{render_truth_cpu, PlaneView};
use matmip::material::{load_folder, LoadOptions, OutputSet};
use matmip::{Error, Result};

use crate::eval::BrdfArg;

#[derive(Args)]
pub struct CompareFramesArgs {
    /// The material folder on the plane.
    material: PathBuf,
    /// The view, as JSON (the fields of matmip's PlaneView: position, target, fov, size, light_direction, light_intensity).
    #[arg(long)]
    view: PathBuf,
    /// Texture repeats across the plane, as given to `matmip gltf`.
    #[arg(long, default_value_t = 4.0)]
    repeats: f32,
    /// BRDF of the ground truth.
    #[arg(long, value_enum, default_value = "ggx")]
    brdf: BrdfArg,
    /// Ground truth rays per pixel side (n x n stratified samples).
    #[arg(long, default_value_t = 8)]
    spp_side: u32,
    /// Folder for truth.png and a FLIP heat map per frame.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
    /// The frames: 8-bit sRGB PNGs of the view's size.
    #[arg(required = true)]
    frames: Vec<PathBuf>,
}

pub fn run(args: &CompareFramesArgs) -> Result<()> {
    let text = std::fs::read(&args.view).map_err(|e| Error::decode(&args.view, e))?;
    let view: PlaneView =
        serde_json::from_slice(&text).map_err(|e| Error::decode(&args.view, e))?;
    let frames: Vec<Vec<u8>> = args
        .frames
        .iter()
        .map(|path| {
            let image = image::open(path)
                .map_err(|e| Error::decode(path, e))?
                .into_rgb8();
            if (image.width(), image.height()) != (view.size, view.size) {
                return Err(Error::InvalidData {
                    path: path.clone(),
                    reason: format!(
                        "a {}x{} frame of a {}x{} view",
                        image.width(),
                        image.height(),
                        view.size,
                        view.size
                    ),
                });
            }
            Ok(image.into_raw())
        })
        .collect::<Result<_>>()?;
    let (material, _) = load_folder(&args.material, &LoadOptions::default())?;
    let camera = view.camera(args.repeats * material.width as f32);
    let truth = render_truth_cpu(
        args.brdf.model(),
        &camera,
        &material,
        &view.light(),
        args.spp_side,
    );
    let truth8 = to_rgb8(&truth);
    let size = view.size;
    let flips: Vec<f64> = frames
        .iter()
        .map(|frame| {
            let map = flip_map(&truth8, frame, size, size);
            map.iter().map(|&v| v as f64).sum::<f64>() / map.len().max(1) as f64
        })
        .collect();
    if let Some(dir) = &args.out {
        let mut out = OutputSet::begin(dir)?;
        let png = |pixels: Vec<u8>| -> Result<Vec<u8>> {
            let image = image::RgbImage::from_raw(size, size, pixels)
                .ok_or_else(|| Error::Internal("an image of the wrong size".into()))?;
            let mut bytes = std::io::Cursor::new(vec![]);
            image
                .write_to(&mut bytes, image::ImageFormat::Png)
                .map_err(|e| Error::Internal(e.to_string()))?;
            Ok(bytes.into_inner())
        };
        out.stage_bytes("truth.png", &png(truth8.clone())?)?;
        for (path, frame) in args.frames.iter().zip(&frames) {
            let stem = path
                .file_stem()
                .map_or("frame".into(), |s| s.to_string_lossy());
            let heat = flip_heat_map(&truth8, frame, size, size);
            out.stage_bytes(&format!("{stem}-flip.png"), &png(heat)?)?;
        }
        out.commit()?;
    }
    if args.json {
        let rows: Vec<_> = args
            .frames
            .iter()
            .zip(&flips)
            .map(|(path, flip)| serde_json::json!({"frame": path.to_string_lossy(), "flip": flip}))
            .collect();
        let summary = serde_json::json!({"material": args.material.to_string_lossy(), "view": args.view.to_string_lossy(), "spp_side": args.spp_side, "frames": rows});
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).unwrap_or_default()
        );
    } else {
        println!("| frame | FLIP against matmip's ground truth |");
        println!("|---|---|");
        for (path, flip) in args.frames.iter().zip(&flips) {
            println!("| {} | {flip:.4} |", path.display());
        }
    }
    Ok(())
}
