//! Procedural, tileable materials with exact maps (seeded): bricks, tiles,
//! grooves, brushed and scratched metal, weave, cellular, noise, and a
//! scan-like family (rock, gravel, pebbles: multi-octave relief down to the
//! texel with strong slopes, roughness following the height). The bundled
//! sample is made here (`matmip sample`), so a checkout runs offline.

use super::color::srgb_to_linear;
use super::unit;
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
    let h = hash(
        hash(hash(a as u32 ^ seed) ^ (b as u32).wrapping_mul(0x9e37_79b9)) ^ seed.rotate_left(7),
    );
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// Tileable value noise: lattice of `period` cells over [0, 1).
fn value_noise(u: f32, v: f32, period: i64, seed: u32) -> f32 {
    stretched_noise(u, v, period, period, seed)
}

/// Tileable value noise with `px` cells along u and `py` along v (streaks
/// along u when px < py).
fn stretched_noise(u: f32, v: f32, px: i64, py: i64, seed: u32) -> f32 {
    let (x, y) = (u * px as f32, v * py as f32);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let (i, j) = (x0 as i64, y0 as i64);
    let at = |a: i64, b: i64| hash3(a.rem_euclid(px), b.rem_euclid(py), seed);
    let top = at(i, j) + (at(i + 1, j) - at(i, j)) * sx;
    let bottom = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * sx;
    top + (bottom - top) * sy
}

/// Four octaves of tileable value noise in [0, 1).
fn fbm(u: f32, v: f32, period: i64, seed: u32) -> f32 {
    octaves(u, v, period, 4, seed)
}

/// `count` octaves of tileable value noise from `period` cells, amplitudes
/// halving, normalised to [0, 1).
fn octaves(u: f32, v: f32, period: i64, count: u32, seed: u32) -> f32 {
    let sum: f32 = (0..count)
        .map(|o| value_noise(u, v, period << o, seed.wrapping_add(o)) / (1 << o) as f32)
        .sum();
    sum / (2.0 - 1.0 / (1 << (count - 1)) as f32)
}

/// Ridged octaves: sharp crests where the noise crosses its middle.
fn ridged(u: f32, v: f32, period: i64, count: u32, seed: u32) -> f32 {
    1.0 - (2.0 * octaves(u, v, period, count, seed) - 1.0).abs()
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Normals (GL convention) of a height map, `relief` texels of displacement
/// per unit of height, by central differences with `edge` at the border.
pub fn normals_from_height(
    width: u32,
    height: u32,
    h: &[f32],
    relief: f32,
    edge: EdgeMode,
) -> Vec<[f32; 3]> {
    let (w, hh) = (width as usize, height as usize);
    (0..w * hh)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let dx = (h[y * w + edge.neighbour(x, 1, w)] - h[y * w + edge.neighbour(x, -1, w)])
                * 0.5
                * relief;
            let drow = (h[edge.neighbour(y, 1, hh) * w + x] - h[edge.neighbour(y, -1, hh) * w + x])
                * 0.5
                * relief;
            // z = h(x, Y) with Y up the image: n = (-dh/dx, -dh/dY, 1), dh/dY = -dh/drow.
            unit([-dx, drow, 1.0])
        })
        .collect()
}

/// Bricks in running bond with bevelled edges, mortar grooves, per-brick
/// color and roughness, and brushed-metal plates in some bricks. Tileable.
pub fn bricks(width: u32, height: u32, seed: u32) -> Material {
    generate(Pattern::Bricks, width, height, seed)
}

/// One texel of [`bricks`]: the bevel and mortar are sized in texels.
fn brick_texel(u: f32, v: f32, width: u32, height: u32, seed: u32) -> FieldTexel {
    let (columns, rows) = (4i64, 8i64);
    let row_f = v * rows as f32;
    let row = row_f.floor() as i64;
    let shifted = u * columns as f32 + if row % 2 == 1 { 0.5 } else { 0.0 };
    let col = (shifted.floor() as i64).rem_euclid(columns);
    let (fu, fv) = (shifted.fract(), row_f.fract());
    // Distance to the brick's edge in texels.
    let edge = (fu.min(1.0 - fu) * width as f32 / columns as f32)
        .min(fv.min(1.0 - fv) * height as f32 / rows as f32);
    let mortar = 2.0;
    let inside = smoothstep(mortar, mortar + 4.0, edge);
    let grain = fbm(u, v, 16, seed);
    let pick = hash3(col, row, seed ^ 0xb51c);
    let metal = pick < 0.15;
    let brushed = stretched_noise(u, v, 8, 512, seed ^ 0x77);
    let brick_h = 0.75 + 0.08 * (grain - 0.5) + 0.04 * hash3(col, row, seed ^ 3);
    let mortar_h = 0.2 + 0.1 * grain;
    let (color, roughness, metallic) = if metal {
        let shade = 0.8 + 0.2 * brushed;
        (
            [0.95 * shade, 0.78 * shade, 0.45 * shade],
            0.22 + 0.2 * brushed,
            1.0,
        )
    } else {
        let tone = 0.85 + 0.3 * (pick - 0.5) + 0.2 * (grain - 0.5);
        (
            [0.62 * tone, 0.3 * tone, 0.2 * tone],
            0.62 + 0.25 * grain,
            0.0,
        )
    };
    let mortar_color = [0.55 + 0.1 * grain; 3];
    let mix = |a: f32, b: f32| b + (a - b) * inside;
    let srgb = [
        mix(color[0], mortar_color[0]),
        mix(color[1], mortar_color[1]),
        mix(color[2], mortar_color[2]),
    ];
    (
        mortar_h + (brick_h - mortar_h) * inside,
        srgb,
        iso(mix(roughness, 0.92)),
        metallic * inside,
    )
}

/// The procedural patterns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Pattern {
    Bricks,
    Tiles,
    Grooves,
    BrushedMetal,
    ScratchedMetal,
    Weave,
    Cellular,
    Noise,
    /// Scan-like: fractured rock with ridged multi-octave relief and cracks.
    Rock,
    /// Scan-like: fine gravel, many small stones in grit.
    Gravel,
    /// Scan-like: rounded pebbles of mixed sizes half sunk in gravel.
    Pebbles,
}

impl Pattern {
    /// Every pattern.
    pub const ALL: [Pattern; 11] = [
        Pattern::Bricks,
        Pattern::Tiles,
        Pattern::Grooves,
        Pattern::BrushedMetal,
        Pattern::ScratchedMetal,
        Pattern::Weave,
        Pattern::Cellular,
        Pattern::Noise,
        Pattern::Rock,
        Pattern::Gravel,
        Pattern::Pebbles,
    ];

    /// The scan-like family: what photographed ground and stone look like.
    pub const SCAN_LIKE: [Pattern; 3] = [Pattern::Rock, Pattern::Gravel, Pattern::Pebbles];

    /// The name the CLI takes.
    pub fn name(self) -> &'static str {
        match self {
            Pattern::Bricks => "bricks",
            Pattern::Tiles => "tiles",
            Pattern::Grooves => "grooves",
            Pattern::BrushedMetal => "brushed-metal",
            Pattern::ScratchedMetal => "scratched-metal",
            Pattern::Weave => "weave",
            Pattern::Cellular => "cellular",
            Pattern::Noise => "noise",
            Pattern::Rock => "rock",
            Pattern::Gravel => "gravel",
            Pattern::Pebbles => "pebbles",
        }
    }

    /// The pattern called `name`.
    pub fn from_name(name: &str) -> Option<Pattern> {
        Pattern::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// A `width x height` material of `pattern` from `seed`.
pub fn generate(pattern: Pattern, width: u32, height: u32, seed: u32) -> Material {
    from_field(
        width,
        height,
        |u, v| texel(pattern, u, v, width, height, seed),
        relief(pattern) * width as f32 / 512.0,
    )
}

/// Texels of displacement per unit of height at 512 texels.
fn relief(pattern: Pattern) -> f32 {
    match pattern {
        Pattern::Grooves => 24.0,
        Pattern::BrushedMetal | Pattern::ScratchedMetal => 6.0,
        Pattern::Bricks => 8.0,
        Pattern::Rock | Pattern::Pebbles => 20.0,
        Pattern::Gravel => 14.0,
        _ => 10.0,
    }
}

/// One texel of a pattern: (height, sRGB color, roughness tensor, metallic).
type FieldTexel = (f32, [f32; 3], RoughnessTensor, f32);

fn from_field(
    width: u32,
    height: u32,
    f: impl Fn(f32, f32) -> FieldTexel,
    relief: f32,
) -> Material {
    let mut m = Material::constant(
        width,
        height,
        [0.0; 3],
        [0.0, 0.0, 1.0],
        RoughnessTensor::default(),
        0.0,
        0.0,
    );
    for i in 0..m.texels() {
        let (x, y) = (i % width as usize, i / width as usize);
        let (h, color, roughness, metallic) = f(
            (x as f32 + 0.5) / width as f32,
            (y as f32 + 0.5) / height as f32,
        );
        m.height_map[i] = h.clamp(0.0, 1.0);
        m.base_color[i] = color.map(srgb_to_linear);
        m.roughness[i] = roughness;
        m.metallic[i] = metallic;
    }
    m.normal = normals_from_height(width, height, &m.height_map, relief, EdgeMode::Repeat);
    m
}

/// Distances to the nearest and second-nearest feature points of a tileable
/// Worley lattice of `cells` per side.
fn worley(u: f32, v: f32, cells: i64, seed: u32) -> (f32, f32) {
    let (x, y) = (u * cells as f32, v * cells as f32);
    let (cx, cy) = (x.floor() as i64, y.floor() as i64);
    let mut best = (f32::MAX, f32::MAX);
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (i, j) = (cx + dx, cy + dy);
            let (wi, wj) = (i.rem_euclid(cells), j.rem_euclid(cells));
            let px = i as f32 + hash3(wi, wj, seed);
            let py = j as f32 + hash3(wi, wj, seed ^ 0x5bd1);
            let d = ((px - x).powi(2) + (py - y).powi(2)).sqrt();
            if d < best.0 {
                best = (d, best.0);
            } else if d < best.1 {
                best.1 = d;
            }
        }
    }
    best
}

fn iso(r: f32) -> RoughnessTensor {
    RoughnessTensor::from_perceptual(r)
}

fn texel(pattern: Pattern, u: f32, v: f32, width: u32, height: u32, seed: u32) -> FieldTexel {
    let grain = fbm(u, v, 8, seed);
    match pattern {
        Pattern::Bricks => brick_texel(u, v, width, height, seed),
        Pattern::Tiles => tiles_texel(u, v, seed, grain),
        Pattern::Grooves => grooves_texel(v, grain),
        Pattern::BrushedMetal => brushed_metal_texel(u, v, seed),
        Pattern::ScratchedMetal => scratched_metal_texel(u, v, seed),
        Pattern::Weave => weave_texel(u, v, grain),
        Pattern::Cellular => cellular_texel(u, v, seed, grain),
        Pattern::Noise => noise_texel(u, v, seed, grain),
        Pattern::Rock => rock_texel(u, v, seed, grain),
        Pattern::Gravel => gravel_texel(u, v, seed),
        Pattern::Pebbles => pebbles_texel(u, v, seed),
    }
}

/// 6 x 6 glazed tiles, each a slightly tilted plane, in grout.
fn tiles_texel(u: f32, v: f32, seed: u32, grain: f32) -> FieldTexel {
    let n = 6.0;
    let (tx, ty) = ((u * n).floor() as i64, (v * n).floor() as i64);
    let (fu, fv) = ((u * n).fract(), (v * n).fract());
    let edge = fu.min(1.0 - fu).min(fv.min(1.0 - fv));
    let inside = smoothstep(0.03, 0.06, edge);
    let tilt =
        (hash3(tx, ty, seed) - 0.5) * (fu - 0.5) + (hash3(tx, ty, seed ^ 9) - 0.5) * (fv - 0.5);
    let h = 0.3 + inside * (0.4 + 0.15 * tilt + 0.01 * grain);
    let hue = hash3(tx, ty, seed ^ 77);
    let glaze = [0.2 + 0.5 * hue, 0.45, 0.7 - 0.4 * hue];
    let color = glaze.map(|c| 0.75 * (1.0 - inside) + c * inside);
    (h, color, iso(0.8 - 0.62 * inside), 0.0)
}

/// Machined V-grooves along x, a metal surface.
fn grooves_texel(v: f32, grain: f32) -> FieldTexel {
    let period = 32.0;
    let t = (v * period).fract();
    let h = 0.5 + 0.4 * (2.0 * (t - 0.5).abs() - 0.5) + 0.02 * grain;
    (h, [0.9, 0.9, 0.92], iso(0.25 + 0.1 * grain), 1.0)
}

/// Fine streaks along x, anisotropic roughness along the brushing.
fn brushed_metal_texel(u: f32, v: f32, seed: u32) -> FieldTexel {
    let streak =
        stretched_noise(u, v, 8, 512, seed) * 0.6 + stretched_noise(u, v, 32, 1024, seed ^ 1) * 0.4;
    let roughness = crate::brdf::tensor::from_directional(0.45 + 0.1 * streak, 0.18, 0.0);
    (
        0.5 + 0.3 * (streak - 0.5),
        [0.91, 0.92, 0.92],
        roughness,
        1.0,
    )
}

/// Polished metal with random straight scratches (tileable: slopes of integer periods).
fn scratched_metal_texel(u: f32, v: f32, seed: u32) -> FieldTexel {
    let mut h: f32 = 0.8;
    for k in 0..40i64 {
        let (a, b) = (
            (hash3(k, 1, seed) * 5.0).floor() - 2.0,
            (hash3(k, 2, seed) * 5.0).floor() - 2.0,
        );
        let (a, b) = if a == 0.0 && b == 0.0 {
            (1.0, 0.0)
        } else {
            (a, b)
        };
        let phase = (a * u + b * v + hash3(k, 3, seed)).rem_euclid(1.0);
        let width = 0.004 + 0.01 * hash3(k, 4, seed);
        let d = phase.min(1.0 - phase) / (a.abs() + b.abs());
        h -= 0.25 * (1.0 - smoothstep(0.0, width, d));
    }
    let rough = 0.15 + 0.5 * (0.8 - h).max(0.0);
    (h, [0.95, 0.64, 0.54], iso(rough), 1.0)
}

/// Plain weave: warp and weft threads passing over and under.
fn weave_texel(u: f32, v: f32, grain: f32) -> FieldTexel {
    use std::f32::consts::TAU;
    let n = 16.0;
    let (x, y) = (u * n, v * n);
    let (cx, cy) = (x.floor() as i64, y.floor() as i64);
    let warp_on_top = (cx + cy) % 2 == 0;
    let warp = 0.5 + 0.5 * (TAU * (x - 0.25)).cos().max(0.0);
    let weft = 0.5 + 0.5 * (TAU * (y - 0.25)).cos().max(0.0);
    let (top, bottom) = if warp_on_top {
        (warp, weft)
    } else {
        (weft, warp)
    };
    let h = 0.25 + 0.5 * top.max(0.6 * bottom) + 0.03 * grain;
    let color = if warp_on_top {
        [0.55, 0.12, 0.1]
    } else {
        [0.85, 0.8, 0.65]
    };
    (h, color, iso(0.7 + 0.15 * grain), 0.0)
}

/// Stone cells with cracks between them.
fn cellular_texel(u: f32, v: f32, seed: u32, grain: f32) -> FieldTexel {
    let (f1, f2) = worley(u, v, 10, seed);
    let crack = smoothstep(0.0, 0.08, f2 - f1);
    let h = 0.2 + 0.6 * crack * (1.0 - 0.4 * f1) + 0.05 * grain;
    let tone = 0.45 + 0.2 * grain;
    (
        h,
        [tone, tone * 0.95, tone * 0.85],
        iso(0.55 + 0.3 * (1.0 - crack)),
        0.0,
    )
}

/// fBm relief and roughness, with patches of metal.
fn noise_texel(u: f32, v: f32, seed: u32, grain: f32) -> FieldTexel {
    let h = fbm(u, v, 6, seed ^ 21);
    let r = 0.2 + 0.7 * fbm(u, v, 4, seed ^ 5);
    (
        h,
        [0.3 + 0.4 * grain, 0.35, 0.4 - 0.2 * grain],
        iso(r),
        (fbm(u, v, 3, seed ^ 8) > 0.6) as u32 as f32,
    )
}

/// Ridged relief from 4 cells down to the texel, cut by cracks;
/// crests are worn smoother, hollows and cracks dusty and rough.
fn rock_texel(u: f32, v: f32, seed: u32, grain: f32) -> FieldTexel {
    let relief = 0.65 * ridged(u, v, 4, 7, seed ^ 31) + 0.35 * octaves(u, v, 16, 5, seed ^ 32);
    let (f1, f2) = worley(u, v, 6, seed ^ 33);
    let crack = 1.0 - smoothstep(0.0, 0.04, f2 - f1);
    let h = (0.15 + 0.8 * relief - 0.45 * crack).clamp(0.0, 1.0);
    let tone = 0.3 + 0.35 * h + 0.1 * grain;
    let r = (0.9 - 0.55 * h + 0.1 * grain).clamp(0.2, 1.0);
    (h, [tone * 1.05, tone, tone * 0.9], iso(r), 0.0)
}

/// Stones a few texels wide (48 cells at 256^2) over finer grit.
fn gravel_texel(u: f32, v: f32, seed: u32) -> FieldTexel {
    let (f1, f2) = worley(u, v, 48, seed ^ 41);
    let stone = smoothstep(0.0, 0.25, f2 - f1) * (1.0 - f1 * f1).max(0.0).sqrt();
    let grit = octaves(u, v, 64, 3, seed ^ 42);
    let h = 0.2 + 0.6 * stone + 0.2 * grit;
    let (cx, cy) = ((u * 48.0).floor() as i64, (v * 48.0).floor() as i64);
    let tint = hash3(cx, cy, seed ^ 43);
    let tone = 0.35 + 0.3 * tint * stone + 0.1 * grit;
    let r = 0.85 - 0.4 * stone * tint;
    (h, [tone, tone * 0.92, tone * 0.82], iso(r), 0.0)
}

/// Rounded pebbles (7 cells) with ridged wear, half sunk in gravel.
fn pebbles_texel(u: f32, v: f32, seed: u32) -> FieldTexel {
    let (f1, f2) = worley(u, v, 7, seed ^ 51);
    let dome = smoothstep(0.0, 0.2, f2 - f1) * (1.0 - (1.6 * f1).powi(2)).max(0.0).sqrt();
    let wear = ridged(u, v, 32, 4, seed ^ 52);
    let (g1, g2) = worley(u, v, 64, seed ^ 53);
    let gravel = smoothstep(0.0, 0.3, g2 - g1) * (1.0 - g1);
    let h = (0.15 + 0.7 * dome + 0.05 * wear * dome + 0.15 * gravel * (1.0 - dome)).clamp(0.0, 1.0);
    let tone = 0.3 + 0.4 * dome + 0.05 * wear;
    let r = (0.8 - 0.5 * dome + 0.1 * wear).clamp(0.15, 1.0);
    (h, [tone * 0.95, tone * 0.93, tone], iso(r), 0.0)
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
        let step = |x0: usize, x1: usize, y: usize| {
            (a.height_map[y * w + x0] - a.height_map[y * w + x1]).abs()
        };
        let inner = (0..h)
            .flat_map(|y| (0..w - 1).map(move |x| (x, y)))
            .map(|(x, y)| step(x, x + 1, y))
            .fold(0.0, f32::max);
        let wrap = (0..h).map(|y| step(w - 1, 0, y)).fold(0.0, f32::max);
        assert!(wrap <= inner + 1e-6, "wrap {wrap} > inner {inner}");
        assert!(a.metallic.iter().any(|&m| m > 0.99) && a.metallic.contains(&0.0));
        assert!(a
            .normal
            .iter()
            .all(|n| ((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-5));
    }

    #[test]
    fn every_pattern_tiles_and_has_valid_maps() {
        for p in Pattern::ALL {
            let (w, h) = (128usize, 96usize);
            let m = generate(p, w as u32, h as u32, 3);
            assert_eq!(Pattern::from_name(p.name()), Some(p));
            assert!(
                m.height_map.iter().all(|v| (0.0..=1.0).contains(v)),
                "{p:?}"
            );
            assert!(
                m.roughness
                    .iter()
                    .all(|t| t.a >= crate::material::ALPHA_EPS - 1e-7
                        && t.a <= 1.0
                        && t.a * t.b >= t.c * t.c),
                "{p:?}"
            );
            let spread = m
                .height_map
                .iter()
                .fold((1.0f32, 0.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            assert!(spread.1 - spread.0 > 0.05, "{p:?} has relief");
            let step = |a: usize, b: usize| (m.height_map[a] - m.height_map[b]).abs();
            let inner = (0..h)
                .flat_map(|y| (0..w - 1).map(move |x| (x, y)))
                .map(|(x, y)| step(y * w + x, y * w + x + 1))
                .fold(0.0, f32::max);
            let wrap = (0..h)
                .map(|y| step(y * w + w - 1, y * w))
                .fold(0.0, f32::max);
            assert!(
                wrap <= 1.05 * inner + 1e-5,
                "{p:?}: wrap {wrap} > inner {inner}"
            );
        }
    }
}
