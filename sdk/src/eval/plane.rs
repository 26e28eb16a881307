//! Where the texels of each level sit on the material plane, and the level-0
//! footprint each level-k texel covers (composed through the odd-size rule).

use glam::Vec3;

use crate::material::Material;
use crate::mip::footprint;

/// Per-axis level-0 ranges `[first, end)` of every texel of level `k`.
pub fn composed_footprints(n0: u32, k: usize) -> Vec<(u32, u32)> {
    let mut ranges: Vec<(u32, u32)> = (0..n0).map(|i| (i, i + 1)).collect();
    for _ in 0..k {
        let n = ranges.len() as u32;
        let next = (n / 2).max(1);
        ranges = (0..next)
            .map(|i| {
                let (a, b) = footprint(i, n, next);
                (ranges[a as usize].0, ranges[b as usize - 1].1)
            })
            .collect();
    }
    ranges
}

/// The plane: level 0 has square texels, its longer side spans [-1, 1];
/// +x to the right, +y up the image, z = 0.01 (h - 0.5).
#[derive(Clone, Debug)]
pub struct Plane {
    pub width0: u32,
    pub height0: u32,
}

impl Plane {
    /// The plane of a material's level 0.
    pub fn of(level0: &Material) -> Plane {
        Plane {
            width0: level0.width,
            height0: level0.height,
        }
    }

    fn scale(&self) -> f32 {
        2.0 / self.width0.max(self.height0) as f32
    }

    /// x coordinate of each column of a level whose columns cover `ranges`.
    pub fn xs(&self, ranges: &[(u32, u32)]) -> Vec<f32> {
        let s = self.scale();
        ranges
            .iter()
            .map(|&(a, b)| s * (0.5 * (a + b) as f32 - 0.5 * self.width0 as f32))
            .collect()
    }

    /// y coordinate of each row of a level whose rows cover `ranges`.
    pub fn ys(&self, ranges: &[(u32, u32)]) -> Vec<f32> {
        let s = self.scale();
        ranges
            .iter()
            .map(|&(a, b)| s * (0.5 * self.height0 as f32 - 0.5 * (a + b) as f32))
            .collect()
    }

    /// Position of texel `(x, y)` of a level with column and row coordinates `xs`, `ys`.
    pub fn position(xs: &[f32], ys: &[f32], level: &Material, x: usize, y: usize) -> Vec3 {
        Vec3::new(
            xs[x],
            ys[y],
            crate::material::displacement(level.height_map[y * level.width as usize + x]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn composed_footprints_tile_level_zero() {
        for n0 in [1u32, 5, 7, 32, 33, 100] {
            for k in 0..6 {
                let r = composed_footprints(n0, k);
                assert_eq!(r[0].0, 0);
                assert_eq!(r[r.len() - 1].1, n0);
                assert!(
                    r.windows(2).all(|w| w[0].1 == w[1].0),
                    "n0 {n0} k {k}: {r:?}"
                );
            }
        }
        assert_eq!(composed_footprints(32, 2)[3], (12, 16));
        assert_eq!(composed_footprints(5, 1), vec![(0, 2), (2, 5)]);
    }

    #[test]
    fn even_levels_have_the_usual_texel_centres() {
        let p = Plane {
            width0: 8,
            height0: 8,
        };
        let xs = p.xs(&composed_footprints(8, 1));
        let expected: Vec<f32> = (0..4).map(|j| (2 * j + 1) as f32 / 4.0 - 1.0).collect();
        assert_eq!(xs, expected);
        assert_eq!(p.ys(&composed_footprints(8, 0))[0], 1.0 - 1.0 / 8.0);
    }
}
