//! Height factor and normal details (docs/morph.md): the
//! normal a height map implies, the per-material factor that best explains
//! the normal map by it, and the detail map, the rest of the normal map
//! expressed relative to that height normal (reoriented normal mapping,
//! Barre-Brisebois & Hill 2012).

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::material::Material;

/// Candidates of the height factor fit.
pub const CANDIDATES: usize = 128;

/// Height gradient (dH/du, dH/dv) in uv units with v up the image (the GL
/// normal convention), by a wrapping Sobel filter scaled by the texel size.
pub fn height_gradient(height: &[f32], width: usize, rows: usize, x: usize, y: usize) -> Vec2 {
    let at = |dx: isize, dy: isize| {
        let (i, j) = (
            (x as isize + dx).rem_euclid(width as isize) as usize,
            (y as isize + dy).rem_euclid(rows as isize) as usize,
        );
        height[j * width + i]
    };
    let right = at(1, -1) + 2.0 * at(1, 0) + at(1, 1);
    let left = at(-1, -1) + 2.0 * at(-1, 0) + at(-1, 1);
    let below = at(-1, 1) + 2.0 * at(0, 1) + at(1, 1);
    let above = at(-1, -1) + 2.0 * at(0, -1) + at(1, -1);
    Vec2::new(
        (right - left) / 8.0 * width as f32,
        (above - below) / 8.0 * rows as f32,
    )
}

/// The normal of a height field with gradient `g` scaled by `factor`.
pub fn height_normal(g: Vec2, factor: f32) -> Vec3 {
    Vec3::new(-factor * g.x, -factor * g.y, 1.0).normalize()
}

/// R v, R the rotation about an axis in the tangent plane that takes +z to
/// the unit vector `n` (n.z > -1).
pub fn rotate_from_z(n: Vec3, v: Vec3) -> Vec3 {
    let s = 1.0 / (1.0 + n.z);
    let (xx, xy, yy) = (n.x * n.x * s, n.x * n.y * s, n.y * n.y * s);
    Vec3::new(
        (1.0 - xx) * v.x - xy * v.y + n.x * v.z,
        -xy * v.x + (1.0 - yy) * v.y + n.y * v.z,
        -n.x * v.x - n.y * v.y + n.z * v.z,
    )
}

/// R^-1 v: the rotation that takes `n` to +z.
pub fn rotate_to_z(n: Vec3, v: Vec3) -> Vec3 {
    rotate_from_z(Vec3::new(-n.x, -n.y, n.z), v)
}

/// Spherical interpolation of unit vectors (normalised lerp when they are
/// nearly parallel).
pub fn slerp(a: Vec3, b: Vec3, t: f32) -> Vec3 {
    let cos = a.dot(b).clamp(-1.0, 1.0);
    if cos > 0.9995 {
        return a.lerp(b, t).normalize_or(Vec3::Z);
    }
    let angle = cos.acos();
    let s = angle.sin();
    (a * ((1.0 - t) * angle).sin() / s + b * (t * angle).sin() / s).normalize_or(Vec3::Z)
}

fn gradients(m: &Material) -> Vec<Vec2> {
    let (w, h) = (m.width as usize, m.height as usize);
    (0..w * h)
        .into_par_iter()
        .map(|i| height_gradient(&m.height_map, w, h, i % w, i / w))
        .collect()
}

/// The height factor k minimising the sum over all texels of the angle
/// between the height normal and the normal map, over [`CANDIDATES`]
/// log-spaced candidates around the median gradient's scale (a ternary
/// search: the cost is convex in practice). 0 for a flat height map.
pub fn fit_height_factor(m: &Material) -> f32 {
    let grads = gradients(m);
    let mut mags: Vec<f32> = grads
        .iter()
        .map(|g| g.length())
        .filter(|&l| l > 0.0)
        .collect();
    if mags.len() < grads.len() / 100 + 1 {
        return 0.0;
    }
    let mid = mags.len() / 2;
    let median = *mags.select_nth_unstable_by(mid, f32::total_cmp).1;
    let candidate = |i: usize| 10f32.powf(-3.0 + 4.0 * i as f32 / (CANDIDATES - 1) as f32) / median;
    let cost = |i: usize| -> f64 {
        let k = candidate(i);
        grads
            .par_iter()
            .zip(&m.normal)
            .map(|(g, n)| {
                height_normal(*g, k)
                    .dot(Vec3::from(*n))
                    .clamp(-1.0, 1.0)
                    .acos() as f64
            })
            .sum()
    };
    let (mut lo, mut hi) = (0, CANDIDATES - 1);
    while hi - lo > 2 {
        let (a, b) = (lo + (hi - lo) / 3, hi - (hi - lo) / 3);
        if cost(a) <= cost(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    let best = (lo..=hi)
        .min_by(|&a, &b| cost(a).total_cmp(&cost(b)))
        .unwrap_or(lo);
    candidate(best)
}

/// The detail map: each normal rotated by the rotation that takes its
/// height normal (factor `k`) to +z.
pub fn detail_map(m: &Material, k: f32) -> Vec<Vec3> {
    gradients(m)
        .par_iter()
        .zip(&m.normal)
        .map(|(g, n)| rotate_to_z(height_normal(*g, k), Vec3::from(*n)).normalize_or(Vec3::Z))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::procedural::{generate, Pattern};

    #[test]
    fn rotations_take_z_to_n_and_back() {
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        assert!(rotate_from_z(n, Vec3::Z).distance(n) < 1e-6);
        assert!(rotate_to_z(n, n).distance(Vec3::Z) < 1e-6);
        let v = Vec3::new(-0.2, 0.1, 0.97).normalize();
        assert!(rotate_from_z(n, rotate_to_z(n, v)).distance(v) < 1e-6);
        assert!((rotate_from_z(n, v).length() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn a_normal_map_made_from_its_height_gives_back_the_factor_and_flat_details() {
        let mut m = generate(Pattern::Noise, 64, 64, 3);
        let k_true = 0.02;
        let (w, h) = (m.width as usize, m.height as usize);
        m.normal = (0..w * h)
            .map(|i| {
                height_normal(height_gradient(&m.height_map, w, h, i % w, i / w), k_true).to_array()
            })
            .collect();
        let k = fit_height_factor(&m);
        let step = 10f32.powf(4.0 / (CANDIDATES - 1) as f32);
        assert!(
            k / k_true < step && k_true / k < step,
            "fitted {k}, true {k_true}"
        );
        let details = detail_map(&m, k_true);
        assert!(details.iter().all(|d| d.distance(Vec3::Z) < 1e-4));
    }

    #[test]
    fn slerp_ends_and_middle() {
        let (a, b) = (
            Vec3::new(1.0, 0.0, 1.0).normalize(),
            Vec3::new(-1.0, 0.0, 1.0).normalize(),
        );
        assert!(slerp(a, b, 0.0).distance(a) < 1e-6 && slerp(a, b, 1.0).distance(b) < 1e-6);
        assert!(slerp(a, b, 0.5).distance(Vec3::Z) < 1e-6);
    }
}
