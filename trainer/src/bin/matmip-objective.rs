//! `matmip-objective`: each term of the training objective (L1, the color
//! stand-in, FLIP, FLIP per level) for each analytic filter and the BRDF's
//! built-in MIPNet, on the 32x32 tiles of the scan-like validation materials
//! and of any material folders given: how the loss would rank the filters,
//! to set beside the evaluation's FLIP.
//!
//!     matmip-objective [--brdf ggx|beckmann|as] [--tile-side N] [MATERIAL_DIR...]

use std::process::ExitCode;

use matmip::brdf::BrdfModel;
use matmip::material::{load_folder, LoadOptions};
use matmip::mip::Filter;
use matmip_trainer::cascade::{cascade, Level};
use matmip_trainer::data::{batch, material_tiles, Batch, Rng, LEVELS};
use matmip_trainer::loss::{level_loss, levels_loss, Objective};
use matmip_trainer::model::MipNet;
use matmip_trainer::procedural::validation_groups;
use matmip_trainer::scalar;
use matmip_trainer::tiles::{checked_side, TILE};
use matmip_trainer::train::COMPARED as FILTERS;

/// Tiles of each material folder (its top-left 256^2, as the validation protocol's scale).
const SIDE: u32 = 256;
const PAIRS: usize = 16;

fn main() -> ExitCode {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut option = |flag: &str| -> Option<String> {
        let i = args.iter().position(|a| a == flag)?;
        let value = args.get(i + 1).cloned().unwrap_or_default();
        args.drain(i..(i + 2).min(args.len()));
        Some(value)
    };
    let brdf = option("--brdf").map_or(Some(BrdfModel::Ggx), |n| BrdfModel::from_name(&n));
    let side = option("--tile-side").map_or(Ok(TILE), |s| {
        s.parse()
            .map_err(|e| format!("--tile-side {s:?}: {e}"))
            .and_then(|side| checked_side("--tile-side", side))
    });
    let Some(brdf) = brdf else {
        eprintln!("matmip-objective: expected --brdf ggx|beckmann|as");
        return ExitCode::from(2);
    };
    let side = match side {
        Ok(side) => side,
        Err(e) => {
            eprintln!("matmip-objective: {e}");
            return ExitCode::from(2);
        }
    };
    let mut groups: Vec<(String, Vec<matmip::Material>)> = validation_groups(SIDE)
        .into_iter()
        .filter(|(name, _)| name.starts_with("scan-like"))
        .collect();
    for dir in &args {
        match load_folder(std::path::Path::new(dir), &LoadOptions::default()) {
            Ok((m, _)) => {
                let (w, h) = (m.width.min(SIDE) & !31, m.height.min(SIDE) & !31);
                groups.push((dir.clone(), vec![m.crop(0, 0, w, h)]));
            }
            Err(e) => {
                eprintln!("matmip-objective: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    let device = matmip_trainer::cpu_device();
    let (net, net_bases) = match MipNet::builtin(brdf, &device) {
        Ok((net, model)) => (net, model.bases),
        Err(e) => {
            eprintln!("matmip-objective: {e}");
            return ExitCode::from(13);
        }
    };
    let mut methods: Vec<(&str, Vec<Filter>)> = FILTERS
        .iter()
        .filter_map(|&f| Some((f, vec![Filter::from_name(f)?])))
        .collect();
    methods.push(("mipnet", net_bases));
    println!(
        "| group | filter | L1 | color | FLIP | FLIP at levels 1-5 |\n|---|---|---|---|---|---|"
    );
    for (name, materials) in &groups {
        let tiles: Vec<_> = materials
            .iter()
            .flat_map(|m| material_tiles(m, side))
            .collect();
        for (method, bases) in &methods {
            let mut sums = [0.0f32; 3 + LEVELS];
            let mut rng = Rng(0x5eed);
            let chunks = tiles.chunks(16).count().max(1);
            for chunk in tiles.chunks(16) {
                let b = batch(brdf, bases, chunk, PAIRS, &mut rng, &device);
                let levels = if *method == "mipnet" {
                    cascade(&net, &b.level0, &b.bases)
                } else {
                    b.bases.clone()
                };
                for (s, t) in sums.iter_mut().zip(terms(brdf, &levels, &b)) {
                    *s += t;
                }
            }
            let sums = sums.map(|s| s / chunks as f32);
            let per_level: Vec<String> = sums[3..].iter().map(|f| format!("{f:.4}")).collect();
            println!(
                "| {name} | {method} | {:.5} | {:.5} | {:.5} | {} |",
                sums[0],
                sums[1],
                sums[2],
                per_level.join(" / ")
            );
        }
    }
    ExitCode::SUCCESS
}

/// The objective with one term's weight at 1, the others at 0.
fn single_term(brdf: BrdfModel, l1: f32, perceptual: f32, flip: f32) -> Objective {
    Objective {
        brdf,
        l1,
        perceptual,
        flip,
        mse: 0.0,
        relative_to_box: 0.0,
        relative_terms: 0.0,
    }
}

/// L1, the color term and FLIP of `levels` (1..=5), means over levels, then
/// FLIP at each level.
fn terms(brdf: BrdfModel, levels: &[Level], b: &Batch) -> Vec<f32> {
    let flip = single_term(brdf, 0.0, 0.0, 1.0);
    let per_level: Vec<f32> = levels
        .iter()
        .zip(&b.levels)
        .map(|(level, targets)| scalar(level_loss(flip, level, targets, PAIRS)))
        .collect();
    let mean = |o: Objective| scalar(levels_loss(o, levels, b, PAIRS));
    let mut out = vec![
        mean(single_term(brdf, 1.0, 0.0, 0.0)),
        mean(single_term(brdf, 0.0, 1.0, 0.0)),
        per_level.iter().sum::<f32>() / per_level.len().max(1) as f32,
    ];
    out.extend(per_level);
    out
}
