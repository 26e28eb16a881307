//! `matmip-oracle`: how far any MIPNet could go. Fits each validation
//! material's levels 1..=5 texel by texel to the training loss
//! (`matmip_trainer::oracle`) and compares the fitted levels with the
//! analytic filters and the built-in MIPNet on the evaluation protocol.
//!
//!     matmip-oracle [--brdf ggx] [--group scan-like] [--materials 3] [--side 128] [--steps 300]
//!     matmip-oracle [--brdf ggx] [--side 128] MATERIAL_DIR...

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use matmip::brdf::BrdfModel;
use matmip::material::{load_folder, LoadOptions};
use matmip::mip::Filter;
use matmip_trainer::loss::Objective;
use matmip_trainer::oracle::{oracle_levels, OracleOptions, BATCHES, LEARNING_RATE};
use matmip_trainer::procedural::validation_groups;
use matmip_trainer::tiles::checked_side;
use matmip_trainer::train::compare_on_protocol;

#[derive(Parser)]
#[command(
    name = "matmip-oracle",
    about = "Fit levels 1-5 texel by texel to the training loss: the bound of any MIPNet with this output"
)]
struct Args {
    /// BRDF of the loss and of the evaluation: ggx, beckmann or as.
    #[arg(long, default_value = "ggx")]
    brdf: String,
    /// Procedural validation group: "scan-like" or "procedural".
    #[arg(long, default_value = "scan-like")]
    group: String,
    /// Materials of the group, evenly spaced over it.
    #[arg(long, default_value_t = 3)]
    materials: usize,
    /// Side of the procedural materials, and of the part of each folder
    /// fitted (a multiple of 32).
    #[arg(long, default_value_t = 128)]
    side: u32,
    /// The filter the fit starts from.
    #[arg(long, default_value = "sggx-weighted")]
    start: String,
    #[arg(long, default_value_t = 300)]
    steps: usize,
    /// Light-view pairs per tile in each batch of ground truth.
    #[arg(long, default_value_t = 16)]
    pairs: usize,
    /// Batches of ground truth the steps cycle through.
    #[arg(long, default_value_t = BATCHES)]
    batches: usize,
    #[arg(long, default_value_t = LEARNING_RATE)]
    lr: f64,
    /// Fit under the protocol's own 65 configurations instead of random
    /// training pairs (--pairs and --batches then do not apply).
    #[arg(long)]
    protocol_configs: bool,
    /// Weight of the loss's L1 term, as in matmip-train.
    #[arg(long, default_value_t = 0.3)]
    l1: f32,
    /// Weight of the loss's FLIP term, as in matmip-train.
    #[arg(long, default_value_t = 3.0)]
    flip: f32,
    /// Weight of the loss's squared error term, as in matmip-train.
    #[arg(long, default_value_t = 0.0)]
    mse: f32,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Material folders to fit instead of the procedural group (each cut
    /// to its top-left --side^2).
    folders: Vec<PathBuf>,
}

/// `--materials` of the `--group`, evenly spaced over it: the group lists
/// each pattern's seeds together, so three of the scan-like group are one
/// of each pattern.
fn procedural_group(args: &Args) -> Result<(String, Vec<matmip::Material>), (u8, String)> {
    let (name, all) = validation_groups(args.side)
        .into_iter()
        .find(|(name, _)| name.starts_with(args.group.as_str()))
        .ok_or_else(|| {
            (
                2,
                format!("unknown --group {:?} (scan-like, procedural)", args.group),
            )
        })?;
    let step = (all.len() / args.materials.max(1)).max(1);
    let materials = all.into_iter().step_by(step).take(args.materials).collect();
    Ok((name, materials))
}

fn run(args: &Args) -> Result<(), (u8, String)> {
    let brdf = BrdfModel::from_name(&args.brdf).ok_or_else(|| {
        (
            2,
            format!("unknown BRDF {:?} (ggx, beckmann, as)", args.brdf),
        )
    })?;
    let start = Filter::from_name(&args.start)
        .ok_or_else(|| (2, format!("unknown --start filter {:?}", args.start)))?;
    checked_side("--side", args.side).map_err(|e| (2, e))?;
    let (name, materials) = if args.folders.is_empty() {
        procedural_group(args)?
    } else {
        let mut ms = vec![];
        for dir in &args.folders {
            let (m, _) =
                load_folder(dir, &LoadOptions::default()).map_err(|e| (3, e.to_string()))?;
            if m.width < args.side || m.height < args.side {
                return Err((
                    3,
                    format!("{}: smaller than --side {}", dir.display(), args.side),
                ));
            }
            ms.push(m.crop(0, 0, args.side, args.side));
        }
        ("material folders".to_string(), ms)
    };
    let options = OracleOptions {
        objective: Objective {
            brdf,
            l1: args.l1,
            perceptual: 0.0,
            flip: args.flip,
            mse: args.mse,
            relative_to_box: 0.0,
            relative_terms: 0.0,
        },
        start,
        steps: args.steps,
        pairs: args.pairs,
        batches: args.batches,
        protocol_configs: args.protocol_configs,
        learning_rate: args.lr,
        seed: args.seed,
    };
    let model = matmip::mipnet::Model::builtin(brdf).map_err(|e| (1, e.to_string()))?;
    let mipnet = |m: &matmip::Material| matmip::mipnet::pyramid_cpu(&model, m);
    let oracle = |m: &matmip::Material| {
        oracle_levels(&options, m, &mut |step, loss| {
            if step % 50 == 0 || step + 1 == options.steps {
                eprintln!("  oracle step {step}: loss {loss:.5}");
            }
        })
    };
    let table = compare_on_protocol(
        brdf,
        &materials,
        &[("mipnet", &mipnet), ("oracle", &oracle)],
    );
    let fitted_on = if args.protocol_configs {
        "the protocol's configurations".to_string()
    } else {
        format!("{} x {} training pairs", args.batches, args.pairs)
    };
    println!(
        "{name}, {} materials at {}^2, {} BRDF, oracle from {} ({} steps on {fitted_on}, lr {}, L1 {} + FLIP {} + MSE {})",
        materials.len(),
        args.side,
        brdf.name(),
        start.name(),
        args.steps,
        args.lr,
        args.l1,
        args.flip,
        args.mse
    );
    table.print(&name);
    println!("  FLIP per level 1-5:");
    for m in &table.methods {
        let levels: Vec<String> = m.levels.iter().map(|l| format!("{:.4}", l.flip)).collect();
        println!("    {:<12} {}", m.method, levels.join("  "));
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, message)) => {
            eprintln!("matmip-oracle: {message}");
            ExitCode::from(code)
        }
    }
}
