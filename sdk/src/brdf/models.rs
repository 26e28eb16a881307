//! The three microsurface BRDFs in tensor form (docs/evaluation.md,
//! docs/mipnet.md), evaluated in a texel's shading frame. This is the one Rust
//! implementation; shaders/brdf.glsl is its GLSL twin.

use glam::Vec3;

use super::tensor::Sigma;
use crate::material::RoughnessTensor;

/// Which BRDF.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum BrdfModel {
    /// Anisotropic GGX with height-correlated Smith masking.
    Ggx,
    /// Anisotropic Beckmann with the rational Smith Lambda.
    Beckmann,
    /// Ashikhmin-Shirley with exponents 1/alpha^2 per axis.
    AshikhminShirley,
}

impl BrdfModel {
    /// Every BRDF, in the order reports list them.
    pub const ALL: [BrdfModel; 3] = [
        BrdfModel::Ggx,
        BrdfModel::Beckmann,
        BrdfModel::AshikhminShirley,
    ];

    /// The BRDF called `name` ([`BrdfModel::name`]).
    pub fn from_name(name: &str) -> Option<BrdfModel> {
        BrdfModel::ALL.into_iter().find(|b| b.name() == name)
    }

    /// The name the CLI takes: "ggx", "beckmann", "as".
    pub fn name(self) -> &'static str {
        match self {
            BrdfModel::Ggx => "ggx",
            BrdfModel::Beckmann => "beckmann",
            BrdfModel::AshikhminShirley => "as",
        }
    }

    /// Index used by the shaders' `brdf_model` switch.
    pub fn index(self) -> u32 {
        use crate::shader_ids::*;
        match self {
            BrdfModel::Ggx => BRDF_GGX,
            BrdfModel::Beckmann => BRDF_BECKMANN,
            BrdfModel::AshikhminShirley => BRDF_ASHIKHMIN_SHIRLEY,
        }
    }
}

/// What the BRDF needs of a texel (metallic workflow).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// Linear base color.
    pub base_color: [f32; 3],
    pub metallic: f32,
    pub roughness: RoughnessTensor,
}

impl Surface {
    /// Diffuse albedo, [`diffuse_albedo`].
    pub fn diffuse(&self) -> Vec3 {
        diffuse_albedo(self.base_color, self.metallic)
    }

    /// Specular reflectance at normal incidence, [`specular_f0`].
    pub fn f0(&self) -> Vec3 {
        specular_f0(self.base_color, self.metallic)
    }
}

/// Diffuse albedo rho_d = (1 - m) base (shaders/reflectance.glsl).
pub fn diffuse_albedo(base_color: [f32; 3], metallic: f32) -> Vec3 {
    Vec3::from(base_color) * (1.0 - metallic)
}

/// Specular reflectance at normal incidence F0 = 0.04 (1 - m) + m base
/// (shaders/reflectance.glsl).
pub fn specular_f0(base_color: [f32; 3], metallic: f32) -> Vec3 {
    Vec3::splat(0.04 * (1.0 - metallic)) + Vec3::from(base_color) * metallic
}

/// Schlick's Fresnel at cos = l.h.
pub fn schlick(f0: Vec3, cos: f32) -> Vec3 {
    let k = (1.0 - cos.clamp(0.0, 1.0)).powi(5);
    f0 + (Vec3::ONE - f0) * k
}

/// GGX normal distribution of the half vector h (shading frame).
pub fn ggx_d(sigma: &Sigma, h: Vec3) -> f32 {
    let q = sigma.inv_quad([h.x, h.y]) + h.z * h.z;
    1.0 / (std::f32::consts::PI * sigma.det().sqrt() * q * q)
}

/// GGX Smith Lambda of direction w.
pub fn ggx_lambda(sigma: &Sigma, w: Vec3) -> f32 {
    0.5 * (-1.0 + (1.0 + sigma.quad([w.x, w.y]) / (w.z * w.z)).sqrt())
}

/// Beckmann normal distribution.
pub fn beckmann_d(sigma: &Sigma, h: Vec3) -> f32 {
    let h2 = h.z * h.z;
    // D -> 0 as h_n -> 0 (the exponential wins); below this h2^2 underflows
    // and the quotient would be 0 / 0.
    if h2 < BECKMANN_MIN_H2 {
        return 0.0;
    }
    (-sigma.inv_quad([h.x, h.y]) / h2).exp() / (std::f32::consts::PI * sigma.det().sqrt() * h2 * h2)
}

/// Smallest h_n^2 for which the Beckmann NDF is evaluated (0 below it).
pub const BECKMANN_MIN_H2: f32 = 1e-12;

/// Beckmann Smith Lambda (rational approximation).
pub fn beckmann_lambda(sigma: &Sigma, w: Vec3) -> f32 {
    let proj = sigma.quad([w.x, w.y]);
    if proj <= 0.0 {
        return 0.0;
    }
    let a = w.z / proj.sqrt();
    if a >= 1.6 {
        0.0
    } else {
        (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a)
    }
}

/// The BRDF value f(l, v) (diffuse + specular, RGB), both directions unit
/// and in the shading frame (t, b, n), so n = +z. Zero below the horizon.
pub fn eval(model: BrdfModel, surface: &Surface, l: Vec3, v: Vec3) -> Vec3 {
    let (nl, nv) = (l.z, v.z);
    if nl <= 0.0 || nv <= 0.0 {
        return Vec3::ZERO;
    }
    let h = (l + v).normalize();
    let lh = l.dot(h);
    let sigma = Sigma::of(surface.roughness);
    let f0 = surface.f0();
    let fresnel = schlick(f0, lh);
    let rho = surface.diffuse();
    match model {
        BrdfModel::Ggx | BrdfModel::Beckmann => {
            let (d, g) = if model == BrdfModel::Ggx {
                (
                    ggx_d(&sigma, h),
                    1.0 / (1.0 + ggx_lambda(&sigma, l) + ggx_lambda(&sigma, v)),
                )
            } else {
                (
                    beckmann_d(&sigma, h),
                    1.0 / (1.0 + beckmann_lambda(&sigma, l) + beckmann_lambda(&sigma, v)),
                )
            };
            rho / std::f32::consts::PI + fresnel * (d * g / (4.0 * nl * nv))
        }
        BrdfModel::AshikhminShirley => {
            let inv_det = 1.0 / sigma.det();
            let norm = (inv_det + sigma.inv_trace() + 1.0).sqrt() / (8.0 * std::f32::consts::PI);
            let tangential = 1.0 - h.z * h.z;
            let lobe = if tangential > 1e-12 {
                h.z.powf(sigma.inv_quad([h.x, h.y]) / tangential)
            } else {
                1.0
            };
            let spec = fresnel * (norm * lobe / (lh * nl.max(nv)));
            let k = |c: f32| 1.0 - (1.0 - 0.5 * c).powi(5);
            let diffuse =
                rho * (Vec3::ONE - f0) * (28.0 / (23.0 * std::f32::consts::PI) * k(nl) * k(nv));
            diffuse + spec
        }
    }
}

/// The shading frame of a unit normal: t = the x axis made orthogonal to
/// n, b = n x t. For n = +z it is the texture's (x, y, z).
pub fn frame(n: Vec3) -> (Vec3, Vec3) {
    let t = (Vec3::X - n * n.x).normalize_or(Vec3::Y.cross(n).normalize_or(Vec3::X));
    (t, n.cross(t))
}

/// `w` in the shading frame of normal `n`.
pub fn to_local(n: Vec3, w: Vec3) -> Vec3 {
    let (t, b) = frame(n);
    Vec3::new(w.dot(t), w.dot(b), w.dot(n))
}
