//! The linear encodings behind the baseline filters. Each filter maps a
//! texel to three vec4 planes that mips average linearly, and decodes an
//! averaged texel back to (color, normal, height, tensor). CPU reference of
//! shaders/filter_encode.comp and shaders/filter_decode.comp.
//!
//! | filter | plane 1 | plane 2 | decode |
//! |---|---|---|---|
//! | box | unit normal, height | S | (renormalised at every level) |
//! | toksvig | unit normal, height | S | n = mean / abs(mean), Sigma += w(kappa) I |
//! | lean | E1 = x, E2 = y, E3 = x^2 + Sxx/2, E4 = y^2 + Syy/2 | E5 = x y + Sxy/2, height | mean slope, covariance |
//! | sggx-linear | Sxx, Syy, Szz, height | Sxy, Sxz, Syz | top eigenvector, tangential part |
//! | sggx-weighted | the same, with n n^T weighted twice | as sggx-linear |
//! | albedo-weighted | w n, height (w: [`albedo_weight`]) | S | n = mean / abs(mean) |
//!
//! Plane 0 is always (linear color, metallic). Slopes are x = -nx/nz,
//! y = -ny/nz; a slope covariance C is the Beckmann/GGX Sigma / 2.

use crate::brdf::tensor::{project, sigma_parts, sqrt_sigma};
use crate::brdf::{diffuse_albedo, specular_f0};
use crate::material::{luminance, RoughnessTensor};
use crate::shader_ids::ALBEDO_WEIGHT_FLOOR;

use super::{Filter, ToksvigVariant};

/// One texel in the three-plane layout.
pub type Texel = [[f32; 4]; 3];

/// Normal z is kept above this in slope encodings.
const MIN_NZ: f32 = 1e-3;

/// The weight of n n^T in an SGGX filter's matrix (shaders/filter_encode.comp).
fn normal_weight(filter: Filter) -> f32 {
    if filter == Filter::SggxWeighted {
        2.0
    } else {
        1.0
    }
}

/// `v / |v|`, or z where `v` is (nearly) zero, as shaders/filter_decode.comp's
/// `unit_or_up`.
#[inline(always)]
fn unit_or_up(v: [f32; 3]) -> [f32; 3] {
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if len > 1e-12 {
        v.map(|c| c / len)
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// An orthonormal tangent frame (t, b) of unit n, as the shading frame:
/// t is x made orthogonal to n, b = n x t (shaders/tensor.glsl's
/// `tangent_frame`).
#[inline(always)]
fn tangent_frame(n: [f32; 3]) -> ([f32; 3], [f32; 3]) {
    let t = unit_or_up([1.0 - n[0] * n[0], -n[0] * n[1], -n[0] * n[2]]);
    let b = [
        n[1] * t[2] - n[2] * t[1],
        n[2] * t[0] - n[0] * t[2],
        n[0] * t[1] - n[1] * t[0],
    ];
    (t, b)
}

/// The albedo-weighted filter's weight of a texel's normal: what the texel
/// reflects, diffuse albedo plus F0, in luminance, floored so that a black
/// footprint keeps its box normal (shaders/filter_encode.comp).
pub fn albedo_weight(surface: [f32; 4]) -> f32 {
    let [r, g, b, metallic] = surface;
    let reflected = diffuse_albedo([r, g, b], metallic) + specular_f0([r, g, b], metallic);
    luminance(reflected.into()).max(ALBEDO_WEIGHT_FLOOR)
}

/// Encodes a texel of the standard layout (surface, normal+height, tensor).
pub fn encode(filter: Filter, t: Texel) -> Texel {
    let [surface, nh, s] = t;
    let s = RoughnessTensor {
        a: s[0],
        b: s[1],
        c: s[2],
    };
    match filter {
        Filter::Box | Filter::Toksvig(_) => t,
        Filter::AlbedoWeighted => {
            let w = albedo_weight(surface);
            [surface, [w * nh[0], w * nh[1], w * nh[2], nh[3]], t[2]]
        }
        Filter::Lean => {
            let nz = nh[2].max(MIN_NZ);
            let (x, y) = (-nh[0] / nz, -nh[1] / nz);
            let (sxx, syy, sxy) = sigma_parts(s);
            [
                surface,
                [x, y, x * x + 0.5 * sxx, y * y + 0.5 * syy],
                [x * y + 0.5 * sxy, nh[3], 0.0, 0.0],
            ]
        }
        Filter::SggxLinear | Filter::SggxWeighted => {
            // S_sggx = [t b] Sigma [t b]^T + w n n^T.
            let w = normal_weight(filter);
            let n = [nh[0], nh[1], nh[2]];
            let (tt, bb) = tangent_frame(n);
            let (sxx, syy, sxy) = sigma_parts(s);
            let m = |i: usize, j: usize| {
                sxx * tt[i] * tt[j]
                    + syy * bb[i] * bb[j]
                    + sxy * (tt[i] * bb[j] + bb[i] * tt[j])
                    + w * n[i] * n[j]
            };
            [
                surface,
                [m(0, 0), m(1, 1), m(2, 2), nh[3]],
                [m(0, 1), m(0, 2), m(1, 2), 0.0],
            ]
        }
    }
}

/// Widening of Sigma's diagonal for Toksvig's kappa (isotropic variance added).
fn toksvig_widen(variant: ToksvigVariant, s: RoughnessTensor, r: f32) -> RoughnessTensor {
    if r >= 1.0 - 1e-7 {
        return s;
    }
    let r = r.max(1e-4);
    let kappa = (3.0 * r - r * r * r) / (1.0 - r * r);
    match variant {
        // alpha' = sqrt(alpha^2 + 2 / kappa): Sigma + (2 / kappa) I.
        ToksvigVariant::Filament | ToksvigVariant::Ea => {
            let add = if variant == ToksvigVariant::Filament {
                2.0 / kappa
            } else {
                1.0 / kappa
            };
            let (xx, yy, xy) = sigma_parts(s);
            sqrt_sigma(xx + add, yy + add, xy)
        }
        // r' = sqrt(r^2 + min(0.75 / kappa, 0.16)): alpha' = alpha + that, S + d I.
        ToksvigVariant::Godot => {
            let add = (0.75 / kappa).min(0.16);
            RoughnessTensor {
                a: s.a + add,
                b: s.b + add,
                c: s.c,
            }
        }
    }
}

/// Texels whose SGGX eigenproblems [`decode_in_place`] solves together, one
/// per SIMD lane.
const LANES: usize = 32;

/// Off-diagonal elements below this are not rotated (as in
/// shaders/filter_decode.comp).
const ROTATION_THRESHOLD: f32 = 1e-12;

/// Symmetric 3x3 matrices, one per lane: `m[row][column][lane]`.
type Lanes = [[[f32; LANES]; 3]; 3];

/// The identity in every lane.
fn identities() -> Lanes {
    std::array::from_fn(|r| std::array::from_fn(|c| [if r == c { 1.0 } else { 0.0 }; LANES]))
}

/// The eigenvectors of the largest eigenvalues of [`LANES`] symmetric matrices
/// (cyclic Jacobi, at most 8 sweeps), `[component][lane]`. A rotation whose
/// element is already below 1e-12 is the identity, as in
/// shaders/filter_decode.comp, so each lane gives exactly that shader's
/// operations; the sweeps stop once every lane is diagonal. Without branches
/// inside a sweep the compiler runs the lanes in SIMD registers, and each
/// instruction set gets its own copy of the solve.
fn top_eigenvectors(m: Lanes) -> [[f32; LANES]; 3] {
    #[cfg(target_arch = "x86_64")]
    {
        if is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F.
            return unsafe { jacobi_avx512(m) };
        }
        if is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            return unsafe { jacobi_avx2(m) };
        }
    }
    jacobi(m)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn jacobi_avx512(m: Lanes) -> [[f32; LANES]; 3] {
    jacobi(m)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn jacobi_avx2(m: Lanes) -> [[f32; LANES]; 3] {
    jacobi(m)
}

/// (x, y) rotated by (c, s) lane by lane.
#[inline(always)]
fn turn(
    c: &[f32; LANES],
    s: &[f32; LANES],
    x: [f32; LANES],
    y: [f32; LANES],
) -> ([f32; LANES], [f32; LANES]) {
    let mut out = (x, y);
    for l in 0..LANES {
        out.0[l] = c[l] * x[l] - s[l] * y[l];
        out.1[l] = s[l] * x[l] + c[l] * y[l];
    }
    out
}

/// One Jacobi rotation of every lane's (P, Q) element of `a` to zero,
/// accumulated into the eigenvectors `v`. P and Q are constants so that the
/// matrices can stay in registers.
#[inline(always)]
fn rotate<const P: usize, const Q: usize>(a: &mut Lanes, v: &mut Lanes) {
    let (mut c, mut s) = ([1.0f32; LANES], [0.0f32; LANES]);
    for l in 0..LANES {
        let apq = a[P][Q][l];
        let rotate = apq.abs() >= ROTATION_THRESHOLD;
        let theta = 0.5 * (a[Q][Q][l] - a[P][P][l]) / if rotate { apq } else { 1.0 };
        let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
        let t = if theta == 0.0 { 1.0 } else { t };
        let cos = 1.0 / (t * t + 1.0).sqrt();
        c[l] = if rotate { cos } else { 1.0 };
        s[l] = if rotate { t * cos } else { 0.0 };
    }
    let turn = |x, y| turn(&c, &s, x, y);
    for row in a.iter_mut() {
        (row[P], row[Q]) = turn(row[P], row[Q]);
    }
    let (rp, rq) = (a[P], a[Q]);
    let rows: [_; 3] = std::array::from_fn(|k| turn(rp[k], rq[k]));
    (a[P], a[Q]) = (rows.map(|r| r.0), rows.map(|r| r.1));
    for row in v.iter_mut() {
        (row[P], row[Q]) = turn(row[P], row[Q]);
    }
}

/// Whether every lane's off-diagonal elements are below the rotation
/// threshold, so that the remaining sweeps would not rotate.
#[inline(always)]
fn diagonal(a: &Lanes) -> bool {
    (0..LANES).all(|l| {
        [a[0][1][l], a[0][2][l], a[1][2][l]]
            .iter()
            .all(|x| x.abs() < ROTATION_THRESHOLD)
    })
}

/// [`top_eigenvectors`]'s solve, inlined into each instruction set's copy.
#[inline(always)]
fn jacobi(m: Lanes) -> [[f32; LANES]; 3] {
    let mut a = m;
    let mut v = identities();
    for _ in 0..8 {
        if diagonal(&a) {
            break;
        }
        rotate::<0, 1>(&mut a, &mut v);
        rotate::<0, 2>(&mut a, &mut v);
        rotate::<1, 2>(&mut a, &mut v);
    }
    let mut e = [[0.0; LANES]; 3];
    for l in 0..LANES {
        let i = (0..3)
            .max_by(|&i, &j| a[i][i][l].total_cmp(&a[j][j][l]))
            .unwrap_or(2);
        // Normals face up.
        let flip = if v[2][i][l] < 0.0 { -1.0 } else { 1.0 };
        for (k, ek) in e.iter_mut().enumerate() {
            ek[l] = flip * v[k][i][l];
        }
    }
    e
}

/// SGGX-linear's averaged matrix of a texel.
fn sggx_matrix(t: &Texel) -> [[f32; 3]; 3] {
    let [_, p1, p2] = t;
    [
        [p1[0], p2[0], p2[1]],
        [p2[0], p1[1], p2[2]],
        [p2[1], p2[2], p1[2]],
    ]
}

/// SGGX-linear's decode of texel `t` whose matrix has top eigenvector `n`:
/// `n` becomes the normal, the tangential part of the matrix the tensor.
fn sggx_decoded(t: Texel, n: [f32; 3]) -> Texel {
    let m = sggx_matrix(&t);
    let (tt, bb) = tangent_frame(n);
    let dot = |u: [f32; 3], w: [f32; 3]| u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
    let (mt, mb) = (m.map(|row| dot(row, tt)), m.map(|row| dot(row, bb)));
    let s = project(sqrt_sigma(
        dot(tt, mt).max(0.0),
        dot(bb, mb).max(0.0),
        dot(tt, mb),
    ));
    [t[0], [n[0], n[1], n[2], t[1][3]], [s.a, s.b, s.c, 0.0]]
}

/// Decodes averaged texels in place, SGGX-linear's eigenproblems
/// [`LANES`] at a time.
pub fn decode_in_place(filter: Filter, texels: &mut [Texel]) {
    if !matches!(filter, Filter::SggxLinear | Filter::SggxWeighted) {
        texels.iter_mut().for_each(|t| *t = decode(filter, *t));
        return;
    }
    for chunk in texels.chunks_mut(LANES) {
        // Lanes past the chunk's end solve the identity.
        let mut m = identities();
        for (l, t) in chunk.iter().enumerate() {
            let tm = sggx_matrix(t);
            for (r, row) in m.iter_mut().enumerate() {
                for (c, x) in row.iter_mut().enumerate() {
                    x[l] = tm[r][c];
                }
            }
        }
        let e = top_eigenvectors(m);
        for (l, t) in chunk.iter_mut().enumerate() {
            *t = sggx_decoded(*t, [e[0][l], e[1][l], e[2][l]]);
        }
    }
}

/// Decodes an averaged texel into the standard layout.
pub fn decode(filter: Filter, t: Texel) -> Texel {
    let [surface, p1, p2] = t;
    match filter {
        Filter::Box => t,
        Filter::Toksvig(variant) => {
            let mean = [p1[0], p1[1], p1[2]];
            let r = (mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]).sqrt();
            let n = unit_or_up(mean);
            let s = project(toksvig_widen(
                variant,
                RoughnessTensor {
                    a: p2[0],
                    b: p2[1],
                    c: p2[2],
                },
                r.min(1.0),
            ));
            [surface, [n[0], n[1], n[2], p1[3]], [s.a, s.b, s.c, 0.0]]
        }
        Filter::AlbedoWeighted => {
            let n = unit_or_up([p1[0], p1[1], p1[2]]);
            [surface, [n[0], n[1], n[2], p1[3]], p2]
        }
        Filter::Lean => {
            let (x, y) = (p1[0], p1[1]);
            let n = unit_or_up([-x, -y, 1.0]);
            let (cxx, cyy, cxy) = (
                (p1[2] - x * x).max(0.0),
                (p1[3] - y * y).max(0.0),
                p2[0] - x * y,
            );
            let s = project(sqrt_sigma(2.0 * cxx, 2.0 * cyy, 2.0 * cxy));
            [surface, [n[0], n[1], n[2], p2[1]], [s.a, s.b, s.c, 0.0]]
        }
        Filter::SggxLinear | Filter::SggxWeighted => {
            let mut one = [t];
            decode_in_place(filter, &mut one);
            one[0]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brdf::tensor::{from_directional, Sigma};
    use crate::material::unit;

    /// Sigma of a decoded texel.
    fn sigma_of(t: &Texel) -> Sigma {
        Sigma::of(RoughnessTensor {
            a: t[2][0],
            b: t[2][1],
            c: t[2][2],
        })
    }

    fn texel(n: [f32; 3], s: RoughnessTensor) -> Texel {
        let n = unit(n);
        [
            [0.5, 0.4, 0.3, 0.2],
            [n[0], n[1], n[2], 0.6],
            [s.a, s.b, s.c, 0.0],
        ]
    }

    #[test]
    fn decode_of_encode_is_the_identity_on_one_texel() {
        for n in [[0.0, 0.0, 1.0], [0.3, -0.2, 0.9], [-0.6, 0.1, 0.7]] {
            for s in [
                RoughnessTensor::from_perceptual(0.4),
                from_directional(0.8, 0.3, 0.6),
            ] {
                let t = texel(n, s);
                for f in Filter::ALL {
                    let back = decode(f, encode(f, t));
                    let err = (0..3)
                        .flat_map(|p| (0..4).map(move |k| (p, k)))
                        .map(|(p, k)| (back[p][k] - t[p][k]).abs())
                        .fold(0.0, f32::max);
                    // LEAN's tensor lives in the slope frame, not the shading frame: exact only for flat normals.
                    let tolerance = if f == Filter::Lean && n[2] < 1.0 {
                        0.2
                    } else {
                        2e-4
                    };
                    assert!(
                        err < tolerance,
                        "{f:?} n {n:?} s {s:?}: error {err}\n{t:?}\n{back:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn flat_normals_give_box_results() {
        let s = RoughnessTensor::from_perceptual(0.5);
        let avg = |f: Filter| {
            let (a, b) = (
                encode(f, texel([0.0, 0.0, 1.0], s)),
                encode(
                    f,
                    texel([0.0, 0.0, 1.0], RoughnessTensor::from_perceptual(0.3)),
                ),
            );
            let mut m = a;
            for p in 0..3 {
                for k in 0..4 {
                    m[p][k] = 0.5 * (a[p][k] + b[p][k]);
                }
            }
            decode(f, m)
        };
        let reference = avg(Filter::Box);
        for f in [Filter::Toksvig(ToksvigVariant::Filament), Filter::Lean] {
            let t = avg(f);
            // Box and Toksvig average S; LEAN averages Sigma: all agree on the normal.
            assert!(
                (t[1][2] - 1.0).abs() < 1e-6 && t[1][0].abs() < 1e-6,
                "{f:?}"
            );
            if matches!(f, Filter::Toksvig(_)) {
                assert!(
                    (sigma_of(&t).det() - sigma_of(&reference).det()).abs() < 1e-7,
                    "{f:?}"
                );
            }
        }
    }

    #[test]
    fn sggx_weighted_keeps_the_normal_of_fully_rough_texels() {
        // At alpha = 1 SGGX-linear's matrix is the identity for any normal;
        // weighting n n^T twice leaves the normals' principal axis on top.
        let rough = RoughnessTensor::from_perceptual(1.0);
        let tilted = |x: f32| texel([x, 0.3, 0.9], rough);
        let (a, b) = (tilted(0.1), tilted(0.5));
        for f in [Filter::SggxLinear, Filter::SggxWeighted] {
            let (ea, eb) = (encode(f, a), encode(f, b));
            let mean: Texel =
                std::array::from_fn(|p| std::array::from_fn(|k| 0.5 * (ea[p][k] + eb[p][k])));
            let d = decode(f, mean);
            if f == Filter::SggxLinear {
                let identity = [[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]];
                let m = [
                    [mean[1][0], mean[1][1], mean[1][2]],
                    [mean[2][0], mean[2][1], mean[2][2]],
                ];
                assert!(
                    m.iter()
                        .flatten()
                        .zip(identity.iter().flatten())
                        .all(|(x, y)| (x - y).abs() < 1e-5),
                    "{m:?}"
                );
                continue;
            }
            let want = unit([0.3, 0.3, 0.9]);
            let dot = (0..3).map(|i| d[1][i] * want[i]).sum::<f32>();
            assert!(dot > 0.999, "normal {:?}, want {want:?}", d[1]);
            assert!(d[2][0] > 0.99 && d[2][1] > 0.99, "tensor {:?}", d[2]);
        }
    }

    #[test]
    fn albedo_weighted_normals_lean_to_what_reflects_more() {
        let s = RoughnessTensor::from_perceptual(0.4);
        let lit = |grey: f32, n: [f32; 3]| {
            let mut t = texel(n, s);
            t[0] = [grey, grey, grey, 0.0];
            t
        };
        let mean = |f: Filter, x: Texel, y: Texel| {
            let (ex, ey) = (encode(f, x), encode(f, y));
            decode(
                f,
                std::array::from_fn(|p| std::array::from_fn(|k| 0.5 * (ex[p][k] + ey[p][k]))),
            )
        };
        let (ridge, crevice) = ([0.5, 0.0, 0.8], [-0.5, 0.0, 0.8]);
        let f = Filter::AlbedoWeighted;
        // A bright ridge beside a dark crevice: weights 0.8 + 0.04 and 0.02 + 0.04.
        let d = mean(f, lit(0.8, ridge), lit(0.02, crevice));
        let (r, c) = (unit(ridge), unit(crevice));
        let want = unit(std::array::from_fn(|i| 0.84 * r[i] + 0.06 * c[i]));
        let err = (0..3)
            .map(|i| (d[1][i] - want[i]).abs())
            .fold(0.0, f32::max);
        assert!(err < 1e-5, "normal {:?}, want {want:?}", d[1]);
        assert_eq!(d[2], texel(ridge, s)[2], "the tensor is box's");
        // Equal albedos: box's normal.
        let even = mean(f, lit(0.3, ridge), lit(0.3, crevice));
        let boxed = mean(Filter::Box, lit(0.3, ridge), lit(0.3, crevice));
        assert!((0..3)
            .all(|i| (even[1][i] - unit([boxed[1][0], boxed[1][1], boxed[1][2]])[i]).abs() < 1e-6));
    }

    #[test]
    fn toksvig_widens_when_normals_spread() {
        let s = RoughnessTensor::from_perceptual(0.2);
        let (a, b) = (texel([0.5, 0.0, 0.8], s), texel([-0.5, 0.0, 0.8], s));
        let mean = |x: Texel, y: Texel| {
            let mut m = x;
            for p in 0..3 {
                for k in 0..4 {
                    m[p][k] = 0.5 * (x[p][k] + y[p][k]);
                }
            }
            m
        };
        let f = Filter::Toksvig(ToksvigVariant::Filament);
        let t = decode(f, mean(encode(f, a), encode(f, b)));
        assert!(t[2][0] > 0.1, "alpha widened from 0.04: {:?}", t[2]);
        let sggx = decode(
            Filter::SggxLinear,
            mean(encode(Filter::SggxLinear, a), encode(Filter::SggxLinear, b)),
        );
        assert!(
            (sggx[1][2] - 1.0).abs() < 1e-5 && sggx[2][0] > sggx[2][1],
            "spread along x widens a: {sggx:?}"
        );
    }
}
