//! The appearance reference: render the material plane under the evaluation
//! protocol, build the supersampled ground truth of each mip level, and
//! measure every filter's levels against it (FLIP, L1, MSE).

pub mod figures;
pub mod metrics;
pub mod perspective;
mod perspective_gpu;
pub mod plane;
pub mod protocol;
mod render_cpu;
mod render_gpu;

use glam::Vec3;
use rayon::prelude::*;

pub use metrics::Metrics;
pub use perspective_gpu::{PerspectiveRenderer, RENDER_PERSPECTIVE};
pub use render_cpu::{ground_truth_cpu, render_level_cpu};
pub use render_gpu::{GpuRenderer, GROUND_TRUTH, RENDER_PLANE};

use crate::brdf::BrdfModel;
use crate::error::Result;
use crate::gpu::Context;
use crate::material::Material;
use plane::{composed_footprints, Plane};
use protocol::Config;

/// Levels the protocol evaluates: 1..=5 (fewer when the chain is shorter).
pub const MAX_LEVEL: usize = 5;

/// Description of the protocol, written into reports.
pub const PROTOCOL: &str = "orthographic plane, 8 point lights x 8 directional views (Hammersley) + head-on, intensity 5, Reinhard + sRGB, ground truth = level-0 radiance averaged over each texel's footprint, levels 1-5";

/// Where the images are rendered.
#[derive(Clone, Copy)]
pub enum Backend<'c> {
    Gpu(&'c Context),
    /// The CPU reference.
    Cpu,
}

/// One filter's errors: per level (mean over configurations) and overall.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FilterReport {
    pub filter: String,
    pub levels: Vec<LevelMetrics>,
    /// Mean over levels and configurations.
    pub mean: Metrics,
}

/// Errors at one level.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct LevelMetrics {
    pub level: usize,
    #[serde(flatten)]
    pub metrics: Metrics,
}

/// Ground truth and renderings of one configuration: `truth[k - 1]`, `renders[f][k - 1]`.
pub type ConfigImages = (Vec<Vec<Vec3>>, Vec<Vec<Vec<Vec3>>>);

/// The CPU reference of [`GpuRenderer::images`].
pub fn cpu_images(
    model: BrdfModel,
    level0: &Material,
    pyramids: &[Vec<Material>],
    max_level: usize,
    config: &Config,
) -> ConfigImages {
    let plane = Plane::of(level0);
    let coords = |k: usize| {
        (
            plane.xs(&composed_footprints(plane.width0, k)),
            plane.ys(&composed_footprints(plane.height0, k)),
        )
    };
    let (x0, y0) = coords(0);
    let radiance0 = render_level_cpu(model, level0, &x0, &y0, config);
    let truth = (1..=max_level)
        .map(|k| {
            ground_truth_cpu(
                &radiance0,
                level0.width,
                &composed_footprints(plane.width0, k),
                &composed_footprints(plane.height0, k),
            )
        })
        .collect();
    let renders = pyramids
        .iter()
        .map(|p| {
            (1..=max_level)
                .map(|k| {
                    let (xs, ys) = coords(k);
                    render_level_cpu(model, &p[k], &xs, &ys, config)
                })
                .collect()
        })
        .collect();
    (truth, renders)
}

/// The result of [`evaluate`].
pub struct Evaluation {
    pub reports: Vec<FilterReport>,
    /// The images of the configuration asked to be kept.
    pub kept: Option<ConfigImages>,
}

/// Evaluates `pyramids` (each the chain of `level0` by one filter, named in
/// `names`) with `model` over `configs`, keeping the images of configuration
/// `keep` if given. `on_config` reports progress.
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    backend: Backend,
    model: BrdfModel,
    level0: &Material,
    names: &[String],
    pyramids: &[Vec<Material>],
    configs: &[Config],
    keep: Option<usize>,
    on_config: &mut dyn FnMut(usize, usize),
) -> Result<Evaluation> {
    let max_level = pyramids
        .iter()
        .map(|p| p.len() - 1)
        .min()
        .unwrap_or(0)
        .min(MAX_LEVEL);
    let sizes: Vec<(u32, u32)> = (1..=max_level)
        .map(|k| (pyramids[0][k].width, pyramids[0][k].height))
        .collect();
    let mut gpu = match backend {
        Backend::Gpu(ctx) => Some(GpuRenderer::new(ctx, model, level0, pyramids, max_level)?),
        Backend::Cpu => None,
    };
    // sums[f][k - 1]
    let mut sums = vec![vec![Metrics::default(); max_level]; pyramids.len()];
    let mut kept = None;
    for (c, config) in configs.iter().enumerate() {
        let (truth, renders) = match gpu.as_mut() {
            Some(g) => g.images(config)?,
            None => cpu_images(model, level0, pyramids, max_level, config),
        };
        let jobs: Vec<(usize, usize)> = (0..pyramids.len())
            .flat_map(|f| (0..max_level).map(move |k| (f, k)))
            .collect();
        let results: Vec<Metrics> = jobs
            .par_iter()
            .map(|&(f, k)| metrics::compare(&truth[k], &renders[f][k], sizes[k].0, sizes[k].1))
            .collect();
        for (&(f, k), m) in jobs.iter().zip(results) {
            let s = &mut sums[f][k];
            *s = Metrics {
                flip: s.flip + m.flip,
                l1: s.l1 + m.l1,
                mse: s.mse + m.mse,
            };
        }
        if keep == Some(c) {
            kept = Some((truth, renders));
        }
        on_config(c + 1, configs.len());
    }
    let n = configs.len().max(1) as f64;
    let reports = sums
        .into_iter()
        .zip(names)
        .map(|(per_level, name)| {
            let levels: Vec<LevelMetrics> = per_level
                .iter()
                .enumerate()
                .map(|(k, s)| LevelMetrics {
                    level: k + 1,
                    metrics: Metrics {
                        flip: s.flip / n,
                        l1: s.l1 / n,
                        mse: s.mse / n,
                    },
                })
                .collect();
            let mean = Metrics::mean(&levels.iter().map(|l| l.metrics).collect::<Vec<_>>());
            FilterReport {
                filter: name.clone(),
                levels,
                mean,
            }
        })
        .collect();
    Ok(Evaluation { reports, kept })
}
