//! Shading a texel of the material plane: point light with 1/d^2 falloff,
//! directional view, and the Reinhard + sRGB tone map.

use glam::Vec3;

use super::models::{eval, to_local, BrdfModel, Surface};
use crate::material::linear_to_srgb;

/// A point light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    pub position: Vec3,
    pub intensity: f32,
}

/// Linear radiance leaving a texel at `position` with shading normal `n`
/// towards the directional view `view` (unit, pointing away from the
/// surface), lit by `light`: E (rho_d / pi + f_spec) max(n.l, 0) with
/// E = I / d^2. The same light is used in every term.
pub fn radiance(
    model: BrdfModel,
    surface: &Surface,
    n: Vec3,
    position: Vec3,
    light: &PointLight,
    view: Vec3,
) -> Vec3 {
    let to_light = light.position - position;
    let d2 = to_light.length_squared();
    let l = to_light / d2.sqrt();
    let (ll, vl) = (to_local(n, l), to_local(n, view));
    let irradiance = light.intensity / d2;
    eval(model, surface, ll, vl) * (irradiance * ll.z.max(0.0))
}

/// Reinhard x / (1 + x) then the sRGB curve, per channel.
pub fn tone_map(x: Vec3) -> Vec3 {
    let r = |c: f32| linear_to_srgb(c.max(0.0) / (1.0 + c.max(0.0)));
    Vec3::new(r(x.x), r(x.y), r(x.z))
}
