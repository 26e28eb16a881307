//! `matmip-objective`: each term of the training objective (L1, the color
//! stand-in, FLIP) for each analytic filter, on the 32x32 tiles of the
//! scan-like validation materials and of any material folders given: how
//! the loss would rank the filters, to set beside the evaluation's FLIP.
//!
//!     matmip-objective [--brdf ggx|beckmann|as] [MATERIAL_DIR...]

use std::process::ExitCode;

use matmip::brdf::BrdfModel;
use matmip::material::{load_folder, LoadOptions};
use matmip::mip::Filter;
use matmip_trainer::data::{batch, material_tiles, Rng};
use matmip_trainer::loss::{base_loss, Objective};
use matmip_trainer::procedural::validation_groups;
use matmip_trainer::scalar;
use matmip_trainer::train::COMPARED as FILTERS;

/// Tiles of each material folder (its top-left 256^2, as the validation protocol's scale).
const SIDE: u32 = 256;
const PAIRS: usize = 16;

fn main() -> ExitCode {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut brdf = BrdfModel::Ggx;
    if let Some(i) = args.iter().position(|a| a == "--brdf") {
        let name = args.get(i + 1).cloned().unwrap_or_default();
        let Some(b) = BrdfModel::from_name(&name) else {
            eprintln!("matmip-objective: unknown BRDF {name:?}");
            return ExitCode::from(2);
        };
        brdf = b;
        args.drain(i..(i + 2).min(args.len()));
    }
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
    let term = |l1, perceptual, flip| Objective {
        brdf,
        l1,
        perceptual,
        flip,
        mse: 0.0,
        relative_to_box: 0.0,
        relative_terms: 0.0,
    };
    println!("| group | filter | L1 | color | FLIP |\n|---|---|---|---|---|");
    for (name, materials) in &groups {
        let tiles: Vec<_> = materials.iter().flat_map(material_tiles).collect();
        for f in FILTERS {
            let Some(filter) = Filter::from_name(f) else {
                continue;
            };
            let mut sums = [0.0f32; 3];
            let mut rng = Rng(0x5eed);
            let chunks = tiles.chunks(16).count().max(1);
            for chunk in tiles.chunks(16) {
                let b = batch(brdf, &[filter], chunk, PAIRS, &mut rng, &device);
                for (s, o) in sums.iter_mut().zip([
                    term(1.0, 0.0, 0.0),
                    term(0.0, 1.0, 0.0),
                    term(0.0, 0.0, 1.0),
                ]) {
                    *s += scalar(base_loss(o, &b, PAIRS));
                }
            }
            let [l1, color, flip] = sums.map(|s| s / chunks as f32);
            println!("| {name} | {f} | {l1:.5} | {color:.5} | {flip:.5} |");
        }
    }
    ExitCode::SUCCESS
}
