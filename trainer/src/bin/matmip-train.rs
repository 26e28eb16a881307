//! `matmip-train`: trains MIPNet on procedural materials (and material
//! folders), in the background for hours if asked: progress with loss, step
//! rate and ETA; checkpoints every N steps that a rerun resumes from; a
//! validation pass against box; the loss curve in loss.csv.

use std::path::PathBuf;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use matmip::brdf::BrdfModel;
use matmip::material::procedural::Pattern;
use matmip::material::{load_folder, LoadOptions};
use matmip::mip::Filter;
use matmip_trainer::data::{material_tiles, Scaling, Tile, LEVELS};
use matmip_trainer::distill::{self, Taught};
use matmip_trainer::model::{NeighbourStart, Preset, FAST, PAPER, WIDE, WIDE_A};
use matmip_trainer::oracle::{OracleOptions, BATCHES, LEARNING_RATE};
use matmip_trainer::procedural::{scan_like_validation, training_materials, validation_groups};
use matmip_trainer::tiles::{checked_side, protocol_crop, TILE};
use matmip_trainer::train::{train, TrainOptions, ADAM_EPSILON};

#[derive(Parser)]
#[command(
    name = "matmip-train",
    about = "Train MIPNet (burn, ndarray backend, CPU)"
)]
struct Args {
    /// Output folder: checkpoint, loss.csv.
    #[arg(long)]
    out: PathBuf,
    /// Network widths W_A/W_B: fast (64/128), wide-a (128/128), wide (128/256) or paper (512/1024).
    #[arg(long, default_value = "fast")]
    preset: String,
    /// BRDF of the loss: ggx, beckmann or as.
    #[arg(long, default_value = "ggx")]
    brdf: String,
    /// Total steps (a resumed run continues up to this).
    #[arg(long, default_value_t = 10_000)]
    steps: usize,
    /// Tiles per batch.
    #[arg(long, default_value_t = 16)]
    batch: usize,
    /// Light-view pairs per tile and step.
    #[arg(long, default_value_t = 16)]
    pairs: usize,
    #[arg(long, default_value_t = 1e-4)]
    lr: f64,
    /// Learning rate at the last step, reached from --lr by a cosine
    /// (default: --lr, constant).
    #[arg(long)]
    lr_final: Option<f64>,
    /// Adam's epsilon: steps of weights whose root mean square gradient is
    /// below it shrink in proportion to the gradient.
    #[arg(long, default_value_t = ADAM_EPSILON)]
    adam_epsilon: f32,
    /// AdamW's decoupled weight decay: every step also shrinks each weight
    /// by the learning rate times this (0: plain Adam).
    #[arg(long, default_value_t = 0.0)]
    weight_decay: f32,
    /// Initial gate logit of the first --base (0: an untrained network is
    /// the mean of its bases; 2 with two bases: 88 % the first).
    #[arg(long, default_value_t = 0.0)]
    gate_bias: f32,
    /// H_A also sees the base texels of the 8 texels around the one it
    /// writes (within its 32x32 tile of level 0).
    #[arg(long)]
    neighbours: bool,
    /// H_B also sees them (as --neighbours does for H_A).
    #[arg(long)]
    neighbours_b: bool,
    /// The weights of the neighbour inputs start at zero and the others as
    /// without them, so the untrained network is the one without neighbours.
    #[arg(long)]
    neighbours_from_zero: bool,
    /// Levels 1..=N that the loss trains (a diagnostic: 1 trains H_A on
    /// level 1 alone; the coarser levels stay their untrained gated bases).
    #[arg(long, default_value_t = LEVELS)]
    loss_levels: usize,
    /// Each drawn tile's normal slopes are scaled by a strength drawn
    /// log-uniformly from [1/R, R], making tiles of stronger and weaker
    /// relief than the data's (1: off).
    #[arg(long, default_value_t = 1.0)]
    relief: f32,
    /// Each drawn tile's roughness (alpha) is scaled by a strength drawn
    /// log-uniformly from [1/R, R], making rougher and glossier finishes
    /// of the same layout (1: off).
    #[arg(long, default_value_t = 1.0)]
    roughness_scale: f32,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sides of the procedural materials (multiples of 32): --per-pattern
    /// materials of every pattern at the first, and at each further side as
    /// many as give the same texels (at least one). The validation groups are
    /// at the first side; each further side adds a scan-like group to the
    /// protocol ("scan-like procedural SIDE").
    #[arg(long, value_delimiter = ',', default_value = "256")]
    size: Vec<u32>,
    /// Procedural training materials per pattern (seeds 1..=N; validation uses seeds 1001..).
    #[arg(long, default_value_t = 2)]
    per_pattern: u32,
    /// Extra training material folders.
    #[arg(long)]
    data: Vec<PathBuf>,
    /// A data set (a folder holding index.json, from `matmip-dataset` or
    /// `scripts/fetch-training-data`), repeatable, as DIR[:TILES[:PROTOCOL]]:
    /// at most TILES training tiles per material (default
    /// --tiles-per-material) and PROTOCOL validation materials evaluated
    /// with the protocol (default --protocol-materials). Train-split
    /// materials join the training set, validation-split ones the validation set.
    #[arg(long)]
    dataset: Vec<String>,
    /// The analytic filters whose learned per-texel blend the networks'
    /// residuals sit on, comma-separated (1 to 4 analytic filters of
    /// `matmip mips --filter`, e.g. albedo-weighted,sggx-weighted).
    #[arg(long, default_value = "toksvig", value_delimiter = ',')]
    base: Vec<String>,
    /// Weight of the loss's L1 term (tone-mapped radiance).
    #[arg(long, default_value_t = 1.0)]
    l1: f32,
    /// Weight of the loss's FLIP-like color term (HyAB^0.7 of low-passed Hunt-adjusted CIELAB).
    #[arg(long, default_value_t = 0.0)]
    perceptual: f32,
    /// Weight of the loss's FLIP term (the evaluation's metric, differentiable).
    #[arg(long, default_value_t = 0.0)]
    flip: f32,
    /// Weight of the loss's squared error term (tone-mapped radiance, as the evaluation's MSE).
    #[arg(long, default_value_t = 0.0)]
    mse: f32,
    /// Divide each tile's loss at a level by box's loss on it plus this floor
    /// (0: the plain mean), so every tile counts by its change against box.
    #[arg(long, default_value_t = 0.0)]
    relative_to_box: f32,
    /// Divide each term of a tile's loss at a level (L1, squared error,
    /// FLIP) by box's same term on it plus this fraction of the term's batch
    /// mean (0: off), so every term counts by its change against box.
    #[arg(long, default_value_t = 0.0)]
    relative_terms: f32,
    /// Side the protocol's validation materials are cut to (whole when larger than the map).
    #[arg(long, default_value_t = 1024)]
    protocol_size: u32,
    /// Side of the training and validation tiles (a multiple of 32): larger
    /// tiles give the loss larger images at the coarse levels, as the
    /// evaluation renders them; the cascade is the same.
    #[arg(long, default_value_t = TILE)]
    tile_side: u32,
    /// Most training tiles taken from one data-set material (spread over it).
    #[arg(long, default_value_t = 48)]
    tiles_per_material: usize,
    /// Validation materials of each data set evaluated with the protocol (sides cut to multiples of 32).
    #[arg(long, default_value_t = 16)]
    protocol_materials: usize,
    /// Training tiles, spread over the training set, whose levels the
    /// oracle fits before training (0: no distillation). Batches are then
    /// drawn from these tiles, and the loss adds --distill times the
    /// squared difference of the cascade's texels from the oracle's.
    #[arg(long, default_value_t = 0)]
    distill_tiles: usize,
    /// Weight of the distillation term.
    #[arg(long, default_value_t = 1.0)]
    distill: f32,
    /// Oracle steps per batch of distilled tiles (fitted to this run's loss).
    #[arg(long, default_value_t = 120)]
    distill_steps: usize,
    /// The filters the oracle's fit of the distilled tiles starts from:
    /// with several, each tile is fitted from each and keeps the fit whose
    /// loss ends lowest (the oracle's time grows with their number).
    #[arg(long, value_delimiter = ',', default_value = "sggx-weighted")]
    distill_start: Vec<String>,
    #[arg(long, default_value_t = 200)]
    checkpoint_every: usize,
    #[arg(long, default_value_t = 1000)]
    validate_every: usize,
}

/// (folder, tiles per material, protocol materials) of a `--dataset` value.
fn dataset_spec(spec: &str, tiles: usize, protocol: usize) -> Option<(PathBuf, usize, usize)> {
    let mut parts = spec.rsplitn(3, ':').collect::<Vec<_>>();
    parts.reverse();
    let numbers: Vec<Option<usize>> = parts[1..].iter().map(|p| p.parse().ok()).collect();
    match (parts.len(), numbers.as_slice()) {
        (1, []) => Some((PathBuf::from(spec), tiles, protocol)),
        (2, [Some(t)]) => Some((PathBuf::from(parts[0]), *t, protocol)),
        (3, [Some(t), Some(p)]) => Some((PathBuf::from(parts[0]), *t, *p)),
        _ => None,
    }
}

fn pool(materials: &[matmip::Material], side: u32) -> Vec<Tile> {
    materials
        .iter()
        .flat_map(|m| material_tiles(m, side))
        .collect()
}

/// Tiles and protocol materials of a `matmip-dataset` folder.
struct DatasetTiles {
    train: Vec<Tile>,
    validation: Vec<Tile>,
    protocol: Vec<matmip::Material>,
    loaded: usize,
    skipped: Vec<(PathBuf, String)>,
}

/// Up to `n` tiles spread evenly over all of `m`'s aligned tiles.
fn spread(m: &matmip::Material, n: usize, side: u32) -> Vec<Tile> {
    let all = material_tiles(m, side);
    let step = all.len().div_ceil(n.max(1)).max(1);
    all.into_iter().step_by(step).take(n).collect()
}

fn load_dataset(
    dir: &std::path::Path,
    per_material: usize,
    protocol: usize,
    protocol_size: u32,
    side: u32,
) -> Result<DatasetTiles, String> {
    let index = matmip_trainer::dataset::read_index(dir)?;
    let mut out = DatasetTiles {
        train: vec![],
        validation: vec![],
        protocol: vec![],
        loaded: 0,
        skipped: vec![],
    };
    let validation_count = index
        .materials
        .iter()
        .filter(|m| m.split == "validation")
        .count();
    let protocol_every = validation_count.div_ceil(protocol.max(1)).max(1);
    let mut validation_seen = 0;
    for entry in &index.materials {
        let m = match load_folder(&entry.folder, &LoadOptions::default()) {
            Ok((m, _)) if m.width >= side && m.height >= side => m,
            Ok(_) => {
                out.skipped.push((
                    entry.folder.clone(),
                    format!("smaller than one {side}x{side} tile"),
                ));
                continue;
            }
            Err(e) => {
                out.skipped.push((entry.folder.clone(), e.to_string()));
                continue;
            }
        };
        out.loaded += 1;
        if entry.split == "validation" {
            out.validation.extend(spread(&m, per_material / 4, side));
            if validation_seen % protocol_every == 0 && out.protocol.len() < protocol {
                out.protocol.push(protocol_crop(&m, protocol_size));
            }
            validation_seen += 1;
        } else {
            out.train.extend(spread(&m, per_material, side));
        }
    }
    Ok(out)
}

/// A reason to stop, with the process's exit code.
type Stop = (u8, String);

/// The preset, BRDF and base filters the arguments name.
fn choices(args: &Args) -> Result<(Preset, BrdfModel, Vec<Filter>), Stop> {
    if args.relative_to_box > 0.0 && args.relative_terms > 0.0 {
        return Err((
            2,
            "--relative-to-box and --relative-terms are two ways to weigh tiles: give one".into(),
        ));
    }
    if args.loss_levels == 0 {
        return Err((2, "--loss-levels 0 leaves no level to train".into()));
    }
    for (flag, max) in [
        ("--relief", args.relief),
        ("--roughness-scale", args.roughness_scale),
    ] {
        if !(max >= 1.0 && max.is_finite()) {
            return Err((2, format!("{flag} {max}: the largest strength, 1 or more")));
        }
        if max > 1.0 && args.distill_tiles > 0 {
            return Err((
                2,
                format!("{flag} with --distill-tiles: the oracle's levels are fitted to the tiles as they are"),
            ));
        }
    }
    if !(args.adam_epsilon > 0.0 && args.adam_epsilon.is_finite()) {
        return Err((
            2,
            format!(
                "--adam-epsilon {}: Adam divides by it, so it must be a positive number",
                args.adam_epsilon
            ),
        ));
    }
    if !(args.weight_decay >= 0.0 && args.weight_decay.is_finite()) {
        return Err((
            2,
            format!(
                "--weight-decay {}: it shrinks the weights, so it must be zero or a positive number",
                args.weight_decay
            ),
        ));
    }
    let preset = [FAST, WIDE_A, WIDE, PAPER]
        .into_iter()
        .find(|p| p.name == args.preset)
        .ok_or_else(|| {
            (
                2,
                format!(
                    "unknown preset {:?} (fast, wide-a, wide, paper)",
                    args.preset
                ),
            )
        })?;
    let model = BrdfModel::from_name(&args.brdf).ok_or_else(|| {
        (
            2,
            format!("unknown BRDF {:?} (ggx, beckmann, as)", args.brdf),
        )
    })?;
    let bases = args
        .base
        .iter()
        .map(|name| Filter::from_name(name))
        .collect::<Option<Vec<_>>>()
        .filter(|b| (1..=matmip::mipnet::MAX_BASES).contains(&b.len()))
        .ok_or_else(|| {
            (
                2,
                format!(
                    "--base {:?} is not 1 to {} of {}",
                    args.base.join(","),
                    matmip::mipnet::MAX_BASES,
                    Filter::ALL.map(|f| f.name()).join(", ")
                ),
            )
        })?;
    Ok((preset, model, bases))
}

/// Training tiles, validation tiles and the protocol's validation groups.
struct Data {
    train: Vec<Tile>,
    validation: Vec<Tile>,
    groups: Vec<(String, Vec<matmip::Material>)>,
}

/// The procedural materials, the `--data` folders and the `--dataset` sets.
fn gather(args: &Args) -> Result<Data, Stop> {
    let side = checked_side("--tile-side", args.tile_side).map_err(|e| (2, e))?;
    let sizes = args
        .size
        .iter()
        .map(|&s| checked_side("--size", s))
        .collect::<Result<Vec<u32>, String>>()
        .map_err(|e| (2, e))?;
    let Some(&first) = sizes.first() else {
        return Err((2, "--size names no side".into()));
    };
    let mut train = vec![];
    for &size in &sizes {
        let same_texels =
            u64::from(args.per_pattern) * u64::from(first).pow(2) / u64::from(size).pow(2);
        let count = u32::try_from(same_texels).unwrap_or(u32::MAX).max(1);
        train.extend(pool(&training_materials(size, count), side));
    }
    for dir in &args.data {
        let (m, _) = load_folder(dir, &LoadOptions::default()).map_err(|e| (1, e.to_string()))?;
        train.extend(material_tiles(&m, side));
    }
    let mut groups = validation_groups(first);
    let mut validation: Vec<Tile> = groups.iter().flat_map(|(_, ms)| pool(ms, side)).collect();
    for &size in &sizes[1..] {
        groups.push((
            format!("scan-like procedural {size}"),
            scan_like_validation(size),
        ));
    }
    for spec in &args.dataset {
        let (dir, per_material, protocol) = dataset_spec(
            spec,
            args.tiles_per_material,
            args.protocol_materials,
        )
        .ok_or_else(|| {
            (
                2,
                format!("--dataset {spec:?}: expected DIR, DIR:TILES or DIR:TILES:PROTOCOL"),
            )
        })?;
        // The error names DIR/index.json.
        let set = load_dataset(&dir, per_material, protocol, args.protocol_size, side)
            .map_err(|e| (3, e))?;
        eprintln!(
            "{}: {} materials loaded ({} skipped), {} training and {} validation tiles",
            dir.display(),
            set.loaded,
            set.skipped.len(),
            set.train.len(),
            set.validation.len()
        );
        for (folder, why) in set.skipped.iter().take(5) {
            eprintln!("  skipped {}: {why}", folder.display());
        }
        train.extend(set.train);
        validation.extend(set.validation);
        groups.push((dir.display().to_string(), set.protocol));
    }
    Ok(Data {
        train,
        validation,
        groups,
    })
}

/// What the exported metadata records of the data.
fn data_json(args: &Args, data: &Data) -> serde_json::Value {
    serde_json::json!({
        "procedural": {"patterns": Pattern::ALL.map(|p| p.name()), "size": args.size, "train_seeds": format!("1..={}", args.per_pattern), "validation_seeds": "1001 (scan-like: 1001..=1004)"},
        "folders": args.data.iter().map(|d| d.display().to_string()).collect::<Vec<_>>(),
        "datasets": &args.dataset,
        "sources": "cube2-data 1.3, redeclipse-data 1.6.0 (Debian; roughness derived from specular; split by pack); threejs-materials 1.2.5 (PyPI; measured roughness; split by set)",
        "tile_side": args.tile_side,
        "tiles_per_material": args.tiles_per_material,
        "protocol_materials": args.protocol_materials,
        "protocol_size": args.protocol_size,
        "train_tiles": data.train.len(),
        "validation_tiles": data.validation.len(),
        "augmentation": "the 8 symmetries of the square",
        "relief": args.relief,
        "roughness_scale": args.roughness_scale,
        "distillation": {"tiles": args.distill_tiles, "oracle_steps": args.distill_steps, "oracle_start": args.distill_start, "oracle_batches": BATCHES, "oracle_learning_rate": LEARNING_RATE},
    })
}

/// The `--distill-tiles` tiles, spread over `train`, with the oracle's
/// levels under the run's loss: read from the run folder when an earlier
/// start of the run fitted them, else fitted and written there.
fn taught_tiles(args: &Args, options: &TrainOptions, train: &[Tile]) -> Result<Vec<Taught>, Stop> {
    if args.distill_tiles == 0 {
        return Ok(vec![]);
    }
    let step = (train.len() / args.distill_tiles).max(1);
    let tiles: Vec<Tile> = train
        .iter()
        .step_by(step)
        .take(args.distill_tiles)
        .cloned()
        .collect();
    std::fs::create_dir_all(&args.out).map_err(|e| (1, format!("{}: {e}", args.out.display())))?;
    let path = args.out.join("taught.bin");
    if let Some(taught) = distill::load(&tiles, &path) {
        eprintln!(
            "{}: the oracle's levels of {} tiles",
            path.display(),
            taught.len()
        );
        return Ok(taught);
    }
    let starts = args
        .distill_start
        .iter()
        .map(|name| {
            Filter::from_name(name)
                .ok_or_else(|| (2, format!("unknown --distill-start filter {name:?}")))
        })
        .collect::<Result<Vec<Filter>, Stop>>()?;
    let Some(&first) = starts.first() else {
        return Err((2, "--distill-start names no filter".into()));
    };
    let oracle = OracleOptions {
        objective: options.objective(),
        start: first,
        steps: args.distill_steps,
        pairs: args.pairs,
        batches: BATCHES,
        protocol_configs: false,
        learning_rate: LEARNING_RATE,
        seed: args.seed,
    };
    let started = std::time::Instant::now();
    let taught = distill::teach(&oracle, &starts, &tiles, &mut |done, total| {
        if done % 256 < 16 || done == total {
            eprintln!(
                "oracle: {done}/{total} tiles fitted, {:.0} s",
                started.elapsed().as_secs_f64()
            );
        }
    });
    distill::save(&taught, &path).map_err(|e| (1, e))?;
    Ok(taught)
}

fn run(args: &Args) -> Result<(), Stop> {
    let (preset, model, bases) = choices(args)?;
    let data = gather(args)?;
    eprintln!(
        "{} training tiles, {} validation tiles, preset {} ({}/{}), {} BRDF",
        data.train.len(),
        data.validation.len(),
        preset.name,
        preset.width_a,
        preset.width_b,
        model.name()
    );
    let options = TrainOptions {
        preset,
        model,
        bases,
        l1: args.l1,
        perceptual: args.perceptual,
        flip: args.flip,
        mse: args.mse,
        distill: args.distill,
        relative_to_box: args.relative_to_box,
        relative_terms: args.relative_terms,
        steps: args.steps,
        batch: args.batch,
        pairs: args.pairs,
        learning_rate: args.lr,
        final_learning_rate: args.lr_final.unwrap_or(args.lr),
        adam_epsilon: args.adam_epsilon,
        weight_decay: args.weight_decay,
        gate_bias: args.gate_bias,
        neighbours: matmip::mipnet::Neighbours {
            a: args.neighbours,
            b: args.neighbours_b,
        },
        neighbour_start: if args.neighbours_from_zero {
            NeighbourStart::Zero
        } else {
            NeighbourStart::Drawn
        },
        loss_levels: args.loss_levels,
        scaling: Scaling {
            relief: args.relief,
            roughness: args.roughness_scale,
        },
        seed: args.seed,
        out: args.out.clone(),
        checkpoint_every: args.checkpoint_every,
        validate_every: args.validate_every,
    };
    let taught = taught_tiles(args, &options, &data.train)?;
    // A bar on a terminal; a log line every 100 steps otherwise (background runs).
    let terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let started = std::time::Instant::now();
    let bar = if terminal {
        ProgressBar::new(args.steps as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("[{bar:30}] {pos}/{len} {msg} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let validations = train(
        &options,
        &data.train,
        &taught,
        &data.validation,
        &data.groups,
        data_json(args, &data),
        &mut |step, loss, rate| {
            bar.set_position(step as u64);
            bar.set_message(format!("loss {loss:.5} {rate:.2} steps/s"));
            if !terminal && step % 100 == 0 {
                let eta = (args.steps - step) as f64 / rate.max(1e-9);
                eprintln!(
                    "step {step}/{} loss {loss:.5} {rate:.2} steps/s, {:.0} s elapsed, eta {:.0} s",
                    args.steps,
                    started.elapsed().as_secs_f64(),
                    eta
                );
            }
        },
    )
    .map_err(|e| (1, e))?;
    bar.finish();
    for v in validations {
        println!(
            "step {}: validation loss MIPNet {:.5} vs box {:.5} ({:+.1} %)",
            v.step,
            v.mipnet,
            v.box_filter,
            100.0 * (v.mipnet / v.box_filter - 1.0)
        );
        for (group, p) in &v.protocol {
            p.print(group);
        }
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    match run(&Args::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err((code, message)) => {
            eprintln!("matmip-train: {message}");
            std::process::ExitCode::from(code)
        }
    }
}
