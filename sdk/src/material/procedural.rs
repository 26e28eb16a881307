//! Procedural, tileable materials with exact maps (seeded). The bundled
//! sample is made here (`matmip sample`), so a checkout runs offline.

use super::color::srgb_to_linear;
use super::load::unit;
use super::{EdgeMode, Material, RoughnessTensor};

/// A 32-bit integer hash (the "lowbias32" finaliser).
fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

fn hash3(a: i64, b: i64, seed: u32) -> f32 {
    let h = hash(hash(hash(a as u32 ^ seed) ^ (b as u32).wrapping_mul(0x9e37_79b9)) ^ seed.rotate_left(7));
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// Tileable value noise: lattice of `period` cells over [0, 1).
fn value_noise(u: f32, v: f32, period: i64, seed: u32) -> f32 {
    let (x, y) = (u * period as f32, v * period as f32);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let (i, j) = (x0 as i64, y0 as i64);
    let at = |a: i64, b: i64| hash3(a.rem_euclid(period), b.rem_euclid(period), seed);
    let top = at(i, j) + (at(i + 1, j) - at(i, j)) * sx;
    let bottom = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * sx;
    top + (bottom - top) * sy
}

/// Four octaves of tileable value noise in [0, 1).
fn fbm(u: f32, v: f32, period: i64, seed: u32) -> f32 {
    (0..4).map(|o| value_noise(u, v, period << o, seed.wrapping_add(o as u32)) / (1 << o) as f32).sum::<f32>() / 1.875
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Normals (GL convention) of a height map, `relief` texels of displacement
/// per unit of height, by central differences with `edge` at the border.
pub fn normals_from_height(width: u32, height: u32, h: &[f32], relief: f32, edge: EdgeMode) -> Vec<[f32; 3]> {
    let (w, hh) = (width as usize, height as usize);
    (0..w * hh)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let dx = (h[y * w + edge.neighbour(x, 1, w)] - h[y * w + edge.neighbour(x, -1, w)]) * 0.5 * relief;
            let drow = (h[edge.neighbour(y, 1, hh) * w + x] - h[edge.neighbour(y, -1, hh) * w + x]) * 0.5 * relief;
            // z = h(x, Y) with Y up the image: n = (-dh/dx, -dh/dY, 1), dh/dY = -dh/drow.
            unit([-dx, drow, 1.0])
        })
        .collect()
}

/// Bricks in running bond with bevelled edges, mortar grooves, per-brick
/// colour and roughness, and brushed-metal plates in some bricks. Tileable.
pub fn bricks(width: u32, height: u32, seed: u32) -> Material {
    let (columns, rows) = (4i64, 8i64);
    let n = width as usize * height as usize;
    let mut m = Material::constant(width, height, [0.0; 3], [0.0, 0.0, 1.0], RoughnessTensor::default(), 0.0, 0.0);
    let brick_px = width as f32 / columns as f32;
    for i in 0..n {
        let (x, y) = (i % width as usize, i / width as usize);
        let (u, v) = ((x as f32 + 0.5) / width as f32, (y as f32 + 0.5) / height as f32);
        let row_f = v * rows as f32;
        let row = row_f.floor() as i64;
        let shifted = u * columns as f32 + if row % 2 == 1 { 0.5 } else { 0.0 };
        let col = (shifted.floor() as i64).rem_euclid(columns);
        let (fu, fv) = (shifted.fract(), row_f.fract());
        // Distance to the brick's edge in texels.
        let edge = (fu.min(1.0 - fu) * brick_px).min(fv.min(1.0 - fv) * height as f32 / rows as f32);
        let mortar = 2.0;
        let inside = smoothstep(mortar, mortar + 4.0, edge);
        let grain = fbm(u, v, 16, seed);
        let pick = hash3(col, row, seed ^ 0xb51c);
        let metal = pick < 0.15;
        let brushed = value_noise(u * 0.125, v * 8.0, 64, seed ^ 0x77);
        let brick_h = 0.75 + 0.08 * (grain - 0.5) + 0.04 * hash3(col, row, seed ^ 3);
        let mortar_h = 0.2 + 0.1 * grain;
        m.height_map[i] = mortar_h + (brick_h - mortar_h) * inside;
        let (colour, roughness, metallic) = if metal {
            let shade = 0.8 + 0.2 * brushed;
            ([0.95 * shade, 0.78 * shade, 0.45 * shade], 0.22 + 0.2 * brushed, 1.0)
        } else {
            let tone = 0.85 + 0.3 * (pick - 0.5) + 0.2 * (grain - 0.5);
            ([0.62 * tone, 0.3 * tone, 0.2 * tone], 0.62 + 0.25 * grain, 0.0)
        };
        let mortar_colour = [0.55 + 0.1 * grain; 3];
        let mix = |a: f32, b: f32| b + (a - b) * inside;
        let srgb = [mix(colour[0], mortar_colour[0]), mix(colour[1], mortar_colour[1]), mix(colour[2], mortar_colour[2])];
        m.base_color[i] = srgb.map(srgb_to_linear);
        m.roughness[i] = RoughnessTensor::from_perceptual(mix(roughness, 0.92));
        m.metallic[i] = metallic * inside;
    }
    m.normal = normals_from_height(width, height, &m.height_map, 8.0 * width as f32 / 512.0, EdgeMode::Repeat);
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bricks_tile_and_are_seeded() {
        let (w, h) = (256, 192);
        let a = bricks(w as u32, h as u32, 7);
        assert_eq!(a, bricks(w as u32, h as u32, 7));
        assert_ne!(a, bricks(w as u32, h as u32, 8));
        // Tileable: the wrap-around step is no larger than the largest inner step.
        let step = |x0: usize, x1: usize, y: usize| (a.height_map[y * w + x0] - a.height_map[y * w + x1]).abs();
        let inner = (0..h).flat_map(|y| (0..w - 1).map(move |x| (x, y))).map(|(x, y)| step(x, x + 1, y)).fold(0.0, f32::max);
        let wrap = (0..h).map(|y| step(w - 1, 0, y)).fold(0.0, f32::max);
        assert!(wrap <= inner + 1e-6, "wrap {wrap} > inner {inner}");
        assert!(a.metallic.iter().any(|&m| m > 0.99) && a.metallic.iter().any(|&m| m == 0.0));
        assert!(a.normal.iter().all(|n| ((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-5));
    }
}
