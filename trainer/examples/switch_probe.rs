//! Two models' pyramids composed texel by texel, scored with the protocol.
//!
//! A texel of level k takes the rough model's normal and roughness where
//! the normals of its level-0 footprint spread by more than a threshold
//! (spread = 1 - |mean normal|), the flat model's elsewhere. Writes, per
//! material, the level-1 spread of the whole material and every method's
//! FLIP and MSE (the analytic filters, each model alone and each
//! threshold's composition) as JSON; `scripts/switch-table.py` reads it.
//!
//!     cargo run --release -p matmip-trainer --example switch_probe -- \
//!         --brdf ggx --flat FLAT.safetensors --rough ROUGH.safetensors \
//!         --group scan-like --out OUT.json --spread 0.005,0.01,0.02,0.04

use std::path::{Path, PathBuf};

use clap::Parser;
use matmip::brdf::BrdfModel;
use matmip::material::{load_folder, LoadOptions};
use matmip::mipnet::{pyramid_batched, Model};
use matmip::Material;
use matmip_trainer::dataset::read_index;
use matmip_trainer::procedural::scan_like_validation;
use matmip_trainer::tiles::protocol_crop;
use matmip_trainer::train::{compare_on_protocol, ProtocolMethod};
use rayon::prelude::*;

#[derive(Parser)]
struct Args {
    #[arg(long)]
    brdf: String,
    /// The model written where the footprint's normals spread little.
    #[arg(long)]
    flat: PathBuf,
    /// The model written where they spread by more than the threshold.
    #[arg(long)]
    rough: PathBuf,
    /// scan-like (the protocol's scan-like materials) or a dataset folder
    /// with an index.json.
    #[arg(long)]
    group: String,
    /// With a dataset folder: the split to take (validation or train).
    #[arg(long, default_value = "validation")]
    split: String,
    /// Side of the scan-like materials.
    #[arg(long, default_value_t = 256)]
    size: u32,
    /// The largest side a dataset's materials are cut to, as the protocol
    /// (`matmip-train --protocol-size`) cuts them.
    #[arg(long, default_value_t = 512)]
    crop: u32,
    #[arg(long)]
    out: PathBuf,
    #[arg(long, value_delimiter = ',')]
    spread: Vec<f32>,
}

/// Per level 1.., each texel's 1 - |mean of its level-0 footprint's normals|.
fn footprint_spread(level0: &Material, levels: usize) -> Vec<Vec<f32>> {
    let (mut w, mut h) = (level0.width as usize, level0.height as usize);
    let mut mean: Vec<glam::Vec3> = level0.normal.iter().map(|&n| n.into()).collect();
    let mut out = vec![];
    for _ in 0..levels {
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let at = |x: usize, y: usize| mean[y.min(h - 1) * w + x.min(w - 1)];
        let next: Vec<glam::Vec3> = (0..nw * nh)
            .map(|i| {
                let (x, y) = (2 * (i % nw), 2 * (i / nw));
                (at(x, y) + at(x + 1, y) + at(x, y + 1) + at(x + 1, y + 1)) / 4.0
            })
            .collect();
        out.push(next.iter().map(|v| 1.0 - v.length()).collect());
        (mean, w, h) = (next, nw, nh);
    }
    out
}

/// `flat`'s levels with `rough`'s normal and roughness wherever the spread
/// exceeds `threshold`.
fn compose(
    flat: &[Material],
    rough: &[Material],
    spread: &[Vec<f32>],
    threshold: f32,
) -> Vec<Material> {
    let mut out = flat.to_vec();
    for (k, level) in out.iter_mut().enumerate().skip(1) {
        for (i, &s) in spread[k - 1].iter().enumerate() {
            if s > threshold {
                level.normal[i] = rough[k].normal[i];
                level.roughness[i] = rough[k].roughness[i];
            }
        }
    }
    out
}

fn materials(args: &Args) -> Result<Vec<Material>, String> {
    if args.group == "scan-like" {
        return Ok(scan_like_validation(args.size));
    }
    read_index(Path::new(&args.group))?
        .materials
        .iter()
        .filter(|e| e.split == args.split)
        .map(|e| {
            let (m, _) = load_folder(&e.folder, &LoadOptions::default())
                .map_err(|err| format!("{}: {err}", e.folder.display()))?;
            Ok(protocol_crop(&m, args.crop))
        })
        .collect()
}

/// One material's row: its level-1 spread and every method's scores.
fn score(
    brdf: BrdfModel,
    flat: &Model,
    rough: &Model,
    thresholds: &[f32],
    m: &Material,
) -> serde_json::Value {
    let f = pyramid_batched(flat, m.clone(), &mut |_, _| {});
    let r = pyramid_batched(rough, m.clone(), &mut |_, _| {});
    let spread = footprint_spread(m, f.len() - 1);
    let level1 = spread[0].iter().sum::<f32>() / spread[0].len().max(1) as f32;
    let composed: Vec<(String, Vec<Material>)> = thresholds
        .iter()
        .map(|&t| (format!("switch {t}"), compose(&f, &r, &spread, t)))
        .collect();
    let mut pyramids = vec![("flat".to_string(), f), ("rough".to_string(), r)];
    pyramids.extend(composed);
    let builders: Vec<_> = pyramids
        .iter()
        .map(|(_, p)| move |_: &Material| p.clone())
        .collect();
    let methods: Vec<ProtocolMethod> = pyramids
        .iter()
        .zip(&builders)
        .map(|((name, _), b)| (name.as_str(), b as &dyn Fn(&Material) -> Vec<Material>))
        .collect();
    let v = compare_on_protocol(brdf, std::slice::from_ref(m), &methods);
    let scores: serde_json::Map<String, serde_json::Value> = v
        .methods
        .iter()
        .map(|mv| {
            let levels: Vec<f64> = mv.levels.iter().map(|l| l.flip).collect();
            let row =
                serde_json::json!({"flip": mv.mean.flip, "mse": mv.mean.mse, "levels": levels});
            (mv.method.clone(), row)
        })
        .collect();
    serde_json::json!({"spread1": level1, "methods": scores})
}

fn run(args: &Args) -> Result<(), String> {
    let brdf = BrdfModel::from_name(&args.brdf).ok_or(format!("unknown BRDF {:?}", args.brdf))?;
    let load = |p: &Path| Model::load(p).map_err(|e| format!("{}: {e}", p.display()));
    let (flat, rough) = (load(&args.flat)?, load(&args.rough)?);
    let materials = materials(args)?;
    let rows: Vec<serde_json::Value> = materials
        .par_iter()
        .map(|m| score(brdf, &flat, &rough, &args.spread, m))
        .collect();
    let text = serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?;
    std::fs::write(&args.out, text).map_err(|e| format!("{}: {e}", args.out.display()))
}

fn main() -> std::process::ExitCode {
    match run(&Args::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("switch_probe: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
