//! CPU reference of the box filter (rayon over rows).

use rayon::prelude::*;

use super::footprint;
use crate::material::{level_sizes, next_level_size, Material, RoughnessTensor};

/// The next level of `src` by the box filter.
pub fn box_downsample_cpu(src: &Material) -> Material {
    let (w, h) = next_level_size(src.width, src.height);
    let rows: Vec<Material> = (0..h).into_par_iter().map(|y| box_row(src, y, w, h)).collect();
    let mut out = Material::constant(w, h, [0.0; 3], [0.0; 3], RoughnessTensor::default(), 0.0, 0.0);
    for (y, row) in rows.into_iter().enumerate() {
        let at = y * w as usize..(y + 1) * w as usize;
        out.base_color[at.clone()].copy_from_slice(&row.base_color);
        out.normal[at.clone()].copy_from_slice(&row.normal);
        out.roughness[at.clone()].copy_from_slice(&row.roughness);
        out.metallic[at.clone()].copy_from_slice(&row.metallic);
        out.height_map[at].copy_from_slice(&row.height_map);
    }
    out
}

/// One output row, as a 1-row material.
fn box_row(src: &Material, y: u32, w: u32, h: u32) -> Material {
    let mut row = Material::constant(w, 1, [0.0; 3], [0.0; 3], RoughnessTensor::default(), 0.0, 0.0);
    let (y0, y1) = footprint(y, src.height, h);
    for x in 0..w {
        let (x0, x1) = footprint(x, src.width, w);
        let (mut c, mut n, mut s) = ([0.0f32; 3], [0.0f32; 3], [0.0f32; 3]);
        let (mut m, mut hh) = (0.0f32, 0.0f32);
        for sy in y0..y1 {
            for sx in x0..x1 {
                let i = (sy * src.width + sx) as usize;
                for k in 0..3 {
                    c[k] += src.base_color[i][k];
                    n[k] += src.normal[i][k];
                }
                let t = src.roughness[i];
                s[0] += t.a;
                s[1] += t.b;
                s[2] += t.c;
                m += src.metallic[i];
                hh += src.height_map[i];
            }
        }
        let inv = 1.0 / ((x1 - x0) * (y1 - y0)) as f32;
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let xi = x as usize;
        row.base_color[xi] = c.map(|v| v * inv);
        row.normal[xi] = if len > 1e-12 { n.map(|v| v / len) } else { [0.0, 0.0, 1.0] };
        row.roughness[xi] = RoughnessTensor { a: s[0] * inv, b: s[1] * inv, c: s[2] * inv };
        row.metallic[xi] = m * inv;
        row.height_map[xi] = hh * inv;
    }
    row
}

/// The whole box chain of `level0` down to 1x1, level 0 included.
pub fn box_pyramid_cpu(level0: &Material) -> Vec<Material> {
    let count = level_sizes(level0.width, level0.height).len();
    let mut levels = vec![level0.clone()];
    for _ in 1..count {
        let next = box_downsample_cpu(levels.last().unwrap_or(level0));
        levels.push(next);
    }
    levels
}
