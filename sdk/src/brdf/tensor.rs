//! The roughness tensor S = [[a, c], [c, b]] (alpha units, tangent frame):
//! the valid set and its projection, conversions to and from (r_t, r_b,
//! angle), isotropic roughness and glTF KHR_materials_anisotropy.

use crate::material::{RoughnessTensor, ALPHA_EPS};

/// Sigma = S^2, the matrix the BRDFs use: [[a^2 + c^2, (a + b) c], [., b^2 + c^2]].
/// Its quadratic forms are computed through S itself, as sums of squares
/// (w^T Sigma w = |S w|^2, w^T Sigma^-1 w = |adj(S) w|^2 / det(S)^2), which
/// keeps f32 precision for sharp and strongly anisotropic tensors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sigma {
    s: RoughnessTensor,
    det_s: f32,
}

impl Sigma {
    pub fn of(s: RoughnessTensor) -> Sigma {
        Sigma {
            s,
            det_s: s.a * s.b - s.c * s.c,
        }
    }

    /// det Sigma = det(S)^2.
    pub fn det(&self) -> f32 {
        self.det_s * self.det_s
    }

    /// w^T Sigma w = |S w|^2.
    pub fn quad(&self, w: [f32; 2]) -> f32 {
        let (x, y) = (
            self.s.a * w[0] + self.s.c * w[1],
            self.s.c * w[0] + self.s.b * w[1],
        );
        x * x + y * y
    }

    /// w^T Sigma^-1 w = |adj(S) w|^2 / det(S)^2.
    pub fn inv_quad(&self, w: [f32; 2]) -> f32 {
        let (x, y) = (
            self.s.b * w[0] - self.s.c * w[1],
            -self.s.c * w[0] + self.s.a * w[1],
        );
        (x * x + y * y) / self.det()
    }

    /// tr Sigma^-1 = (a^2 + b^2 + 2 c^2) / det(S)^2.
    pub fn inv_trace(&self) -> f32 {
        (self.s.a * self.s.a + self.s.b * self.s.b + 2.0 * self.s.c * self.s.c) / self.det()
    }
}

/// Sigma = S^2 as (xx, yy, xy): (a^2 + c^2, b^2 + c^2, (a + b) c).
pub fn sigma_parts(s: RoughnessTensor) -> (f32, f32, f32) {
    (
        s.a * s.a + s.c * s.c,
        s.b * s.b + s.c * s.c,
        (s.a + s.b) * s.c,
    )
}

/// The tensor S whose square is the symmetric positive semi-definite
/// [[xx, xy], [xy, yy]]: sqrt(M) = (M + sqrt(det M) I) / sqrt(tr M + 2 sqrt(det M)).
pub fn sqrt_sigma(xx: f32, yy: f32, xy: f32) -> RoughnessTensor {
    let det = (xx * yy - xy * xy).max(0.0).sqrt();
    let t = (xx + yy + 2.0 * det).max(1e-30).sqrt();
    RoughnessTensor {
        a: (xx + det) / t,
        b: (yy + det) / t,
        c: xy / t,
    }
}

/// Projects S onto the valid set (eigenvalues in [eps, 1]), in the order of
/// docs/mipnet.md: clamp a and b, then bound |c|.
pub fn project(s: RoughnessTensor) -> RoughnessTensor {
    let a = s.a.clamp(ALPHA_EPS, 1.0);
    let b = s.b.clamp(ALPHA_EPS, 1.0);
    let c2max = ((1.0 - a) * (1.0 - b))
        .min((a - ALPHA_EPS) * (b - ALPHA_EPS))
        .max(0.0);
    let cmax = c2max.sqrt();
    RoughnessTensor {
        a,
        b,
        c: s.c.clamp(-cmax, cmax),
    }
}

/// Eigen-decomposition: (alpha_1 >= alpha_2, angle of alpha_1's axis from t in radians).
pub fn eigen(s: RoughnessTensor) -> (f32, f32, f32) {
    let mean = 0.5 * (s.a + s.b);
    let half = 0.5 * (s.a - s.b);
    let r = (half * half + s.c * s.c).sqrt();
    let angle = 0.5 * (2.0 * s.c).atan2(s.a - s.b);
    (mean + r, mean - r, angle)
}

/// S = R(angle) diag(alpha_t, alpha_b) R(angle)^T from perceptual roughnesses
/// along the rotated tangent and bitangent (alpha = r^2).
pub fn from_directional(r_t: f32, r_b: f32, angle: f32) -> RoughnessTensor {
    let (at, ab) = (r_t * r_t, r_b * r_b);
    let (sn, cs) = angle.sin_cos();
    RoughnessTensor {
        a: at * cs * cs + ab * sn * sn,
        b: at * sn * sn + ab * cs * cs,
        c: (at - ab) * sn * cs,
    }
}

/// Perceptual (r_t, r_b, angle) of S, the inverse of [`from_directional`] with r_t >= r_b.
pub fn to_directional(s: RoughnessTensor) -> (f32, f32, f32) {
    let (a1, a2, angle) = eigen(s);
    (a1.max(0.0).sqrt(), a2.max(0.0).sqrt(), angle)
}

/// glTF KHR_materials_anisotropy parameters of S. The extension works in
/// alpha: alpha_b = roughness^2 and alpha_t = mix(alpha_b, 1, strength^2)
/// along the direction. So the base roughness is the smaller eigen-roughness,
/// the strength follows from the larger one, the rotation is its axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KhrAnisotropy {
    pub roughness: f32,
    pub strength: f32,
    /// Radians from the tangent, counter-clockwise.
    pub rotation: f32,
}

/// S as KHR_materials_anisotropy (see [`KhrAnisotropy`]).
pub fn to_khr_anisotropy(s: RoughnessTensor) -> KhrAnisotropy {
    let (alpha_t, alpha_b, rotation) = eigen(s);
    let alpha_b = alpha_b.max(0.0);
    let strength = if alpha_b >= 1.0 {
        0.0
    } else {
        ((alpha_t - alpha_b) / (1.0 - alpha_b))
            .clamp(0.0, 1.0)
            .sqrt()
    };
    KhrAnisotropy {
        roughness: alpha_b.sqrt(),
        strength,
        rotation,
    }
}

/// S of KHR_materials_anisotropy parameters.
pub fn from_khr_anisotropy(k: KhrAnisotropy) -> RoughnessTensor {
    let alpha_b = k.roughness * k.roughness;
    let alpha_t = alpha_b + (1.0 - alpha_b) * k.strength * k.strength;
    from_directional(alpha_t.sqrt(), k.roughness, k.rotation)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directional_round_trip() {
        for &(rt, rb, ang) in &[
            (0.8f32, 0.3f32, 0.4f32),
            (0.5, 0.5, 0.0),
            (0.9, 0.1, -1.2),
            (0.6, 0.2, 1.5),
        ] {
            let s = from_directional(rt, rb, ang);
            let (rt2, rb2, ang2) = to_directional(s);
            assert!(
                (rt - rt2).abs() < 1e-5 && (rb - rb2).abs() < 1e-5,
                "{rt} {rb} -> {rt2} {rb2}"
            );
            if (rt - rb).abs() > 1e-3 {
                let d = (ang - ang2).rem_euclid(std::f32::consts::PI);
                assert!(
                    d < 1e-4 || (std::f32::consts::PI - d) < 1e-4,
                    "angle {ang} -> {ang2}"
                );
            }
        }
    }

    #[test]
    fn sqrt_sigma_inverts_squaring() {
        for s in [
            from_directional(0.8, 0.3, 0.7),
            RoughnessTensor::isotropic(0.2),
            from_directional(0.5, 0.45, -0.3),
        ] {
            let sigma = Sigma::of(s);
            let (xx, yy, xy) = sigma_parts(s);
            let back = sqrt_sigma(xx, yy, xy);
            assert!(
                (back.a - s.a).abs() < 1e-6
                    && (back.b - s.b).abs() < 1e-6
                    && (back.c - s.c).abs() < 1e-6,
                "{s:?} -> {back:?}"
            );
            assert!((sigma.det() - (xx * yy - xy * xy)).abs() < 1e-6);
        }
    }

    #[test]
    fn khr_round_trip() {
        let s = from_directional(0.7, 0.25, 0.3);
        let k = to_khr_anisotropy(s);
        let back = from_khr_anisotropy(k);
        assert!(
            (back.a - s.a).abs() < 1e-5
                && (back.b - s.b).abs() < 1e-5
                && (back.c - s.c).abs() < 1e-5,
            "{s:?} {k:?} {back:?}"
        );
        let iso = to_khr_anisotropy(RoughnessTensor::isotropic(0.25));
        assert!(iso.strength.abs() < 1e-4 && (iso.roughness - 0.5).abs() < 1e-5);
    }

    #[test]
    fn projection_lands_in_the_valid_set_and_keeps_valid_tensors() {
        let mut seed = 1u32;
        let mut next = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32 * 3.0 - 1.0
        };
        for _ in 0..10_000 {
            let p = project(RoughnessTensor {
                a: next(),
                b: next(),
                c: next(),
            });
            let (l1, l2, _) = eigen(p);
            assert!(
                l1 <= 1.0 + 1e-5 && l2 >= ALPHA_EPS - 1e-5,
                "{p:?}: {l1} {l2}"
            );
            assert_eq!(project(p), p, "idempotent");
        }
        let valid = from_directional(0.7, 0.3, 0.5);
        let p = project(valid);
        assert!((p.a - valid.a).abs() < 1e-7 && (p.c - valid.c).abs() < 1e-7);
    }
}
