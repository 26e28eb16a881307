//! The differentiable renderer of the training loss, in burn tensor ops: the
//! same BRDFs, shading frame, point-light falloff and tone map as the SDK
//! (sdk/src/brdf), written for whole batches. A test holds the two to 1e-4.

use burn::prelude::*;
use matmip::brdf::BrdfModel;

/// A batch of 3-vectors, one tensor per component.
#[derive(Clone, Debug)]
pub struct V3<const D: usize> {
    pub x: Tensor<D>,
    pub y: Tensor<D>,
    pub z: Tensor<D>,
}

impl<const D: usize> V3<D> {
    pub fn dot(&self, o: &V3<D>) -> Tensor<D> {
        self.x.clone() * o.x.clone() + self.y.clone() * o.y.clone() + self.z.clone() * o.z.clone()
    }

    pub fn cross(&self, o: &V3<D>) -> V3<D> {
        V3 {
            x: self.y.clone() * o.z.clone() - self.z.clone() * o.y.clone(),
            y: self.z.clone() * o.x.clone() - self.x.clone() * o.z.clone(),
            z: self.x.clone() * o.y.clone() - self.y.clone() * o.x.clone(),
        }
    }

    pub fn scale(&self, s: Tensor<D>) -> V3<D> {
        V3 {
            x: self.x.clone() * s.clone(),
            y: self.y.clone() * s.clone(),
            z: self.z.clone() * s,
        }
    }

    pub fn add(&self, o: &V3<D>) -> V3<D> {
        V3 {
            x: self.x.clone() + o.x.clone(),
            y: self.y.clone() + o.y.clone(),
            z: self.z.clone() + o.z.clone(),
        }
    }

    pub fn sub(&self, o: &V3<D>) -> V3<D> {
        V3 {
            x: self.x.clone() - o.x.clone(),
            y: self.y.clone() - o.y.clone(),
            z: self.z.clone() - o.z.clone(),
        }
    }

    pub fn length_squared(&self) -> Tensor<D> {
        self.dot(self)
    }

    /// Unit vectors (lengths clamped away from zero).
    pub fn normalize(&self) -> V3<D> {
        self.scale(self.length_squared().clamp_min(1e-12).sqrt().recip())
    }
}

/// The texels to shade: unit normal, roughness tensor (a, b, c), linear
/// base color, metallic and position on the plane.
#[derive(Clone, Debug)]
pub struct Texels<const D: usize> {
    pub normal: V3<D>,
    pub a: Tensor<D>,
    pub b: Tensor<D>,
    pub c: Tensor<D>,
    pub base: V3<D>,
    pub metallic: Tensor<D>,
    pub position: V3<D>,
}

/// |S w|^2 and |adj(S) w|^2 / det(S)^2 for w = (wx, wy): Sigma's quadratic
/// forms computed through S, as the SDK does.
fn sigma_forms<const D: usize>(
    t: &Texels<D>,
    wx: Tensor<D>,
    wy: Tensor<D>,
) -> (Tensor<D>, Tensor<D>) {
    let (a, b, c) = (t.a.clone(), t.b.clone(), t.c.clone());
    let sx = a.clone() * wx.clone() + c.clone() * wy.clone();
    let sy = c.clone() * wx.clone() + b.clone() * wy.clone();
    let ax = b.clone() * wx.clone() - c.clone() * wy.clone();
    let ay = a.clone() * wy - c.clone() * wx;
    let det = a * b - c.clone() * c;
    (
        sx.clone() * sx + sy.clone() * sy,
        (ax.clone() * ax + ay.clone() * ay) / (det.clone() * det),
    )
}

fn det_s<const D: usize>(t: &Texels<D>) -> Tensor<D> {
    (t.a.clone() * t.b.clone() - t.c.clone() * t.c.clone()).abs()
}

/// Tangent-frame components of `w` for unit normals `n`: t = x made
/// orthogonal to n, b = n x t (as `matmip::brdf::frame`).
fn to_local<const D: usize>(n: &V3<D>, w: &V3<D>) -> V3<D> {
    let one = n.x.ones_like();
    let t = V3 {
        x: one - n.x.clone() * n.x.clone(),
        y: n.x.clone().neg() * n.y.clone(),
        z: n.x.clone().neg() * n.z.clone(),
    }
    .normalize();
    let b = n.cross(&t);
    V3 {
        x: w.dot(&t),
        y: w.dot(&b),
        z: w.dot(n),
    }
}

const PI: f32 = std::f32::consts::PI;

/// BRDF value f(l, v) (RGB), l and v in the shading frame.
fn brdf<const D: usize>(model: BrdfModel, t: &Texels<D>, l: &V3<D>, v: &V3<D>) -> V3<D> {
    let nl = l.z.clone().clamp_min(1e-6);
    let nv = v.z.clone().clamp_min(1e-6);
    let h = l.add(v).normalize();
    let lh = l.dot(&h).clamp(0.0, 1.0);
    let m = t.metallic.clone();
    let one = m.ones_like();
    let f0 = |base: &Tensor<D>| (one.clone() - m.clone()) * 0.04 + base.clone() * m.clone();
    let f0v = V3 {
        x: f0(&t.base.x),
        y: f0(&t.base.y),
        z: f0(&t.base.z),
    };
    let k = (one.clone() - lh.clone()).powi_scalar(5);
    let fresnel = |f0: &Tensor<D>| f0.clone() + (one.clone() - f0.clone()) * k.clone();
    let fr = V3 {
        x: fresnel(&f0v.x),
        y: fresnel(&f0v.y),
        z: fresnel(&f0v.z),
    };
    let rho = t.base.scale(one.clone() - m.clone());
    match model {
        BrdfModel::Ggx | BrdfModel::Beckmann => {
            let (_, h_inv) = sigma_forms(t, h.x.clone(), h.y.clone());
            let h2 = h.z.clone() * h.z.clone();
            let det = det_s(t);
            let (d, lambda_l, lambda_v) = if model == BrdfModel::Ggx {
                let q = h_inv + h2;
                let d = (det * q.clone() * q * PI).recip();
                let lambda = |w: &V3<D>, wn: Tensor<D>| {
                    let (quad, _) = sigma_forms(t, w.x.clone(), w.y.clone());
                    ((quad / (wn.clone() * wn) + 1.0).sqrt() - 1.0) * 0.5
                };
                (d, lambda(l, nl.clone()), lambda(v, nv.clone()))
            } else {
                // As the SDK: D is 0 where h_n^2 underflows; clamping keeps the gradient finite.
                let h2 = h2.clamp_min(matmip::brdf::BECKMANN_MIN_H2);
                // D as one exponential, exp(-q / h_n^2 - ln(pi det h_n^4)): the
                // quotient exp(..) / (pi det h_n^4) overflowed in the backward
                // pass (1 / (det h_n^4 n.l n.v) past f32's range times exp = 0
                // gave NaN) where the lobe is far from h.
                let d = (h_inv.neg() / h2.clone()
                    - (det.clamp_min(1e-12) * h2.clone() * h2 * PI).log())
                .exp();
                let lambda = |w: &V3<D>, wn: Tensor<D>| {
                    let (quad, _) = sigma_forms(t, w.x.clone(), w.y.clone());
                    let a = wn / quad.clamp_min(1e-12).sqrt();
                    let rational = (one.clone() - a.clone() * 1.259
                        + a.clone() * a.clone() * 0.396)
                        / (a.clone() * 3.535 + a.clone() * a.clone() * 2.181);
                    let zero = a.zeros_like();
                    rational.mask_where(a.greater_equal_elem(1.6), zero)
                };
                (d, lambda(l, nl.clone()), lambda(v, nv.clone()))
            };
            let g = (one.clone() + lambda_l + lambda_v).recip();
            let spec = d * g / (nl * nv * 4.0);
            rho.scale(one.clone() / PI).add(&fr.scale(spec))
        }
        BrdfModel::AshikhminShirley => {
            let (a, b, c) = (t.a.clone(), t.b.clone(), t.c.clone());
            let det = a.clone() * b.clone() - c.clone() * c.clone();
            let det2 = det.clone() * det;
            let inv_trace = (a.clone() * a + b.clone() * b + c.clone() * c * 2.0) / det2.clone();
            let norm = (det2.recip() + inv_trace + 1.0).sqrt() / (8.0 * PI);
            let (_, h_inv) = sigma_forms(t, h.x.clone(), h.y.clone());
            let tangential = (one.clone() - h.z.clone() * h.z.clone()).clamp_min(1e-12);
            let lobe = (h.z.clone().clamp_min(1e-12).log() * (h_inv / tangential)).exp();
            let spec = norm * lobe / (lh.clone().clamp_min(1e-6) * nl.clone().max_pair(nv.clone()));
            let kl = one.clone() - (one.clone() - nl * 0.5).powi_scalar(5);
            let kv = one.clone() - (one.clone() - nv * 0.5).powi_scalar(5);
            let diffuse = kl * kv * (28.0 / (23.0 * PI));
            let d = |r: &Tensor<D>, f: &Tensor<D>| {
                r.clone() * (one.clone() - f.clone()) * diffuse.clone()
            };
            V3 {
                x: d(&rho.x, &f0v.x),
                y: d(&rho.y, &f0v.y),
                z: d(&rho.z, &f0v.z),
            }
            .add(&fr.scale(spec))
        }
    }
}

/// Linear radiance towards the directional `view` under a point light at
/// `light` with `intensity`: E (diffuse + specular) max(n.l, 0), E = I / d^2,
/// zero where l or v is below the shading horizon.
pub fn radiance<const D: usize>(
    model: BrdfModel,
    t: &Texels<D>,
    light: &V3<D>,
    intensity: Tensor<D>,
    view: &V3<D>,
) -> V3<D> {
    let to_light = light.sub(&t.position);
    let d2 = to_light.length_squared();
    let l = to_light.scale(d2.clone().sqrt().recip());
    let (ll, vl) = (to_local(&t.normal, &l), to_local(&t.normal, view));
    let visible = ll.z.clone().greater_elem(0.0).float() * vl.z.clone().greater_elem(0.0).float();
    let f = brdf(model, t, &ll, &vl);
    f.scale(intensity / d2 * ll.z.clone().clamp_min(0.0) * visible)
}

/// Reinhard x / (1 + x) of non-negative x: the linear values the tone-mapped
/// 8-bit image encodes.
pub fn reinhard<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let x = x.clamp_min(0.0);
    x.clone() / (x + 1.0)
}

/// Reinhard x / (1 + x) then the exact sRGB curve.
pub fn tone_map<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let r = reinhard(x);
    let low = r.clone() * 12.92;
    let high = (r.clone().clamp_min(0.0031308).powf_scalar(1.0 / 2.4)) * 1.055 - 0.055;
    high.mask_where(r.lower_equal_elem(0.0031308), low)
}
