//! The MIPNet cascade on batches of tiles, unrolled over five levels of a
//! 32x32 tile, on top of the base filters' levels B1..B5 (computed from
//! level 0 by the SDK, constants here, the K filters' texels side by side in
//! the channels): L1 = A(L0, B1); then L~(k+2) = A(L(k+1), B(k+2)) and
//! L(k+2) = B(L(k), L(k+1), L~(k+2), B(k+2)). Every level is
//! project(gate(bases) + delta), the gate the softmax of the network's last K
//! outputs (for K > 1): the network only changes the normal and the tensor;
//! height is box filtered.
//!
//! Flattening order (part of the weights format, `matmip::mipnet::INPUT_ORDER`):
//! block texels row-major (top row first, left to right), and within a texel
//! the channels (nx, ny, a, b, c, h'). H_A's input is the 2x2 block of level
//! k-1, then the base texels; H_B's the 4x4 block of level k-2, the 2x2 block
//! of level k-1, H_A's estimate, then the base texels.

use burn::prelude::*;
use burn::tensor::activation::softmax;

use crate::model::{MipNet, CHANNELS, OUTPUTS};
use matmip::mipnet::{NEIGHBOURS, NEIGHBOUR_TILE};

/// Smallest linear roughness, as in the SDK.
pub const EPS: f32 = matmip::material::ALPHA_EPS;
/// Network normals live on the disk of this radius, as in the SDK.
pub const DISK: f32 = matmip::mipnet::DISK;

/// A level of a batch of tiles: [tiles, rows, columns, (nx, ny, a, b, c, h')]
/// (base levels: those six channels of each base filter in turn).
pub type Level = Tensor<4>;

/// Every aligned `k x k` block as one row of `k * k * 6` inputs, row-major.
pub fn blocks(level: Level, k: usize) -> Tensor<2> {
    let [n, h, w, c] = level.dims();
    level
        .reshape([n, h / k, k, w / k, k, c])
        .permute([0, 1, 3, 2, 4, 5])
        .reshape([n * (h / k) * (w / k), k * k * c])
}

fn channel(level: &Level, c: usize) -> Level {
    level.clone().narrow(3, c, 1)
}

/// (nx, ny) scaled onto the disk of radius 0.999 and nz = sqrt(max(1 - nx^2 - ny^2, 1e-3)).
pub fn normal_xyz(level: &Level) -> (Level, Level, Level) {
    let (nx, ny) = (channel(level, 0), channel(level, 1));
    // The epsilon keeps the gradient of the length finite at the pole.
    let r = (nx.clone() * nx.clone() + ny.clone() * ny.clone())
        .add_scalar(1e-12)
        .sqrt();
    let scale = (r.clamp_min(DISK) / DISK).recip();
    let (nx, ny) = (nx * scale.clone(), ny * scale);
    let nz = (nx.clone() * nx.clone() + ny.clone() * ny.clone())
        .neg()
        .add_scalar(1.0)
        .clamp_min(1e-3)
        .sqrt();
    (nx, ny, nz)
}

/// Projection onto the valid set, in the order of the spec: a and b into
/// [eps, 1], then |c| <= sqrt(min((1 - a)(1 - b), (a - eps)(b - eps))), then
/// the normal onto the disk of radius 0.999.
pub fn project(level: Level) -> Level {
    let a = channel(&level, 2).clamp(EPS, 1.0);
    let b = channel(&level, 3).clamp(EPS, 1.0);
    let c2max = ((a.clone().neg() + 1.0) * (b.clone().neg() + 1.0))
        .min_pair((a.clone() - EPS) * (b.clone() - EPS))
        .clamp_min(0.0);
    // Clamped away from 0 so the bound's gradient stays finite.
    let cmax = c2max.clamp_min(1e-12).sqrt();
    let c = channel(&level, 4)
        .max_pair(cmax.clone().neg())
        .min_pair(cmax);
    let (nx, ny, _) = normal_xyz(&level);
    Tensor::cat(vec![nx, ny, a, b, c, channel(&level, 5)], 3)
}

/// The gate of `bases` (a base level, K filters) by the network's output
/// `out` ([texels, 5 + K], the logits last): the filters' (nx, ny, a, b, c)
/// weighted by the softmax of the logits; one filter is taken as it is. As
/// `matmip::mipnet::blend`.
fn gate(bases: &Level, out: Tensor<2>) -> Tensor<2> {
    let [n, h, w, c] = bases.dims();
    let k = c / CHANNELS;
    let rows = bases
        .clone()
        .reshape([n * h * w, k, CHANNELS])
        .narrow(2, 0, OUTPUTS);
    if k == 1 {
        return rows.reshape([n * h * w, OUTPUTS]);
    }
    let weights = softmax(out.narrow(1, OUTPUTS, k), 1).reshape([n * h * w, k, 1]);
    (rows * weights).sum_dim(1).reshape([n * h * w, OUTPUTS])
}

/// gate(bases) + the network's deltas, projected, with the bases' height.
fn residual(bases: &Level, out: Tensor<2>) -> Level {
    let [n, h, w, _] = bases.dims();
    let deltas = out.clone().narrow(1, 0, OUTPUTS);
    let changed = (gate(bases, out) + deltas).reshape([n, h, w, OUTPUTS]);
    project(Tensor::cat(vec![changed, channel(bases, 5)], 3))
}

/// One texel per row.
fn texel_rows(level: &Level) -> Tensor<2> {
    let [n, h, w, c] = level.dims();
    level.clone().reshape([n * h * w, c])
}

/// The base texels of the 8 texels around each texel of `base` (level
/// `k`), row-major over the 3x3 neighbourhood with its centre left out, one
/// texel per row. Neighbours come from the texel's own aligned
/// [`NEIGHBOUR_TILE`]-wide tile of level 0 (`NEIGHBOUR_TILE >> k` texels at
/// level k), the tile's edge texel repeated beyond it, as in the SDK.
pub fn neighbour_rows(base: &Level, k: usize) -> Tensor<2> {
    let [n, h, w, c] = base.dims();
    let s = ((NEIGHBOUR_TILE as usize) >> k).clamp(1, h.min(w));
    let (ty, tx) = (h / s, w / s);
    let tiles = base
        .clone()
        .reshape([n, ty, s, tx, s, c])
        .permute([0, 1, 3, 2, 4, 5])
        .reshape([n * ty * tx, s, s, c]);
    let pad = |t: Level, dim: usize| {
        let last = t.clone().narrow(dim, s - 1, 1);
        Tensor::cat(vec![t.clone().narrow(dim, 0, 1), t, last], dim)
    };
    let padded = pad(pad(tiles, 1), 2);
    let around = (0..9)
        .filter(|&i| i != 4)
        .map(|i| padded.clone().narrow(1, i / 3, s).narrow(2, i % 3, s))
        .collect();
    Tensor::cat(around, 3)
        .reshape([n, ty, tx, s, s, NEIGHBOURS * c])
        .permute([0, 1, 3, 2, 4, 5])
        .reshape([n * h * w, NEIGHBOURS * c])
}

/// H_A: level k from level k-1 and the base filters' level k (and their
/// neighbours' when the network sees them).
pub fn step_a(net: &MipNet, prev: &Level, base: &Level, k: usize) -> Level {
    let mut rows = vec![blocks(prev.clone(), 2), texel_rows(base)];
    if net.neighbours().a {
        rows.push(neighbour_rows(base, k));
    }
    residual(base, net.a.forward(Tensor::cat(rows, 1)))
}

/// H_B: level k from levels k-2, k-1, H_A's estimate and the base filters'
/// level k (and their neighbours' when the network sees them).
pub fn step_b(
    net: &MipNet,
    (k2, k1): (&Level, &Level),
    estimate: &Level,
    base: &Level,
    k: usize,
) -> Level {
    let mut rows = vec![
        blocks(k2.clone(), 4),
        blocks(k1.clone(), 2),
        texel_rows(estimate),
        texel_rows(base),
    ];
    if net.neighbours().b {
        rows.push(neighbour_rows(base, k));
    }
    residual(base, net.b.forward(Tensor::cat(rows, 1)))
}

/// Levels 1..=`bases.len()` of the cascade from level 0 on top of the base
/// filters' levels 1.. (`bases[k - 1]` is level k).
pub fn cascade(net: &MipNet, level0: &Level, bases: &[Level]) -> Vec<Level> {
    let mut levels = vec![level0.clone()];
    for (i, base) in bases.iter().enumerate() {
        let estimate = step_a(net, &levels[i], base, i + 1);
        let next = if i == 0 {
            estimate
        } else {
            step_b(net, (&levels[i - 1], &levels[i]), &estimate, base, i + 1)
        };
        levels.push(next);
    }
    levels.split_off(1)
}
