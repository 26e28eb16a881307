//! A differentiable stand-in for FLIP's colour pipeline (Andersson et al.
//! 2020), the loss term that judges what the evaluation judges: both images
//! (linear, after the tone map) are low-passed by a 3x3 binomial filter (the
//! contrast-sensitivity filter at 67 pixels per degree is a Gaussian of
//! about one pixel), taken to Hunt-adjusted CIELAB, compared with the HyAB
//! distance and compressed by FLIP's power 0.7, normalised by FLIP's
//! largest difference (green against blue). The power makes many small
//! errors cost more than L1 says, which is how FLIP ranks a texel-to-texel
//! shimmer against one large error.

use burn::prelude::*;

use crate::render::V3;

/// FLIP's exponent on the HyAB colour difference.
const POWER: f32 = 0.7;
/// Keeps the gradient of the power and of the chroma length finite at 0.
const FLOOR: f32 = 1e-4;

/// [1, 2, 1] / 4 along `dim`, the edge texel repeated.
fn binomial(t: Tensor<4>, dim: usize) -> Tensor<4> {
    let n = t.dims()[dim];
    if n < 2 {
        return t;
    }
    let first = t.clone().narrow(dim, 0, 1);
    let last = t.clone().narrow(dim, n - 1, 1);
    let left = Tensor::cat(vec![first, t.clone().narrow(dim, 0, n - 1)], dim);
    let right = Tensor::cat(vec![t.clone().narrow(dim, 1, n - 1), last], dim);
    (left + t * 2.0 + right) / 4.0
}

/// The 3x3 binomial low-pass of [tiles, pairs, rows, columns] images.
pub fn blur(t: Tensor<4>) -> Tensor<4> {
    binomial(binomial(t, 2), 3)
}

/// CIELAB's f(t).
fn lab_f<const D: usize>(t: Tensor<D>) -> Tensor<D> {
    let delta: f32 = 6.0 / 29.0;
    let linear = t.clone() / (3.0 * delta * delta) + 4.0 / 29.0;
    t.clone()
        .clamp_min(delta * delta * delta)
        .powf_scalar(1.0 / 3.0)
        .mask_where(t.lower_equal_elem(delta * delta * delta), linear)
}

/// Hunt-adjusted CIELAB (D65) of linear sRGB: (L, a L / 100, b L / 100).
fn hunt_lab<const D: usize>(c: &V3<D>) -> V3<D> {
    let mix = |r: f32, g: f32, b: f32| c.x.clone() * r + c.y.clone() * g + c.z.clone() * b;
    // Linear sRGB to XYZ over the D65 white.
    let fx = lab_f(mix(0.412_456_4, 0.357_576_1, 0.180_437_5) / 0.950_47);
    let fy = lab_f(mix(0.212_672_9, 0.715_152_2, 0.072_175));
    let fz = lab_f(mix(0.019_333_9, 0.119_192, 0.950_304_1) / 1.088_83);
    let l = fy.clone() * 116.0 - 16.0;
    let a = (fx - fy.clone()) * 500.0;
    let b = (fy - fz) * 200.0;
    V3 {
        x: l.clone(),
        y: a * l.clone() / 100.0,
        z: b * l / 100.0,
    }
}

/// HyAB^0.7 of two colours.
fn compressed_hyab<const D: usize>(p: &V3<D>, g: &V3<D>) -> Tensor<D> {
    let (p, g) = (hunt_lab(p), hunt_lab(g));
    let chroma = ((p.y.clone() - g.y.clone()).powi_scalar(2)
        + (p.z.clone() - g.z.clone()).powi_scalar(2)
        + FLOOR * FLOOR)
        .sqrt();
    ((p.x - g.x).abs() + chroma)
        .add_scalar(FLOOR)
        .powf_scalar(POWER)
}

/// FLIP's normaliser: the compressed HyAB of pure green against pure blue.
fn largest_difference(device: &Device) -> f32 {
    let one = |v: f32| Tensor::<1>::from_floats([v], device);
    let green = V3 {
        x: one(0.0),
        y: one(1.0),
        z: one(0.0),
    };
    let blue = V3 {
        x: one(0.0),
        y: one(0.0),
        z: one(1.0),
    };
    compressed_hyab(&green, &blue)
        .into_data()
        .try_to_vec::<f32>()
        .ok()
        .and_then(|v| v.first().copied())
        .unwrap_or(1.0)
}

/// The mean colour error of two linear [0, 1] images, in [0, 1].
pub fn colour_error(p: &V3<4>, g: &V3<4>) -> Tensor<1> {
    let low = |c: &V3<4>| V3 {
        x: blur(c.x.clone()),
        y: blur(c.y.clone()),
        z: blur(c.z.clone()),
    };
    let device = p.x.device();
    compressed_hyab(&low(p), &low(g)).mean() / largest_difference(&device)
}
