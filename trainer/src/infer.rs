//! Whole-material inference with the trainer's network, for validation with
//! the evaluation protocol: blocks do not overlap, so a level-k texel
//! depends only on its aligned 2^k block of level 0 and the cascade can run
//! tile by tile and be stitched back together.

use burn::prelude::*;
use matmip::material::RoughnessTensor;
use matmip::mip::{pyramid_cpu, Filter};
use matmip::Material;

use crate::cascade::{cascade, Level};
use crate::data::{base_levels, level_tensor, LEVELS};
use crate::model::MipNet;
use crate::tiles::{tiles, TILE};

/// Levels 0..=5 of `m` (sides multiples of 32): level 0 as given, levels 1..5
/// with MIPNet's (on top of `bases`) normals and tensors and the box filter's color, metallic
/// and height.
pub fn mipnet_levels(
    net: &MipNet,
    bases: &[Filter],
    m: &Material,
    device: &Device,
) -> Vec<Material> {
    let mut levels = box_levels(m);
    for (chunk_index, chunk) in tiles(m).chunks(64).enumerate() {
        let tiles: Vec<&Material> = chunk.iter().collect();
        let predicted = cascade(
            net,
            &level_tensor(&tiles, device),
            &base_levels(bases, &tiles, device),
        );
        stitch(&mut levels, chunk_index * 64, predicted);
    }
    levels
}

/// Levels 0..=5 of `m`'s box pyramid: what [`stitch`] writes into.
pub fn box_levels(m: &Material) -> Vec<Material> {
    pyramid_cpu(Filter::Box, m)
        .into_iter()
        .take(LEVELS + 1)
        .collect()
}

/// Writes the normals and tensors of `predicted` (levels 1..=5 of
/// consecutive aligned tiles, the first being tile `first` of the material,
/// row by row) into `levels` (0..=5 of that material).
pub fn stitch(levels: &mut [Material], first: usize, predicted: Vec<Level>) {
    let cols = (levels[0].width / TILE) as usize;
    for (k, level) in predicted.into_iter().enumerate() {
        let [n, s, _, _] = level.dims();
        let values = crate::floats(level);
        let target = &mut levels[k + 1];
        for t in 0..n {
            let (tx, ty) = ((first + t) % cols, (first + t) / cols);
            for i in 0..s * s {
                let (x, y) = (tx * s + i % s, ty * s + i / s);
                let v = &values[(t * s * s + i) * 6..(t * s * s + i + 1) * 6];
                let j = y * target.width as usize + x;
                target.normal[j] = matmip::mipnet::stored_normal(v[0], v[1]);
                target.roughness[j] = RoughnessTensor {
                    a: v[2],
                    b: v[3],
                    c: v[4],
                };
            }
        }
    }
}
