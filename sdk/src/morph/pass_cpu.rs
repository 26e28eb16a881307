//! The CPU reference of the morph pass (shaders/morph_blend.comp and
//! shaders/morph_normal.comp), and of the plain linear blend it is compared
//! with (shaders/morph_linear.comp).

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::color::{self, ColorSpace};
use super::detail::{height_gradient, height_normal, rotate_from_z, slerp};
use super::{Alpha, Pair, Prepared, INVERSE_ITERATIONS, INVERSE_STEP};
use crate::material::{Material, RoughnessTensor};

/// Bilinear sample of a `w x h` plane at `p` in [0, 1]^2, wrapping.
pub(crate) fn bilinear<const C: usize>(
    w: u32,
    h: u32,
    p: Vec2,
    fetch: impl Fn(usize) -> [f32; C],
) -> [f32; C] {
    let (u, v) = (p.x * w as f32 - 0.5, p.y * h as f32 - 0.5);
    let (x0, y0) = (u.floor(), v.floor());
    let (tx, ty) = (u - x0, v - y0);
    let index = |x: f32, y: f32| {
        (y as i64).rem_euclid(h as i64) as usize * w as usize
            + (x as i64).rem_euclid(w as i64) as usize
    };
    let (a, b, c, d) = (
        fetch(index(x0, y0)),
        fetch(index(x0 + 1.0, y0)),
        fetch(index(x0, y0 + 1.0)),
        fetch(index(x0 + 1.0, y0 + 1.0)),
    );
    std::array::from_fn(|i| {
        let top = a[i] + tx * (b[i] - a[i]);
        let bottom = c[i] + tx * (d[i] - c[i]);
        top + ty * (bottom - top)
    })
}

/// The ratio at `p` of the source domain.
pub(crate) fn alpha_at(alpha: &Alpha, p: Vec2) -> f32 {
    match alpha {
        Alpha::Uniform(a) => *a,
        Alpha::Map(g) => {
            bilinear(g.width as u32, g.height as u32, p, |i| [g.values[i]])[0].clamp(0.0, 1.0)
        }
    }
}

/// p with f_S(p) = q, f_S(p) = p + alpha_S(p) (f(p) - p), by Newton steps
/// with the Jacobian (1 - alpha) I + alpha df (the ratio's own gradient left
/// out), kept within `reach` of q (no solution lies further: |f - id| is at
/// most the grid's largest node displacement), stopping once a step is
/// shorter than [`INVERSE_STEP`]. Where the Jacobian is singular the step
/// is the fixed-point one, p <- q - alpha (f(p) - p).
pub(crate) fn inverse_warp(pair: &Pair, alpha: &Alpha, q: Vec2, reach: f32) -> Vec2 {
    let mut p = q;
    for _ in 0..INVERSE_ITERATIONS {
        let t = alpha_at(alpha, p);
        let (f, dx, dy) = pair.grid.eval_with_jacobian(p);
        let residual = p + t * (f - p) - q;
        let (jx, jy) = ((1.0 - t) * Vec2::X + t * dx, (1.0 - t) * Vec2::Y + t * dy);
        let det = jx.x * jy.y - jy.x * jx.y;
        let step = if det.abs() > 1e-6 {
            Vec2::new(
                jy.y * residual.x - jy.x * residual.y,
                jx.x * residual.y - jx.y * residual.x,
            ) / det
        } else {
            residual
        };
        p = (p - step).clamp(q - Vec2::splat(reach), q + Vec2::splat(reach));
        if step.length() < INVERSE_STEP {
            break;
        }
    }
    p
}

/// Everything one material gives a texel at `p`.
struct Fetched {
    color: [f32; 3],
    metallic: f32,
    height: f32,
    tensor: [f32; 3],
    detail: Vec3,
}

fn fetch(m: &Prepared, p: Vec2) -> Fetched {
    let mat = &m.material;
    let [r, g, b, metallic] = bilinear(mat.width, mat.height, p, |i| {
        let c = mat.base_color[i];
        [c[0], c[1], c[2], mat.metallic[i]]
    });
    let [dx, dy, dz, height] = bilinear(mat.width, mat.height, p, |i| {
        let d = m.detail[i];
        [d.x, d.y, d.z, mat.height_map[i]]
    });
    let tensor = bilinear(mat.width, mat.height, p, |i| {
        let t = mat.roughness[i];
        [t.a, t.b, t.c]
    });
    Fetched {
        color: [r, g, b],
        metallic,
        height,
        tensor,
        detail: Vec3::new(dx, dy, dz).normalize_or(Vec3::Z),
    }
}

fn mix(a: f32, b: f32, t: f32) -> f32 {
    a + t * (b - a)
}

/// Histogram-aware color of the pair at ratio `t`.
fn blend_color(pair: &Pair, c1: [f32; 3], c2: [f32; 3], t: f32) -> [f32; 3] {
    let (la, lb) = (&pair.a.luts, &pair.b.luts);
    match pair.space {
        ColorSpace::Rgb => {
            std::array::from_fn(|i| color::blend(&la[i], &lb[i], c1[i], c2[i], t).max(0.0))
        }
        ColorSpace::YCbCr => {
            let (y1, y2) = (color::to_ycbcr(c1), color::to_ycbcr(c2));
            let y = color::blend(&la[0], &lb[0], y1[0], y2[0], t);
            color::from_ycbcr([y, mix(y1[1], y2[1], t), mix(y1[2], y2[2], t)]).map(|v| v.max(0.0))
        }
    }
}

/// The morph of `pair` at the user's ratio `alpha` (0 = A, 1 = B), on the
/// texel grid of the pass's first material.
pub fn morph_cpu(pair: &Pair, alpha: &Alpha) -> crate::Result<Material> {
    super::check_alpha(alpha)?;
    let alpha = &pair.ratio(alpha);
    let (w, h) = (pair.a.material.width, pair.a.material.height);
    let n = w as usize * h as usize;
    let reach = pair.grid.max_displacement();
    // Pass 1: everything but the normal, plus the detail and the ratio.
    let texels: Vec<(Fetched, f32)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let q = Vec2::new(
                ((i % w as usize) as f32 + 0.5) / w as f32,
                ((i / w as usize) as f32 + 0.5) / h as f32,
            );
            let p1 = inverse_warp(pair, alpha, q, reach);
            let t = alpha_at(alpha, p1);
            let (a, b) = (fetch(&pair.a, p1), fetch(&pair.b, pair.grid.eval(p1)));
            let out = Fetched {
                color: blend_color(pair, a.color, b.color, t),
                metallic: mix(a.metallic, b.metallic, t),
                height: mix(a.height, b.height, t),
                tensor: std::array::from_fn(|j| mix(a.tensor[j], b.tensor[j], t)),
                detail: slerp(a.detail, b.detail, t),
            };
            (out, t)
        })
        .collect();
    // Pass 2: the coarse normal of the blended height, details put back.
    let height_map: Vec<f32> = texels.iter().map(|(f, _)| f.height).collect();
    let normal = (0..n)
        .into_par_iter()
        .map(|i| {
            let (f, t) = &texels[i];
            let k = mix(pair.a.height_factor, pair.b.height_factor, *t);
            let coarse = height_normal(
                height_gradient(
                    &height_map,
                    w as usize,
                    h as usize,
                    i % w as usize,
                    i / w as usize,
                ),
                k,
            );
            rotate_from_z(coarse, f.detail)
                .normalize_or(Vec3::Z)
                .to_array()
        })
        .collect();
    Ok(Material {
        width: w,
        height: h,
        base_color: texels.iter().map(|(f, _)| f.color).collect(),
        normal,
        roughness: texels
            .iter()
            .map(|(f, _)| RoughnessTensor {
                a: f.tensor[0],
                b: f.tensor[1],
                c: f.tensor[2],
            })
            .collect(),
        metallic: texels.iter().map(|(f, _)| f.metallic).collect(),
        height_map,
        occlusion: vec![],
    })
}

/// The plain per-texel linear blend of `a` and `b` (resampled to `a`'s
/// grid) at `t`: the baseline the morph is compared with.
pub fn linear_blend_cpu(a: &Material, b: &Material, t: f32) -> Material {
    let (w, h) = (a.width, a.height);
    let n = w as usize * h as usize;
    let texels: Vec<([f32; 4], [f32; 4], [f32; 3])> = (0..n)
        .into_par_iter()
        .map(|i| {
            let q = Vec2::new(
                ((i % w as usize) as f32 + 0.5) / w as f32,
                ((i / w as usize) as f32 + 0.5) / h as f32,
            );
            let surface = |m: &Material| {
                bilinear(m.width, m.height, q, |j| {
                    [
                        m.base_color[j][0],
                        m.base_color[j][1],
                        m.base_color[j][2],
                        m.metallic[j],
                    ]
                })
            };
            let normal = |m: &Material| {
                bilinear(m.width, m.height, q, |j| {
                    [
                        m.normal[j][0],
                        m.normal[j][1],
                        m.normal[j][2],
                        m.height_map[j],
                    ]
                })
            };
            let tensor = |m: &Material| {
                bilinear(m.width, m.height, q, |j| {
                    [m.roughness[j].a, m.roughness[j].b, m.roughness[j].c]
                })
            };
            let lerp4 = |x: [f32; 4], y: [f32; 4]| std::array::from_fn(|j| mix(x[j], y[j], t));
            let (ta, tb) = (tensor(a), tensor(b));
            (
                lerp4(surface(a), surface(b)),
                lerp4(normal(a), normal(b)),
                std::array::from_fn(|j| mix(ta[j], tb[j], t)),
            )
        })
        .collect();
    Material {
        width: w,
        height: h,
        base_color: texels.iter().map(|(s, _, _)| [s[0], s[1], s[2]]).collect(),
        normal: texels
            .iter()
            .map(|(_, n, _)| Vec3::new(n[0], n[1], n[2]).normalize_or(Vec3::Z).to_array())
            .collect(),
        roughness: texels
            .iter()
            .map(|(_, _, r)| RoughnessTensor {
                a: r[0],
                b: r[1],
                c: r[2],
            })
            .collect(),
        metallic: texels.iter().map(|(s, _, _)| s[3]).collect(),
        height_map: texels.iter().map(|(_, n, _)| n[3]).collect(),
        occlusion: vec![],
    }
}
