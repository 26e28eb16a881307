//! The orthographic evaluation protocol (docs/evaluation.md):
//! point lights and directional views over the material plane.
//!
//! Evaluation set (fixed, and different from the training set of 32 x 32
//! directions): 8 lights on the hemisphere of radius 1.5, uniform in solid
//! angle at the Hammersley points ((i + 0.5) / 8, radical inverse base 2 of i);
//! 8 views, cosine-weighted at the Hammersley points ((i + 0.5) / 8, radical
//! inverse base 3 of i); all 64 light-view pairs, plus the head-on light
//! (0, 0, 1.5) seen from +z. Directions with z < 0.1 are pushed up
//! (z <- sqrt z, renormalised). Light intensity 5.

use glam::Vec3;

use crate::brdf::PointLight;

/// One light-view pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    pub light: PointLight,
    /// Unit direction towards the viewer.
    pub view: Vec3,
}

/// Radical inverse of `i` in `base`.
pub fn radical_inverse(mut i: u32, base: u32) -> f32 {
    let (mut inv, mut f) = (0.0f64, 1.0f64 / base as f64);
    while i > 0 {
        inv += (i % base) as f64 * f;
        i /= base;
        f /= base as f64;
    }
    inv as f32
}

/// z < 0.1 becomes sqrt(z), keeping the azimuth.
fn push_up(d: Vec3) -> Vec3 {
    if d.z >= 0.1 {
        return d;
    }
    let z = d.z.max(0.0).sqrt();
    let r = (1.0 - z * z).sqrt();
    let xy = glam::Vec2::new(d.x, d.y).normalize_or(glam::Vec2::X) * r;
    Vec3::new(xy.x, xy.y, z)
}

/// Direction uniform in solid angle on the upper hemisphere from (u1, u2).
pub fn uniform_hemisphere(u1: f32, u2: f32) -> Vec3 {
    let z = u1;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * u2;
    push_up(Vec3::new(r * phi.cos(), r * phi.sin(), z))
}

/// Cosine-weighted direction on the upper hemisphere from (u1, u2).
pub fn cosine_hemisphere(u1: f32, u2: f32) -> Vec3 {
    let r = u1.sqrt();
    let phi = 2.0 * std::f32::consts::PI * u2;
    push_up(Vec3::new(
        r * phi.cos(),
        r * phi.sin(),
        (1.0 - u1).max(0.0).sqrt(),
    ))
}

/// Radius of the light positions.
pub const LIGHT_RADIUS: f32 = 1.5;
/// Intensity of the evaluation lights.
pub const EVAL_INTENSITY: f32 = 5.0;

/// The 65 configurations of the evaluation set, head-on last.
pub fn evaluation_configs() -> Vec<Config> {
    let n = 8;
    let lights: Vec<PointLight> = (0..n)
        .map(|i| PointLight {
            position: uniform_hemisphere((i as f32 + 0.5) / n as f32, radical_inverse(i, 2))
                * LIGHT_RADIUS,
            intensity: EVAL_INTENSITY,
        })
        .collect();
    let views: Vec<Vec3> = (0..n)
        .map(|i| cosine_hemisphere((i as f32 + 0.5) / n as f32, radical_inverse(i, 3)))
        .collect();
    let mut configs: Vec<Config> = lights
        .iter()
        .flat_map(|&light| views.iter().map(move |&view| Config { light, view }))
        .collect();
    configs.push(Config {
        light: PointLight {
            position: Vec3::Z * LIGHT_RADIUS,
            intensity: EVAL_INTENSITY,
        },
        view: Vec3::Z,
    });
    configs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_evaluation_set_is_fixed_and_above_the_horizon() {
        let c = evaluation_configs();
        assert_eq!(c.len(), 65);
        assert!(c
            .iter()
            .all(|c| c.view.z >= 0.1 - 1e-6 && c.light.position.z >= 0.1 * LIGHT_RADIUS - 1e-5));
        assert!(c.iter().all(|c| (c.view.length() - 1.0).abs() < 1e-5
            && (c.light.position.length() - LIGHT_RADIUS).abs() < 1e-4));
        assert_eq!(radical_inverse(1, 2), 0.5);
        assert_eq!(radical_inverse(3, 2), 0.75);
        assert!((radical_inverse(1, 3) - 1.0 / 3.0).abs() < 1e-7);
    }
}
