//! Checks of the tensor-form BRDFs against independent textbook scalar
//! forms and physical properties.

use std::f32::consts::PI;

use glam::Vec3;

use super::tensor::from_directional;
use super::{eval, BrdfModel, Surface};
use crate::material::RoughnessTensor;

const MODELS: [BrdfModel; 3] = [
    BrdfModel::Ggx,
    BrdfModel::Beckmann,
    BrdfModel::AshikhminShirley,
];

/// A tiny deterministic generator of directions and parameters.
struct Rng(u32);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (self.0 >> 8) as f32 / (1u32 << 24) as f32
    }

    /// A direction in the upper hemisphere with z >= 0.1.
    fn direction(&mut self) -> Vec3 {
        let z = 0.1 + 0.9 * self.next();
        let phi = 2.0 * PI * self.next();
        let s = (1.0 - z * z).sqrt();
        Vec3::new(s * phi.cos(), s * phi.sin(), z)
    }
}

/// Textbook isotropic forms, written independently of the tensor code, in f64.
fn textbook(model: BrdfModel, base: Vec3, metallic: f32, alpha: f32, l: Vec3, v: Vec3) -> Vec3 {
    use glam::DVec3;
    use std::f64::consts::PI;
    let (l, v, base, metallic, alpha) = (
        l.as_dvec3(),
        v.as_dvec3(),
        base.as_dvec3(),
        metallic as f64,
        alpha as f64,
    );
    let h = (l + v).normalize();
    let (nl, nv, nh, lh) = (l.z, v.z, h.z, l.dot(h));
    let rho = base * (1.0 - metallic);
    let f0 = DVec3::splat(0.04 * (1.0 - metallic)) + base * metallic;
    let f = f0 + (DVec3::ONE - f0) * (1.0 - lh).powi(5);
    let tan2 = |c: f64| (1.0 - c * c) / (c * c);
    let out = match model {
        BrdfModel::Ggx => {
            let a2 = alpha * alpha;
            let d = a2 / (PI * (nh * nh * (a2 - 1.0) + 1.0).powi(2));
            let lambda = |c: f64| 0.5 * (-1.0 + (1.0 + a2 * tan2(c)).sqrt());
            let g = 1.0 / (1.0 + lambda(nl) + lambda(nv));
            rho / PI + f * (d * g / (4.0 * nl * nv))
        }
        BrdfModel::Beckmann => {
            let d = (-tan2(nh) / (alpha * alpha)).exp() / (PI * alpha * alpha * nh.powi(4));
            let lambda = |c: f64| {
                let a = 1.0 / (alpha * tan2(c).sqrt());
                if a < 1.6 {
                    (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a)
                } else {
                    0.0
                }
            };
            let g = 1.0 / (1.0 + lambda(nl) + lambda(nv));
            rho / PI + f * (d * g / (4.0 * nl * nv))
        }
        BrdfModel::AshikhminShirley => {
            let n = 1.0 / (alpha * alpha);
            let spec = f * ((n + 1.0) / (8.0 * PI) * nh.powf(n) / (lh * nl.max(nv)));
            let k = |c: f64| 1.0 - (1.0 - 0.5 * c).powi(5);
            rho * (DVec3::ONE - f0) * (28.0 / (23.0 * PI) * k(nl) * k(nv)) + spec
        }
    };
    out.as_vec3()
}

/// Relative error, with values below 1e-4 compared absolutely.
fn rel_err(a: Vec3, b: Vec3) -> f32 {
    ((a - b).abs() / b.abs().max(Vec3::splat(1e-4))).max_element()
}

#[test]
fn isotropic_tensor_reduces_to_the_textbook_forms() {
    let mut rng = Rng(7);
    for model in MODELS {
        let mut worst = 0.0f32;
        for _ in 0..20_000 {
            let (l, v) = (rng.direction(), rng.direction());
            let r = 0.1 + 0.9 * rng.next();
            let base = Vec3::new(rng.next(), rng.next(), rng.next());
            let metallic = rng.next();
            let s = Surface {
                base_color: base.into(),
                metallic,
                roughness: RoughnessTensor::from_perceptual(r),
            };
            let ours = eval(model, &s, l, v);
            let theirs = textbook(model, base, metallic, r * r, l, v);
            worst = worst.max(rel_err(ours, theirs));
        }
        assert!(worst < 2e-4, "{model:?}: max relative error {worst}");
    }
}

fn anisotropic_surfaces(rng: &mut Rng, count: usize) -> Vec<Surface> {
    (0..count)
        .map(|_| {
            let (rt, rb) = (0.1 + 0.9 * rng.next(), 0.1 + 0.9 * rng.next());
            Surface {
                base_color: [rng.next(), rng.next(), rng.next()],
                metallic: rng.next(),
                roughness: from_directional(rt, rb, PI * rng.next()),
            }
        })
        .collect()
}

#[test]
fn reciprocal_and_non_negative() {
    let mut rng = Rng(11);
    for model in MODELS {
        for s in anisotropic_surfaces(&mut rng, 2000) {
            let (l, v) = (rng.direction(), rng.direction());
            let (a, b) = (eval(model, &s, l, v), eval(model, &s, v, l));
            assert!(a.min_element() >= 0.0 && a.is_finite(), "{model:?}: {a}");
            assert!(
                rel_err(a, b) < 1e-4,
                "{model:?}: f(l, v) = {a} but f(v, l) = {b}"
            );
        }
    }
}

#[test]
fn rotating_tensor_and_directions_together_changes_nothing() {
    let mut rng = Rng(13);
    for model in MODELS {
        for s in anisotropic_surfaces(&mut rng, 2000) {
            let (l, v) = (rng.direction(), rng.direction());
            let phi = 2.0 * PI * rng.next();
            let (sn, cs) = phi.sin_cos();
            let rot = |w: Vec3| Vec3::new(cs * w.x - sn * w.y, sn * w.x + cs * w.y, w.z);
            let t = s.roughness;
            // S' = R S R^T.
            let rotated = RoughnessTensor {
                a: cs * cs * t.a - 2.0 * sn * cs * t.c + sn * sn * t.b,
                b: sn * sn * t.a + 2.0 * sn * cs * t.c + cs * cs * t.b,
                c: sn * cs * (t.a - t.b) + (cs * cs - sn * sn) * t.c,
            };
            let s2 = Surface {
                roughness: rotated,
                ..s
            };
            let (a, b) = (eval(model, &s, l, v), eval(model, &s2, rot(l), rot(v)));
            assert!(rel_err(a, b) < 5e-4, "{model:?}: {a} vs rotated {b}");
        }
    }
}

/// Directional albedo of the specular lobe with F = 1 (metallic white):
/// the integral of f(l, v) cos(theta_l) over the hemisphere, by the midpoint
/// rule in (cos theta, phi).
fn albedo(model: BrdfModel, roughness: RoughnessTensor, v: Vec3) -> f64 {
    let s = Surface {
        base_color: [1.0; 3],
        metallic: 1.0,
        roughness,
    };
    let (nt, np) = (1024, 512);
    let mut sum = 0.0f64;
    for i in 0..nt {
        let z = (i as f32 + 0.5) / nt as f32;
        let r = (1.0 - z * z).sqrt();
        for j in 0..np {
            let phi = 2.0 * PI * (j as f32 + 0.5) / np as f32;
            let l = Vec3::new(r * phi.cos(), r * phi.sin(), z);
            sum += (eval(model, &s, l, v).x * z) as f64;
        }
    }
    sum * 2.0 * std::f64::consts::PI / (nt * np) as f64
}

#[test]
fn white_furnace_albedo_at_most_one() {
    let tensors = [
        RoughnessTensor::from_perceptual(0.4),
        RoughnessTensor::from_perceptual(0.7),
        RoughnessTensor::from_perceptual(1.0),
        from_directional(0.9, 0.4, 0.3),
        from_directional(0.6, 0.35, 1.1),
    ];
    for model in MODELS {
        for t in tensors {
            for vz in [1.0f32, 0.6, 0.25] {
                let v = Vec3::new((1.0 - vz * vz).sqrt(), 0.0, vz);
                let a = albedo(model, t, v);
                assert!(a <= 1.005, "{model:?} {t:?} view z {vz}: albedo {a}");
                assert!(
                    a > 0.1,
                    "{model:?} {t:?} view z {vz}: albedo {a} implausibly low"
                );
            }
        }
    }
}
