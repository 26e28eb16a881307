//! Image metrics on tone-mapped values: LDR FLIP (NVIDIA's reference
//! implementation through `nv-flip`, on 8-bit sRGB), L1 and MSE.

use glam::Vec3;

use crate::brdf::tone_map;

/// Errors of one image against its ground truth.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Metrics {
    pub flip: f64,
    pub l1: f64,
    pub mse: f64,
}

impl Metrics {
    /// Mean of several metrics.
    pub fn mean(items: &[Metrics]) -> Metrics {
        let n = items.len().max(1) as f64;
        let sum = items.iter().fold(Metrics::default(), |a, m| Metrics {
            flip: a.flip + m.flip,
            l1: a.l1 + m.l1,
            mse: a.mse + m.mse,
        });
        Metrics {
            flip: sum.flip / n,
            l1: sum.l1 / n,
            mse: sum.mse / n,
        }
    }
}

/// Tone-mapped 8-bit sRGB pixels of linear radiance.
pub fn to_rgb8(linear: &[Vec3]) -> Vec<u8> {
    linear
        .iter()
        .flat_map(|&c| {
            tone_map(c)
                .to_array()
                .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        })
        .collect()
}

/// The pixels per degree FLIP is evaluated at (NVIDIA's default: a 0.7 m
/// viewing distance from a 24-inch 4K monitor, about 67).
pub const FLIP_PIXELS_PER_DEGREE: f32 = nv_flip::DEFAULT_PIXELS_PER_DEGREE;

/// FLIP error map (per pixel, in [0, 1]) of two 8-bit sRGB images.
pub fn flip_map(reference: &[u8], test: &[u8], width: u32, height: u32) -> Vec<f32> {
    let r = nv_flip::FlipImageRgb8::with_data(width, height, reference);
    let t = nv_flip::FlipImageRgb8::with_data(width, height, test);
    let map = nv_flip::flip(r, t, FLIP_PIXELS_PER_DEGREE);
    map.to_vec()
}

/// FLIP error of `test` against `reference` (8-bit sRGB) as an RGB8 heat map
/// (magma color map).
pub fn flip_heat_map(reference: &[u8], test: &[u8], width: u32, height: u32) -> Vec<u8> {
    let map = flip_map(reference, test, width, height);
    nv_flip::FlipImageFloat::with_data(width, height, &map)
        .apply_color_lut(&nv_flip::magma_lut())
        .to_vec()
}

/// FLIP, L1 and MSE of `test` against `reference`, both linear radiance,
/// compared after the tone map (L1 and MSE over all channels).
pub fn compare(reference: &[Vec3], test: &[Vec3], width: u32, height: u32) -> Metrics {
    let (mut l1, mut mse) = (0.0f64, 0.0f64);
    for (&a, &b) in reference.iter().zip(test) {
        let d = tone_map(a) - tone_map(b);
        l1 += d.abs().element_sum() as f64;
        mse += d.length_squared() as f64;
    }
    let n = (reference.len() * 3).max(1) as f64;
    let map = flip_map(&to_rgb8(reference), &to_rgb8(test), width, height);
    let flip = map.iter().map(|&v| v as f64).sum::<f64>() / map.len().max(1) as f64;
    Metrics {
        flip,
        l1: l1 / n,
        mse: mse / n,
    }
}
