//! CPU reference of the plane renderer and of the ground truth.

use glam::Vec3;
use rayon::prelude::*;

use super::plane::Plane;
use super::protocol::Config;
use crate::brdf::{radiance, BrdfModel, Surface};
use crate::material::Material;

/// Linear radiance of every texel of `level` (row-major), whose columns and
/// rows sit at `xs` and `ys` on the plane, under `config`.
pub fn render_level_cpu(
    model: BrdfModel,
    level: &Material,
    xs: &[f32],
    ys: &[f32],
    config: &Config,
) -> Vec<Vec3> {
    let w = level.width as usize;
    (0..level.texels())
        .into_par_iter()
        .map(|i| {
            let surface = Surface {
                base_color: level.base_color[i],
                metallic: level.metallic[i],
                roughness: level.roughness[i],
            };
            let p = Plane::position(xs, ys, level, i % w, i / w);
            radiance(
                model,
                &surface,
                Vec3::from(level.normal[i]),
                p,
                &config.light,
                config.view,
            )
        })
        .collect()
}

/// Ground truth of a level: the mean of level-0 radiance (`width0` wide)
/// over each texel's composed footprint `rx` x `ry`.
pub fn ground_truth_cpu(
    radiance0: &[Vec3],
    width0: u32,
    rx: &[(u32, u32)],
    ry: &[(u32, u32)],
) -> Vec<Vec3> {
    let w0 = width0 as usize;
    (0..rx.len() * ry.len())
        .into_par_iter()
        .map(|i| {
            let ((x0, x1), (y0, y1)) = (rx[i % rx.len()], ry[i / rx.len()]);
            let mut sum = Vec3::ZERO;
            for y in y0..y1 {
                for x in x0..x1 {
                    sum += radiance0[y as usize * w0 + x as usize];
                }
            }
            sum / ((x1 - x0) * (y1 - y0)) as f32
        })
        .collect()
}
