//! Distillation: the oracle's fitted levels of training tiles
//! ([`crate::oracle::fit_tiles_scored`]) as per-texel targets for the network.
//! The oracle fits each texel to its own tile's ground truth under many
//! light-view pairs at once; regressing the cascade onto those texels gives
//! every step a direct signal of where each texel should go, beside the
//! rendering loss, whose 16 random pairs per tile make it a noisy one.

use std::path::Path;

use burn::prelude::*;
use matmip::mip::Filter;
use matmip::Material;

use crate::augment::{transform, Symmetry};
use crate::cascade::Level;
use crate::data::{level_tensor, Rng, Tile, LEVELS};
use crate::infer::stitch;
use crate::model::OUTPUTS;
use crate::oracle::{fit_tiles_scored, OracleOptions};

/// A training tile and the oracle's levels 1..=5 of it.
#[derive(Clone, Debug)]
pub struct Taught {
    pub tile: Tile,
    /// The fitted levels 1..=5 (color, metallic and height box filtered).
    pub levels: Vec<Material>,
}

/// Tiles the oracle fits together.
const FIT_BATCH: usize = 16;

/// The oracle's levels of `tiles`, [`FIT_BATCH`] tiles at a time, each
/// batch under its own light-view pairs; `on_batch(done, total)` counts
/// tiles. Every batch is fitted from each of `starts` (in place of
/// `options.start`) under the same pairs, and each tile keeps the fit whose
/// loss ended lowest; with no start there is nothing to teach.
pub fn teach(
    options: &OracleOptions,
    starts: &[Filter],
    tiles: &[Tile],
    on_batch: &mut dyn FnMut(usize, usize),
) -> Vec<Taught> {
    let mut taught = Vec::with_capacity(tiles.len());
    for (i, chunk) in tiles.chunks(FIT_BATCH).enumerate() {
        let seed = options.seed ^ (i as u64).wrapping_mul(0x9e37_79b9);
        let fits: Vec<(Vec<Level>, Vec<f32>)> = starts
            .iter()
            .map(|&start| {
                let options = OracleOptions {
                    start,
                    seed,
                    ..*options
                };
                fit_tiles_scored(&options, chunk, &mut |_, _| {})
            })
            .collect();
        for (t, tile) in chunk.iter().enumerate() {
            let score = |(_, scores): &&(Vec<Level>, Vec<f32>)| {
                scores.get(t).copied().unwrap_or(f32::INFINITY)
            };
            let Some((fitted, _)) = fits.iter().min_by(|a, b| score(a).total_cmp(&score(b))) else {
                continue;
            };
            let mut levels = tile.levels.clone();
            stitch(
                &mut levels,
                0,
                fitted.iter().map(|l| l.clone().narrow(0, t, 1)).collect(),
            );
            taught.push(Taught {
                tile: tile.clone(),
                levels: levels[1..=LEVELS].to_vec(),
            });
        }
        on_batch(taught.len(), tiles.len());
    }
    taught
}

/// `count` taught tiles drawn from `pool`, each under a random symmetry
/// that transforms its targets with it, as [`crate::data::draw`] draws
/// tiles: the tiles, and their targets as network levels 1..=5.
pub fn draw_taught(
    pool: &[Taught],
    count: usize,
    rng: &mut Rng,
    device: &Device,
) -> (Vec<Tile>, Vec<Level>) {
    let symmetries = Symmetry::all();
    let (tiles, targets): (Vec<Tile>, Vec<Vec<Material>>) = (0..count)
        .map(|_| {
            let taught = &pool[rng.below(pool.len())];
            let sym = symmetries[rng.below(8)];
            (
                Tile::new(
                    transform(&taught.tile.levels[0], sym),
                    taught.tile.placement,
                ),
                taught.levels.iter().map(|l| transform(l, sym)).collect(),
            )
        })
        .unzip();
    let levels = (0..LEVELS)
        .map(|k| level_tensor(&targets.iter().map(|t| &t[k]).collect::<Vec<_>>(), device))
        .collect();
    (tiles, levels)
}

/// The mean squared difference of the normals and tensors (nx, ny, a, b,
/// c) of `levels` from the targets', averaged over the levels.
pub fn target_loss(levels: &[Level], targets: &[Level]) -> Tensor<1> {
    let per_level: Vec<Tensor<1>> = levels
        .iter()
        .zip(targets)
        .map(|(l, t)| {
            (l.clone().narrow(3, 0, OUTPUTS) - t.clone().narrow(3, 0, OUTPUTS))
                .powi_scalar(2)
                .mean()
        })
        .collect();
    let n = per_level.len().max(1) as f32;
    Tensor::cat(per_level, 0).sum() / n
}

/// Writes the taught levels' normals and tensors to `path` (f32, little
/// endian, tile by tile and level by level), so that a resumed run does
/// not fit them again.
pub fn save(taught: &[Taught], path: &Path) -> Result<(), String> {
    let mut bytes = vec![];
    for t in taught {
        for level in &t.levels {
            for (n, s) in level.normal.iter().zip(&level.roughness) {
                for v in [n[0], n[1], n[2], s.a, s.b, s.c] {
                    bytes.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
    }
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// The taught levels of `tiles` that [`save`] wrote to `path`; None when
/// the file is missing or does not hold exactly these tiles' levels.
pub fn load(tiles: &[Tile], path: &Path) -> Option<Vec<Taught>> {
    let bytes = std::fs::read(path).ok()?;
    let texels: usize = tiles
        .iter()
        .flat_map(|t| &t.levels[1..=LEVELS])
        .map(|level| level.normal.len())
        .sum();
    if bytes.len() != texels * 6 * 4 {
        return None;
    }
    let mut values = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    let taught = tiles
        .iter()
        .map(|tile| {
            let mut levels = tile.levels[1..=LEVELS].to_vec();
            for level in &mut levels {
                for (n, s) in level.normal.iter_mut().zip(&mut level.roughness) {
                    let mut next = || values.next().unwrap_or(0.0);
                    *n = [next(), next(), next()];
                    (s.a, s.b, s.c) = (next(), next(), next());
                }
            }
            Taught {
                tile: tile.clone(),
                levels,
            }
        })
        .collect();
    Some(taught)
}
