//! Training tiles: `TILE x TILE` blocks aligned to the 32-texel grid of the
//! full map, so a tile's mip levels are exactly the full map's levels there.

use matmip::Material;

/// Side of a training tile: five levels (32 -> 1) of the cascade.
pub const TILE: u32 = 32;

/// The tile whose top-left texel is `(tx * TILE, ty * TILE)`.
pub fn tile(m: &Material, tx: u32, ty: u32) -> Material {
    crop(m, tx * TILE, ty * TILE, TILE, TILE)
}

/// The `w x h` texels of `m` from `(x0, y0)` (inside the map).
pub fn crop(m: &Material, x0: u32, y0: u32, w: u32, h: u32) -> Material {
    let index = |i: usize| (y0 as usize + i / w as usize) * m.width as usize + x0 as usize + i % w as usize;
    let n = w as usize * h as usize;
    Material {
        width: w,
        height: h,
        base_color: (0..n).map(|i| m.base_color[index(i)]).collect(),
        normal: (0..n).map(|i| m.normal[index(i)]).collect(),
        roughness: (0..n).map(|i| m.roughness[index(i)]).collect(),
        metallic: (0..n).map(|i| m.metallic[index(i)]).collect(),
        height_map: (0..n).map(|i| m.height_map[index(i)]).collect(),
    }
}

/// Every whole aligned tile of `m`, row by row (a partial last row or
/// column of tiles is left out).
pub fn tiles(m: &Material) -> Vec<Material> {
    let (cols, rows) = (m.width / TILE, m.height / TILE);
    (0..rows).flat_map(|ty| (0..cols).map(move |tx| (tx, ty))).map(|(tx, ty)| tile(m, tx, ty)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use matmip::material::procedural::bricks;
    use matmip::mip::{pyramid_cpu, Filter};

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
                assert_eq!(tile_levels[k].height_map[i], full[k].height_map[j], "level {k} texel {i}");
                assert_eq!(tile_levels[k].normal[i], full[k].normal[j]);
            }
        }
    }
}
