//! The eight symmetries of the square (rotations by 90 degrees and mirrors)
//! applied to a tile, with its normals and roughness tensors transformed
//! along: positions and tangent vectors by the 2x2 matrix M, the tensor as
//! S' = M S M^T (a mirror flips the sign of c; a quarter turn swaps a and b
//! and flips c). Coordinates are tangent space: X right, Y up the image.
//! And two scalings that make a tile of the same layout with other
//! statistics: its normals' slopes (stronger or weaker relief) and its
//! roughness (a rougher or glossier finish).

use glam::Vec3;
use matmip::brdf::tensor::project;
use matmip::{Material, RoughnessTensor};

/// One symmetry of the square: `quarter_turns` counter-clockwise rotations
/// after an optional mirror of X.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Symmetry {
    pub mirror: bool,
    pub quarter_turns: u8,
}

impl Symmetry {
    /// All eight, identity first.
    pub fn all() -> [Symmetry; 8] {
        let mut out = [Symmetry {
            mirror: false,
            quarter_turns: 0,
        }; 8];
        for (i, s) in out.iter_mut().enumerate() {
            *s = Symmetry {
                mirror: i >= 4,
                quarter_turns: (i % 4) as u8,
            };
        }
        out
    }

    /// The matrix M (row-major) acting on tangent-space (X, Y).
    pub fn matrix(self) -> [[i32; 2]; 2] {
        let mirror = if self.mirror {
            [[-1, 0], [0, 1]]
        } else {
            [[1, 0], [0, 1]]
        };
        let mut m = mirror;
        for _ in 0..self.quarter_turns % 4 {
            // R = [[0, -1], [1, 0]]; m = R m.
            m = [[-m[1][0], -m[1][1]], [m[0][0], m[0][1]]];
        }
        m
    }
}

fn apply(m: [[i32; 2]; 2], v: [f32; 2]) -> [f32; 2] {
    [
        m[0][0] as f32 * v[0] + m[0][1] as f32 * v[1],
        m[1][0] as f32 * v[0] + m[1][1] as f32 * v[1],
    ]
}

/// S' = M S M^T.
pub fn transform_tensor(m: [[i32; 2]; 2], s: RoughnessTensor) -> RoughnessTensor {
    let ms = |row: [i32; 2]| {
        [
            row[0] as f32 * s.a + row[1] as f32 * s.c,
            row[0] as f32 * s.c + row[1] as f32 * s.b,
        ]
    };
    let (r0, r1) = (ms(m[0]), ms(m[1]));
    let dot = |r: [f32; 2], row: [i32; 2]| r[0] * row[0] as f32 + r[1] * row[1] as f32;
    RoughnessTensor {
        a: dot(r0, m[0]),
        b: dot(r1, m[1]),
        c: dot(r0, m[1]),
    }
}

/// `tile` (square) transformed by `sym`.
pub fn transform(tile: &Material, sym: Symmetry) -> Material {
    assert_eq!(
        tile.width, tile.height,
        "symmetries of the square need a square tile"
    );
    let n = tile.width as i64;
    let m = sym.matrix();
    let mut out = tile.clone();
    for row in 0..n {
        for x in 0..n {
            // Texel centre in doubled coordinates (integers), Y up.
            let p = [2 * x + 1 - n, n - 2 * row - 1];
            let q = [
                m[0][0] as i64 * p[0] + m[0][1] as i64 * p[1],
                m[1][0] as i64 * p[0] + m[1][1] as i64 * p[1],
            ];
            let (x2, row2) = ((q[0] + n - 1) / 2, (n - 1 - q[1]) / 2);
            let (src, dst) = ((row * n + x) as usize, (row2 * n + x2) as usize);
            let v = tile.normal[src];
            let t = apply(m, [v[0], v[1]]);
            out.normal[dst] = [t[0], t[1], v[2]];
            out.roughness[dst] = transform_tensor(m, tile.roughness[src]);
            out.base_color[dst] = tile.base_color[src];
            out.metallic[dst] = tile.metallic[src];
            out.height_map[dst] = tile.height_map[src];
        }
    }
    out
}

/// `tile` with each normal's slopes (nx / nz, ny / nz) multiplied by
/// `strength`; color, roughness, metallic and height stay.
pub fn scale_relief(tile: &Material, strength: f32) -> Material {
    let mut out = tile.clone();
    for n in &mut out.normal {
        let v = Vec3::new(n[0] * strength, n[1] * strength, n[2]).normalize();
        *n = v.to_array();
    }
    out
}

/// `tile` with each roughness tensor multiplied by `strength`, so that every
/// eigen-roughness (alpha) is, then projected back onto the valid tensors
/// ([`project`]: eigenvalues in [ALPHA_EPS, 1]). Color, normals, metallic
/// and height stay.
pub fn scale_roughness(tile: &Material, strength: f32) -> Material {
    let mut out = tile.clone();
    for s in &mut out.roughness {
        *s = project(RoughnessTensor {
            a: s.a * strength,
            b: s.b * strength,
            c: s.c * strength,
        });
    }
    out
}

/// Each texel's slope length |(nx, ny)| / nz, which the symmetries keep and
/// [`scale_relief`] multiplies.
#[cfg(test)]
pub(crate) fn slopes(m: &Material) -> Vec<f32> {
    m.normal
        .iter()
        .map(|n| (n[0] * n[0] + n[1] * n[1]).sqrt() / n[2])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use matmip::material::procedural::{bricks, normals_from_height};
    use matmip::material::{EdgeMode, ALPHA_EPS};

    #[test]
    fn the_eight_are_distinct_and_close_under_composition() {
        let mats: Vec<_> = Symmetry::all().iter().map(|s| s.matrix()).collect();
        for (i, a) in mats.iter().enumerate() {
            assert!(mats[i + 1..].iter().all(|b| b != a));
        }
        let t = bricks(32, 32, 1);
        for s in Symmetry::all() {
            let mut x = t.clone();
            let order = if s.mirror { 2 } else { 4 };
            for _ in 0..order {
                x = transform(&x, s);
            }
            assert_eq!(x, t, "{s:?} has order {order}");
        }
    }

    #[test]
    fn transformed_normals_match_the_transformed_height() {
        // Normals made from a height map by central differences; transforming
        // both and recomputing the normals from the new height must agree.
        let t = bricks(32, 32, 5);
        for s in Symmetry::all() {
            let x = transform(&t, s);
            let fresh =
                normals_from_height(32, 32, &x.height_map, 8.0 * 32.0 / 512.0, EdgeMode::Repeat);
            for (a, b) in fresh.iter().zip(&x.normal) {
                assert!(
                    (0..3).all(|k| (a[k] - b[k]).abs() < 1e-5),
                    "{s:?}: {a:?} vs {b:?}"
                );
            }
        }
    }

    #[test]
    fn tensors_follow_the_spec_and_keep_their_eigenvalues() {
        let s = RoughnessTensor {
            a: 0.3,
            b: 0.1,
            c: 0.05,
        };
        let mirror = transform_tensor(
            Symmetry {
                mirror: true,
                quarter_turns: 0,
            }
            .matrix(),
            s,
        );
        assert_eq!(
            mirror,
            RoughnessTensor {
                a: 0.3,
                b: 0.1,
                c: -0.05
            }
        );
        let quarter = transform_tensor(
            Symmetry {
                mirror: false,
                quarter_turns: 1,
            }
            .matrix(),
            s,
        );
        assert_eq!(
            quarter,
            RoughnessTensor {
                a: 0.1,
                b: 0.3,
                c: -0.05
            }
        );
        for sym in Symmetry::all() {
            let t = transform_tensor(sym.matrix(), s);
            assert!(
                (t.a + t.b - (s.a + s.b)).abs() < 1e-7
                    && ((t.a * t.b - t.c * t.c) - (s.a * s.b - s.c * s.c)).abs() < 1e-7
            );
        }
    }

    #[test]
    fn relief_scales_every_slope_and_keeps_the_rest() {
        let t = bricks(32, 32, 1);
        for strength in [0.5, 1.0, 2.0] {
            let r = scale_relief(&t, strength);
            for (i, (a, b)) in slopes(&t).iter().zip(slopes(&r)).enumerate() {
                assert!(
                    (b - strength * a).abs() <= 1e-4 * (1.0 + a),
                    "texel {i}: slope {a} x {strength} gave {b}"
                );
                let n = r.normal[i];
                assert!(((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-5);
            }
            assert_eq!(
                (&r.base_color, &r.roughness, &r.metallic, &r.height_map),
                (&t.base_color, &t.roughness, &t.metallic, &t.height_map)
            );
        }
    }

    #[test]
    fn roughness_scales_every_alpha_within_its_range_and_keeps_the_rest() {
        let t = bricks(32, 32, 1);
        for strength in [0.5, 1.0, 2.0] {
            let r = scale_roughness(&t, strength);
            for (i, (a, b)) in t.roughness.iter().zip(&r.roughness).enumerate() {
                let want = (a.a * strength).clamp(ALPHA_EPS, 1.0);
                assert!(
                    (b.a - want).abs() <= 1e-6,
                    "texel {i}: alpha {} x {strength} gave {}",
                    a.a,
                    b.a
                );
                assert!(b.a * b.b >= b.c * b.c);
            }
            assert_eq!(
                (&r.base_color, &r.normal, &r.metallic, &r.height_map),
                (&t.base_color, &t.normal, &t.metallic, &t.height_map)
            );
        }
        let anisotropic = Material {
            roughness: vec![
                RoughnessTensor {
                    a: 0.6,
                    b: 0.4,
                    c: 0.45
                };
                32 * 32
            ],
            ..t
        };
        let r = scale_roughness(&anisotropic, 2.0);
        assert!(r
            .roughness
            .iter()
            .all(|s| s.a == 1.0 && s.b == 0.8 && s.c * s.c <= s.a * s.b * (1.0 + 1e-6)));
    }
}
