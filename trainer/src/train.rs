//! The training loop: Adam (AdamW with a weight decay) on batches of
//! augmented tiles, a validation pass of MIPNet against box, a loss curve
//! (CSV), checkpoints that a later run resumes from, and the export of the
//! weights with their metadata.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::optim::{AdamConfig, AdamWConfig, GradientsParams};
use burn::prelude::*;
use burn::store::{ModuleSnapshot, SafetensorsStore};
use matmip::brdf::BrdfModel;
use matmip::mip::Filter;

use crate::cascade::cascade;
use crate::data::{batch, draw, Rng, Scaling, Tile};
use crate::distill::{draw_taught, target_loss, Taught};
use crate::loss::{box_loss, levels_loss, mipnet_loss, Objective};
use crate::model::{MipNet, NeighbourStart, Preset};
use crate::scalar;

/// Adam's epsilon unless told otherwise (burn's default).
pub const ADAM_EPSILON: f32 = 1e-5;

/// How to train.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    pub preset: Preset,
    pub model: BrdfModel,
    /// The analytic filters whose gated blend the residuals sit on.
    pub bases: Vec<Filter>,
    /// Weight of the loss's L1 term.
    pub l1: f32,
    /// Weight of the loss's FLIP-like color term.
    pub perceptual: f32,
    /// Weight of the loss's FLIP term.
    pub flip: f32,
    /// Weight of the loss's squared error term.
    pub mse: f32,
    /// Weight of the distillation term ([`crate::distill::target_loss`]) on
    /// the taught tiles that [`train`] draws from when it is given any.
    pub distill: f32,
    /// The floor of the loss relative to box (0: the plain loss), [`Objective::relative_to_box`].
    pub relative_to_box: f32,
    /// [`Objective::relative_terms`] (0: off).
    pub relative_terms: f32,
    pub steps: usize,
    /// Tiles per batch.
    pub batch: usize,
    /// Light-view pairs per tile and step (of the 32 x 32 training pairs).
    pub pairs: usize,
    pub learning_rate: f64,
    /// The learning rate at the last step, reached from `learning_rate` by
    /// a cosine (equal to it: constant).
    pub final_learning_rate: f64,
    /// Adam's epsilon: the root mean square gradient below which a
    /// weight's steps shrink in proportion to its gradient.
    pub adam_epsilon: f32,
    /// AdamW's decoupled weight decay: each step also shrinks every weight
    /// and bias by the learning rate times this (0: plain Adam).
    pub weight_decay: f32,
    /// The gates' initial logit for the first base (0: an untrained
    /// network is the mean of its bases).
    pub gate_bias: f32,
    /// Which networks see their neighbours' base texels
    /// ([`crate::cascade::neighbour_rows`]).
    pub neighbours: matmip::mipnet::Neighbours,
    /// How the weights of those inputs start.
    pub neighbour_start: NeighbourStart,
    /// Levels 1..=this that the loss trains (5 or more: all); the coarser
    /// ones are left out of the step, so H_B learns nothing when it is 1.
    pub loss_levels: usize,
    /// How far a drawn tile's relief and roughness may be scaled.
    pub scaling: Scaling,
    pub seed: u64,
    /// Folder of checkpoints, the loss curve and the exported model.
    pub out: PathBuf,
    pub checkpoint_every: usize,
    pub validate_every: usize,
}

impl TrainOptions {
    /// The learning rate of `step` (1..=steps): a cosine from
    /// `learning_rate` at the first step to `final_learning_rate` at the last.
    pub fn learning_rate_at(&self, step: usize) -> f64 {
        let t = step.saturating_sub(1) as f64 / (self.steps.max(2) - 1) as f64;
        let (first, last) = (self.learning_rate, self.final_learning_rate);
        last + (first - last) * 0.5 * (1.0 + (std::f64::consts::PI * t.min(1.0)).cos())
    }

    /// What the loss compares.
    pub fn objective(&self) -> Objective {
        Objective {
            brdf: self.model,
            l1: self.l1,
            perceptual: self.perceptual,
            flip: self.flip,
            mse: self.mse,
            relative_to_box: self.relative_to_box,
            relative_terms: self.relative_terms,
        }
    }
}

/// What a validation pass measured: the training loss of MIPNet and of box
/// on the validation tiles, and at the end of a run the evaluation protocol
/// (FLIP, L1, MSE over levels 1-5 of `matmip eval`) on the validation materials.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Validation {
    pub step: usize,
    pub mipnet: f32,
    pub box_filter: f32,
    /// Per validation group (name, figures); only at the last step.
    pub protocol: Vec<(String, ProtocolValidation)>,
}

/// The evaluation protocol over the validation materials: per method
/// (MIPNet and every analytic filter), the mean of levels 1-5 and each
/// level's metrics, averaged over the materials.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ProtocolValidation {
    pub materials: usize,
    pub methods: Vec<MethodValidation>,
}

impl ProtocolValidation {
    /// One validation group's table: every method's mean of levels 1-5, its
    /// change against box, and on how many materials it has the lowest FLIP.
    pub fn print(&self, group: &str) {
        println!(
            "  protocol, {group} ({} materials): FLIP / L1 / MSE, mean of levels 1-5",
            self.materials
        );
        let Some(boxed) = self.methods.iter().find(|m| m.method == "box") else {
            return;
        };
        let pct = |a: f64, b: f64| 100.0 * (a / b - 1.0);
        for m in &self.methods {
            println!(
                "    {:<15} {:.4} ({:+5.1} %)  {:.5} ({:+5.1} %)  {:.3e} ({:+5.1} %)  lowest FLIP on {}",
                m.method, m.mean.flip, pct(m.mean.flip, boxed.mean.flip), m.mean.l1, pct(m.mean.l1, boxed.mean.l1), m.mean.mse, pct(m.mean.mse, boxed.mean.mse), m.best_flip
            );
        }
    }
}

/// One method's protocol figures.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MethodValidation {
    pub method: String,
    pub mean: matmip::eval::Metrics,
    pub levels: Vec<matmip::eval::Metrics>,
    /// Materials on which this method has the lowest FLIP.
    pub best_flip: usize,
}

/// The analytic filters the protocol compares MIPNet with (Toksvig in its
/// Filament form, as `matmip eval` names it).
pub const COMPARED: [&str; 6] = [
    "box",
    "toksvig",
    "lean",
    "sggx-linear",
    "sggx-weighted",
    "albedo-weighted",
];

/// A method the protocol compares besides the analytic filters: its name
/// and how it builds a material's levels 0..=5.
pub type ProtocolMethod<'a> = (
    &'a str,
    &'a dyn Fn(&matmip::Material) -> Vec<matmip::Material>,
);

/// MIPNet against the analytic filters on whole `materials` with the
/// evaluation protocol of `matmip eval` (CPU reference renderer).
pub fn validate_protocol(
    model: BrdfModel,
    bases: &[Filter],
    net: &MipNet,
    materials: &[matmip::Material],
    device: &Device,
) -> ProtocolValidation {
    let mipnet = |m: &matmip::Material| crate::infer::mipnet_levels(net, bases, m, device);
    compare_on_protocol(model, materials, &[("mipnet", &mipnet)])
}

/// The analytic filters and `methods` on whole `materials` with the
/// evaluation protocol of `matmip eval` (CPU reference renderer).
pub fn compare_on_protocol(
    model: BrdfModel,
    materials: &[matmip::Material],
    methods: &[ProtocolMethod],
) -> ProtocolValidation {
    use matmip::eval::{evaluate, protocol::evaluation_configs, Backend, Metrics};
    let configs = evaluation_configs();
    let mut names: Vec<String> = COMPARED.iter().map(|s| s.to_string()).collect();
    names.extend(methods.iter().map(|(name, _)| name.to_string()));
    let mut per_method: Vec<Vec<Vec<Metrics>>> = vec![vec![]; names.len()];
    let mut best = vec![0; names.len()];
    for m in materials {
        let mut pyramids: Vec<Vec<matmip::Material>> = COMPARED
            .iter()
            .filter_map(|n| Filter::from_name(n))
            .map(|f| matmip::mip::pyramid_cpu(f, m))
            .collect();
        pyramids.extend(methods.iter().map(|(_, levels)| levels(m)));
        let Ok(e) = evaluate(
            Backend::Cpu,
            model,
            m,
            &names,
            &pyramids,
            &configs,
            None,
            &mut |_, _| {},
        ) else {
            continue;
        };
        for (i, r) in e.reports.iter().enumerate() {
            per_method[i].push(
                std::iter::once(r.mean)
                    .chain(r.levels.iter().map(|l| l.metrics))
                    .collect(),
            );
        }
        if let Some(i) = (0..e.reports.len())
            .min_by(|&a, &b| e.reports[a].mean.flip.total_cmp(&e.reports[b].mean.flip))
        {
            best[i] += 1;
        }
    }
    let methods = names
        .iter()
        .zip(&per_method)
        .zip(&best)
        .map(|((name, rows), &best_flip)| {
            let column = |c: usize| {
                Metrics::mean(
                    &rows
                        .iter()
                        .filter_map(|r| r.get(c).copied())
                        .collect::<Vec<_>>(),
                )
            };
            let levels = rows.first().map_or(0, |r| r.len() - 1);
            MethodValidation {
                method: name.clone(),
                mean: column(0),
                levels: (1..=levels).map(column).collect(),
                best_flip,
            }
        })
        .collect();
    ProtocolValidation {
        materials: per_method[0].len(),
        methods,
    }
}

/// Validation on fixed batches of `tiles` (fixed seed, no augmentation).
pub fn validate(
    options: &TrainOptions,
    net: &MipNet,
    tiles: &[Tile],
    device: &Device,
) -> (f32, f32) {
    let mut rng = Rng(0x5eed);
    let (mut ours, mut boxed, mut n) = (0.0, 0.0, 0);
    for chunk in tiles.chunks(options.batch) {
        let b = batch(
            options.model,
            &options.bases,
            chunk,
            options.pairs,
            &mut rng,
            device,
        );
        ours += scalar(mipnet_loss(options.objective(), net, &b, options.pairs));
        boxed += scalar(box_loss(options.objective(), &b, options.pairs));
        n += 1;
    }
    (ours / n.max(1) as f32, boxed / n.max(1) as f32)
}

fn checkpoint_path(out: &Path) -> PathBuf {
    out.join("checkpoint.safetensors")
}

/// The step a checkpoint in `out` was written at, if any.
fn checkpoint_step(out: &Path) -> Option<usize> {
    let text = std::fs::read_to_string(out.join("checkpoint.json")).ok()?;
    serde_json::from_str::<serde_json::Value>(&text).ok()?["step"]
        .as_u64()
        .map(|s| s as usize)
}

fn save(net: &MipNet, path: &Path) -> Result<(), String> {
    let tmp = path.with_extension("tmp");
    let mut store = SafetensorsStore::from_file(&tmp).overwrite(true);
    net.save_into(&mut store)
        .map_err(|e| format!("{}: {e:?}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes a checkpoint when `step` is due for one.
fn write_checkpoint_if_due(
    net: &MipNet,
    options: &TrainOptions,
    step: usize,
) -> Result<(), String> {
    if !step.is_multiple_of(options.checkpoint_every) && step != options.steps {
        return Ok(());
    }
    save(net, &checkpoint_path(&options.out))?;
    let state =
        serde_json::json!({"step": step, "preset": options.preset, "brdf": options.model.name()});
    std::fs::write(options.out.join("checkpoint.json"), state.to_string())
        .map_err(|e| e.to_string())
}

/// Drops the rows of loss.csv past `step`: a run cut off after its last
/// checkpoint logged steps that the resumed run trains again.
fn truncate_curve(csv: &Path, step: usize) -> Result<(), String> {
    let text = std::fs::read_to_string(csv).map_err(|e| format!("{}: {e}", csv.display()))?;
    let kept: String = text
        .lines()
        .enumerate()
        .filter(|(i, line)| {
            *i == 0 || line.split(',').next().and_then(|s| s.parse::<usize>().ok()) <= Some(step)
        })
        .map(|(_, line)| format!("{line}\n"))
        .collect();
    std::fs::write(csv, kept).map_err(|e| format!("{}: {e}", csv.display()))
}

/// loss.png from loss.csv: the training loss (a running mean over 100 steps)
/// and the validation losses of MIPNet and box.
fn plot_curve(csv: &Path, png: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(csv).map_err(|e| format!("{}: {e}", csv.display()))?;
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let num = |s: &str| s.parse::<f64>().ok();
    let train: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| Some((num(r.first()?)?, num(r.get(1)?)?)))
        .collect();
    let smooth: Vec<(f64, f64)> = (0..train.len())
        .map(|i| {
            let w = &train[i.saturating_sub(99)..=i];
            (
                train[i].0,
                w.iter().map(|p| p.1).sum::<f64>() / w.len() as f64,
            )
        })
        .collect();
    let column = |c: usize| {
        rows.iter()
            .filter_map(|r| Some((num(r.first()?)?, num(r.get(c)?)?)))
            .collect::<Vec<_>>()
    };
    let series = vec![
        ("train".to_string(), smooth),
        ("val mipnet".to_string(), column(2)),
        ("val box".to_string(), column(3)),
    ];
    let img = matmip::eval::figures::line_plot(
        "MIPNet training",
        "step",
        "loss (docs/training.md)",
        &series,
    );
    img.save(png).map_err(|e| format!("{}: {e}", png.display()))
}

/// Trains, resuming from a checkpoint in `options.out` if one is there, and
/// exports the model at the end. Batches are drawn from `taught` (with the
/// distillation term) when it has tiles, else from `train_tiles`.
/// `on_step(step, loss, steps_per_second)` reports progress; `data`
/// describes the training set for the metadata;
/// each group of `val_groups` (name, whole materials) gets the evaluation
/// protocol at the last step.
pub fn train(
    options: &TrainOptions,
    train_tiles: &[Tile],
    taught: &[Taught],
    val_tiles: &[Tile],
    val_groups: &[(String, Vec<matmip::Material>)],
    data: serde_json::Value,
    on_step: &mut dyn FnMut(usize, f32, f64),
) -> Result<Vec<Validation>, String> {
    std::fs::create_dir_all(&options.out).map_err(|e| format!("{}: {e}", options.out.display()))?;
    let device = crate::cpu_device().autodiff();
    // The weights draw from their own stream of the run's seed, the data from another.
    let mut net = MipNet::starting(
        options.preset,
        options.bases.len(),
        options.neighbours,
        options.neighbour_start,
        !options.seed,
        &device,
    )
    .leaning_to_first_base(options.gate_bias, &device);
    let mut start = 0;
    if let Some(step) = checkpoint_step(&options.out) {
        let mut store = SafetensorsStore::from_file(checkpoint_path(&options.out));
        net.load_from(&mut store)
            .map_err(|e| format!("resuming: {e:?}"))?;
        start = step;
    }
    // burn's AdamW at decay 0 takes Adam's step in another rounding order
    // (it divides by the bias corrections before the square root, Adam
    // folds them into one factor), so plain Adam keeps the shipped runs'
    // weights bit for bit.
    let mut optim = if options.weight_decay > 0.0 {
        AdamWConfig::new()
            .with_epsilon(options.adam_epsilon)
            .with_weight_decay(options.weight_decay)
            .init()
    } else {
        AdamConfig::new().with_epsilon(options.adam_epsilon).init()
    };
    let mut rng = Rng(options.seed ^ start as u64);
    let curve_path = options.out.join("loss.csv");
    let fresh = !curve_path.exists();
    if !fresh {
        truncate_curve(&curve_path, start)?;
    }
    let mut curve = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&curve_path)
        .map_err(|e| format!("{}: {e}", curve_path.display()))?;
    if fresh {
        let _ = writeln!(curve, "step,train_loss,val_mipnet,val_box");
    }
    let mut validations = vec![];
    let clock = Instant::now();
    for step in start + 1..=options.steps {
        let (tiles, targets) = if taught.is_empty() {
            (
                draw(train_tiles, options.batch, options.scaling, &mut rng),
                None,
            )
        } else {
            let (tiles, targets) = draw_taught(taught, options.batch, &mut rng, &device);
            (tiles, Some(targets))
        };
        let b = batch(
            options.model,
            &options.bases,
            &tiles,
            options.pairs,
            &mut rng,
            &device,
        );
        let trained = &b.bases[..options.loss_levels.min(b.bases.len())];
        let levels = cascade(&net, &b.level0, trained);
        let mut loss = levels_loss(options.objective(), &levels, &b, options.pairs);
        if let Some(targets) = &targets {
            loss = loss + target_loss(&levels, targets) * options.distill;
        }
        let value = scalar(loss.clone());
        if !value.is_finite() {
            // Stop before a NaN reaches the weights (and so the checkpoint and the export).
            return Err(format!(
                "step {step}: the {} loss is {value}; the last checkpoint is kept",
                options.model.name()
            ));
        }
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = optim.step(options.learning_rate_at(step), net, grads);
        let rate = (step - start) as f64 / clock.elapsed().as_secs_f64().max(1e-9);
        on_step(step, value, rate);
        let validated = step % options.validate_every == 0 || step == options.steps;
        let columns = if validated {
            let (m, bx) = validate(options, &net.valid(), val_tiles, &crate::cpu_device());
            let last = step == options.steps;
            let protocol = val_groups
                .iter()
                .filter(|(_, ms)| last && !ms.is_empty())
                .map(|(name, ms)| {
                    (
                        name.clone(),
                        validate_protocol(
                            options.model,
                            &options.bases,
                            &net.valid(),
                            ms,
                            &crate::cpu_device(),
                        ),
                    )
                })
                .collect();
            validations.push(Validation {
                step,
                mipnet: m,
                box_filter: bx,
                protocol,
            });
            format!("{m},{bx}")
        } else {
            ",".to_string()
        };
        let _ = writeln!(curve, "{step},{value},{columns}");
        if validated {
            let _ = curve.flush();
            plot_curve(&curve_path, &options.out.join("loss.png"))?;
        }
        write_checkpoint_if_due(&net, options, step)?;
    }
    plot_curve(&curve_path, &options.out.join("loss.png"))?;
    crate::export::export(&net.valid(), options, data, &validations, &options.out)?;
    Ok(validations)
}
