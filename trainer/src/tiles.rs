//! Training tiles: square blocks (32x32, or a multiple of 32 on a side)
//! aligned to the 32-texel grid of the full map, so a tile's mip levels are
//! exactly the full map's levels there.

use matmip::Material;

/// Side of the cascade's unit, and of a training tile unless a run asks
/// for larger ones: five levels (32 -> 1).
pub const TILE: u32 = 32;

/// `side` when it is a whole number of [`TILE`]s, else the error a tool
/// reports for its option `flag`.
pub fn checked_side(flag: &str, side: u32) -> Result<u32, String> {
    if side >= TILE && side.is_multiple_of(TILE) {
        Ok(side)
    } else {
        Err(format!("{flag} {side} is not a multiple of {TILE}"))
    }
}

/// A protocol material: `m`'s top-left corner, at most `largest` texels on a
/// side, each side cut down to whole [`TILE`]s.
pub fn protocol_crop(m: &Material, largest: u32) -> Material {
    let side = |s: u32| s.min(largest) / TILE * TILE;
    m.crop(0, 0, side(m.width), side(m.height))
}

/// The `side x side` tile whose top-left texel is `(tx * side, ty * side)`.
pub fn tile(m: &Material, tx: u32, ty: u32, side: u32) -> Material {
    m.crop(tx * side, ty * side, side, side)
}

/// Where a tile's level-0 texels sit on the plane of the material it was
/// cut from ([`matmip::eval::plane::Plane`]). Training renders a tile where
/// the evaluation renders that part of the whole material, so light and view
/// directions vary across a block as little as they do there; a 32x32 tile
/// spread over the whole plane would teach the network to widen its lobes
/// for a spatial variation of the lighting that real texels do not have.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Plane x of the tile's left edge.
    pub left: f32,
    /// Plane y of the tile's top edge.
    pub top: f32,
    /// Side of one level-0 texel on the plane.
    pub texel: f32,
}

impl Placement {
    /// The texels of `m` from `(x0, y0)` on `m`'s plane.
    pub fn of_crop(m: &Material, x0: u32, y0: u32) -> Placement {
        let texel = 2.0 / m.width.max(m.height) as f32;
        Placement {
            left: texel * (x0 as f32 - 0.5 * m.width as f32),
            top: texel * (0.5 * m.height as f32 - y0 as f32),
            texel,
        }
    }

    /// Plane x of the first `n` columns of level `k` (aligned blocks).
    pub fn xs(&self, k: usize, n: usize) -> Vec<f32> {
        let side = self.texel * (1u32 << k) as f32;
        (0..n)
            .map(|i| self.left + side * (i as f32 + 0.5))
            .collect()
    }

    /// Plane y of the first `n` rows of level `k` (aligned blocks).
    pub fn ys(&self, k: usize, n: usize) -> Vec<f32> {
        let side = self.texel * (1u32 << k) as f32;
        (0..n).map(|i| self.top - side * (i as f32 + 0.5)).collect()
    }
}

/// Every whole aligned `side x side` tile of `m` with its placement, row by
/// row (`side` a multiple of [`TILE`]). Larger tiles give the loss larger
/// images at the coarse levels (a 64x64 tile's level 5 is 2x2), closer to
/// what the evaluation renders of a whole material.
pub fn placed_tiles(m: &Material, side: u32) -> Vec<(Material, Placement)> {
    let (cols, rows) = (m.width / side, m.height / side);
    (0..rows)
        .flat_map(|ty| (0..cols).map(move |tx| (tx, ty)))
        .map(|(tx, ty)| {
            let placement = Placement::of_crop(m, tx * side, ty * side);
            (tile(m, tx, ty, side), placement)
        })
        .collect()
}

/// Every whole aligned tile of `m`, row by row (a partial last row or
/// column of tiles is left out).
pub fn tiles(m: &Material) -> Vec<Material> {
    placed_tiles(m, TILE).into_iter().map(|(t, _)| t).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use matmip::material::procedural::bricks;
    use matmip::mip::{pyramid_cpu, Filter};

    #[test]
    fn a_tile_side_is_a_whole_number_of_cascade_units() {
        assert_eq!(checked_side("--side", 64), Ok(64));
        for bad in [0, 16, 48] {
            let e = checked_side("--tile-side", bad).expect_err("refused");
            assert_eq!(e, format!("--tile-side {bad} is not a multiple of 32"));
        }
    }

    #[test]
    fn placements_are_the_whole_planes_coordinates() {
        use matmip::eval::plane::{composed_footprints, Plane};
        let m = bricks(128, 64, 3);
        let plane = Plane::of(&m);
        // (side, tiles, the tile checked, its column and row)
        for (side, count, index, tx, ty) in [(TILE, 8, 5, 1, 1), (2 * TILE, 2, 1, 1, 0)] {
            let placed = placed_tiles(&m, side);
            assert_eq!(placed.len(), count);
            let (tile, p) = &placed[index];
            assert_eq!((tile.width, tile.height), (side, side));
            for k in 0..=5 {
                let (xs, ys) = (
                    plane.xs(&composed_footprints(128, k)),
                    plane.ys(&composed_footprints(64, k)),
                );
                let s = (side >> k) as usize;
                let close =
                    |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
                let (x0, y0) = (tx * s, ty * s);
                assert!(
                    close(&p.xs(k, s), &xs[x0..x0 + s]),
                    "side {side} level {k} columns"
                );
                assert!(
                    close(&p.ys(k, s), &ys[y0..y0 + s]),
                    "side {side} level {k} rows"
                );
            }
        }
    }

    #[test]
    fn aligned_tiles_have_the_full_maps_mips() {
        let m = bricks(128, 96, 3);
        let all = tiles(&m);
        assert_eq!(all.len(), 4 * 3);
        let full = pyramid_cpu(Filter::Box, &m);
        let t = &all[5]; // tx = 1, ty = 1
        let tile_levels = pyramid_cpu(Filter::Box, t);
        for k in 1..=5 {
            let s = (TILE >> k) as usize;
            let (fw, x0, y0) = (full[k].width as usize, s, s);
            for i in 0..s * s {
                let j = (y0 + i / s) * fw + x0 + i % s;
                assert_eq!(
                    tile_levels[k].height_map[i], full[k].height_map[j],
                    "level {k} texel {i}"
                );
                assert_eq!(tile_levels[k].normal[i], full[k].normal[j]);
            }
        }
    }
}
