//! Export of a trained model: the weights as safetensors (Linear weights
//! stored [in, out], as burn writes them) and a JSON file of metadata the
//! SDK checks before it runs them.

use std::path::{Path, PathBuf};

use burn::store::{ModuleSnapshot, SafetensorsStore};

use crate::cascade::{DISK, EPS};
use crate::model::MipNet;
use crate::train::{TrainOptions, Validation};

// The format version and input order are the SDK's: it checks them on load.
use matmip::mipnet::{FORMAT_VERSION, INPUT_ORDER};

fn git_commit() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// Writes `<out>/mipnet-<brdf>-<preset>.safetensors` and `.json`; returns both paths.
pub fn export(
    net: &MipNet,
    options: &TrainOptions,
    data: serde_json::Value,
    validations: &[Validation],
    out: &Path,
) -> Result<(PathBuf, PathBuf), String> {
    let stem = format!("mipnet-{}-{}", options.model.name(), options.preset.name);
    let weights = out.join(format!("{stem}.safetensors"));
    let tmp = weights.with_extension("tmp");
    let mut store = SafetensorsStore::from_file(&tmp).overwrite(true);
    net.save_into(&mut store)
        .map_err(|e| format!("{}: {e:?}", tmp.display()))?;
    std::fs::rename(&tmp, &weights).map_err(|e| format!("{}: {e}", weights.display()))?;
    let meta = serde_json::json!({
        "format_version": FORMAT_VERSION,
        "model": "mipnet",
        "preset": options.preset.name,
        "width_a": options.preset.width_a,
        "width_b": options.preset.width_b,
        "brdf": options.model.name(),
        "base_filters": options.bases.iter().map(|f| f.name()).collect::<Vec<_>>(),
        "neighbours": {"a": options.neighbours.a, "b": options.neighbours.b},
        "loss": {"l1": options.l1, "flip_color": options.perceptual, "flip": options.flip, "mse": options.mse, "relative_to_box": options.relative_to_box, "relative_terms": options.relative_terms, "distill": options.distill},
        "input_order": INPUT_ORDER,
        "activation": format!("leaky_relu {}", matmip::mipnet::LEAKY_SLOPE),
        "normal_convention": "gl",
        "eps": EPS,
        "disk_radius": DISK,
        "data": data,
        "training": {"steps": options.steps, "batch": options.batch, "pairs": options.pairs, "learning_rate": options.learning_rate, "final_learning_rate": options.final_learning_rate, "adam_epsilon": options.adam_epsilon, "weight_decay": options.weight_decay, "gate_bias": options.gate_bias, "neighbour_start": options.neighbour_start, "loss_levels": options.loss_levels, "seed": options.seed},
        "validation": validations,
        "git_commit": git_commit(),
    });
    let json = out.join(format!("{stem}.json"));
    std::fs::write(
        &json,
        serde_json::to_string_pretty(&meta).unwrap_or_default(),
    )
    .map_err(|e| format!("{}: {e}", json.display()))?;
    Ok((weights, json))
}
