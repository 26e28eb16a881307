//! CPU reference of the mip chain (rayon over rows): encode level 0, average
//! the planes over each footprint, decode every level.

use rayon::prelude::*;

use super::encoding::{decode, encode, Texel};
use super::planes::{pack_into, unpack_plane, PLANES};
use super::{footprint, Filter};
use crate::material::{level_sizes, next_level_size, Material};

/// Three planes of `width * height` texels.
pub type Planes = [Vec<[f32; 4]>; 3];

/// The next level of `src` (`width x height`): the footprint mean of every
/// plane; with `renormalise` (the box filter), plane 1's xyz is made unit.
pub fn downsample_cpu(src: &Planes, width: u32, height: u32, renormalise: bool) -> Planes {
    let (w, h) = next_level_size(width, height);
    let rows: Vec<Vec<Texel>> = (0..h)
        .into_par_iter()
        .map(|y| {
            let (y0, y1) = footprint(y, height, h);
            (0..w)
                .map(|x| {
                    let (x0, x1) = footprint(x, width, w);
                    let mut t = [[0.0f32; 4]; 3];
                    for sy in y0..y1 {
                        for sx in x0..x1 {
                            let i = (sy * width + sx) as usize;
                            for p in 0..3 {
                                for k in 0..4 {
                                    t[p][k] += src[p][i][k];
                                }
                            }
                        }
                    }
                    let inv = 1.0 / ((x1 - x0) * (y1 - y0)) as f32;
                    t = t.map(|v| v.map(|c| c * inv));
                    if renormalise {
                        let n = t[1];
                        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                        t[1] = if len > 1e-12 { [n[0] / len, n[1] / len, n[2] / len, n[3]] } else { [0.0, 0.0, 1.0, n[3]] };
                    }
                    t
                })
                .collect()
        })
        .collect();
    let mut out: Planes = [vec![], vec![], vec![]];
    for row in rows {
        for t in row {
            for p in 0..3 {
                out[p].push(t[p]);
            }
        }
    }
    out
}

fn map_texels(planes: &Planes, f: impl Fn(Texel) -> Texel + Sync) -> Planes {
    let texels: Vec<Texel> = (0..planes[0].len()).into_par_iter().map(|i| f([planes[0][i], planes[1][i], planes[2][i]])).collect();
    [texels.iter().map(|t| t[0]).collect(), texels.iter().map(|t| t[1]).collect(), texels.iter().map(|t| t[2]).collect()]
}

fn to_planes(m: &Material) -> Planes {
    let n = m.texels();
    let (mut s, mut nn, mut t) = (vec![[0.0; 4]; n], vec![[0.0; 4]; n], vec![[0.0; 4]; n]);
    pack_into(m, &mut s, &mut nn, &mut t);
    [s, nn, t]
}

fn to_material(width: u32, height: u32, planes: &Planes) -> Material {
    let mut m = Material { width, height, base_color: vec![], normal: vec![], roughness: vec![], metallic: vec![], height_map: vec![] };
    for (p, plane) in PLANES.into_iter().enumerate() {
        unpack_plane(&mut m, plane, &planes[p]);
    }
    m
}

/// The whole chain of `level0` by `filter`, down to 1x1, level 0 included.
pub fn pyramid_cpu(filter: Filter, level0: &Material) -> Vec<Material> {
    let sizes = level_sizes(level0.width, level0.height);
    let mut encoded = map_texels(&to_planes(level0), |t| encode(filter, t));
    let mut levels = vec![level0.clone()];
    for k in 1..sizes.len() {
        let (w, h) = sizes[k - 1];
        encoded = downsample_cpu(&encoded, w, h, filter == Filter::Box);
        let (w, h) = sizes[k];
        levels.push(to_material(w, h, &map_texels(&encoded, |t| decode(filter, t))));
    }
    levels
}
