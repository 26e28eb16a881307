//! A differentiable stand-in for FLIP's color pipeline (Andersson et al.
//! 2020), the loss term that judges what the evaluation judges: both images
//! (linear, after the tone map) are low-passed by a 3x3 binomial filter (the
//! contrast-sensitivity filter at 67 pixels per degree is a Gaussian of
//! about one pixel), taken to Hunt-adjusted CIELAB, compared with the HyAB
//! distance and compressed by FLIP's power 0.7, normalised by FLIP's
//! largest difference (green against blue), with [`crate::flip`]'s color
//! conversions. The power makes many small
//! errors cost more than L1 says, which is how FLIP ranks a texel-to-texel
//! shimmer against one large error.

use burn::prelude::*;

use crate::flip::{compressed_hyab, hunt_lab, largest_difference};
use crate::render::V3;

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

/// The color error per pixel of two linear [0, 1] images, in [0, 1].
pub fn color_error(p: &V3<4>, g: &V3<4>) -> Tensor<4> {
    let low = |c: &V3<4>| V3 {
        x: blur(c.x.clone()),
        y: blur(c.y.clone()),
        z: blur(c.z.clone()),
    };
    compressed_hyab(&hunt_lab(&low(p)), &hunt_lab(&low(g))) / largest_difference()
}
