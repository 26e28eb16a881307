//! FLIP (Andersson et al. 2020, LDR version) as a differentiable loss: the
//! metric the evaluation reports, computed the way NVIDIA's reference code
//! computes it, on batches of small images.
//!
//! - Both images go to YCxCz (linear opponent space) and are filtered by the
//!   contrast sensitivity functions at the evaluation's pixels per degree
//!   (a Gaussian for Y and Cx, a sum of two for Cz, all separable);
//! - back to linear RGB (clamped), to Hunt-adjusted CIELAB, HyAB^0.7,
//!   re-mapped to [0, 1] with FLIP's two slopes: the color error;
//! - edges and points of the unfiltered luminance (first and second
//!   Gaussian derivatives) are compared: the feature error f;
//! - the error per pixel is color^(1 - f): where the features differ, a
//!   small color error counts almost fully. This is how FLIP punishes a
//!   texel-to-texel shimmer that L1 barely sees.
//!
//! Filters run as matrix products along rows and columns, with the edge
//! pixel repeated as the reference code does. The `flip_matches_the_reference`
//! test compares this with the `nv-flip` crate's C++ FLIP.

use std::f32::consts::PI;

use burn::prelude::*;

use crate::render::V3;

/// FLIP's constants (the reference code's names in brackets).
const QC: f32 = 0.7; // gqc
const PC: f32 = 0.4; // gpc
const PT: f32 = 0.95; // gpt
const GW: f32 = 0.082; // gw
const QF: f32 = 0.5; // gqf
/// Contrast sensitivity Gaussians (a, b) of Y, Cx and the two of Cz.
const CSF_Y: (f32, f32) = (1.0, 0.0047);
const CSF_CX: (f32, f32) = (1.0, 0.0053);
const CSF_CZ: [(f32, f32); 2] = [(34.1, 0.04), (13.5, 0.025)];
/// The D65 white of the reference code.
const WHITE: [f32; 3] = [0.950_428_5, 1.0, 1.088_900_4];
/// Keeps square roots, logarithms and powers differentiable at 0.
const FLOOR: f32 = 1e-6;

/// Linear sRGB to XYZ (D65), the reference code's matrix.
const RGB_TO_XYZ: [[f32; 3]; 3] = [
    [
        10135552.0 / 24577794.0,
        8788810.0 / 24577794.0,
        4435075.0 / 24577794.0,
    ],
    [
        2613072.0 / 12288897.0,
        8788810.0 / 12288897.0,
        887015.0 / 12288897.0,
    ],
    [
        1425312.0 / 73733382.0,
        8788810.0 / 73733382.0,
        70074185.0 / 73733382.0,
    ],
];
/// XYZ to linear sRGB (D65).
const XYZ_TO_RGB: [[f32; 3]; 3] = [
    [3.241_003_3, -1.537_398_9, -0.498_615_87],
    [-0.969_224_3, 1.875_930_1, 0.041_554_224],
    [0.055_639_423, -0.204_011_2, 1.057_148_9],
];

fn mix<const D: usize>(m: &[[f32; 3]; 3], c: &V3<D>) -> V3<D> {
    let row = |r: [f32; 3]| c.x.clone() * r[0] + c.y.clone() * r[1] + c.z.clone() * r[2];
    V3 {
        x: row(m[0]),
        y: row(m[1]),
        z: row(m[2]),
    }
}

/// The 1-D weights of a separable filter, radius from its first tap.
struct Taps(Vec<f32>);

impl Taps {
    /// The spatial CSF Gaussian (a, b) at `ppd`, over `radius` pixels;
    /// `sqrt`: the square root form used to separate a sum of Gaussians.
    fn csf(a: f32, b: f32, ppd: f32, radius: usize, sqrt: bool) -> Taps {
        Taps(
            (0..=2 * radius)
                .map(|i| {
                    let x = (i as f32 - radius as f32) / ppd;
                    let g = a * (PI / b).sqrt();
                    let g = if sqrt { g.sqrt() } else { g };
                    g * (-PI * PI * x * x / b).exp()
                })
                .collect(),
        )
    }

    fn scaled(self, s: f32) -> Taps {
        Taps(self.0.into_iter().map(|w| w * s).collect())
    }

    fn sum(&self) -> f32 {
        self.0.iter().sum()
    }

    /// The n x n matrix that applies the taps to n samples, repeating the edge.
    fn matrix(&self, n: usize, device: &Device) -> Tensor<2> {
        let radius = self.0.len() / 2;
        let mut m = vec![0.0f32; n * n];
        for i in 0..n {
            for (k, &w) in self.0.iter().enumerate() {
                let j = (i as isize + k as isize - radius as isize).clamp(0, n as isize - 1);
                m[i * n + j as usize] += w;
            }
        }
        Tensor::<1>::from_floats(m.as_slice(), device).reshape([n, n])
    }
}

/// Applies `rows` down the rows and `columns` along the columns of
/// [tiles, pairs, rows, columns] images.
fn separable(t: Tensor<4>, rows: &Taps, columns: &Taps) -> Tensor<4> {
    let [a, b, r, c] = t.dims();
    let device = t.device();
    let t = t
        .reshape([a * b * r, c])
        .matmul(columns.matrix(c, &device).transpose())
        .reshape([a, b, r, c])
        .swap_dims(2, 3)
        .reshape([a * b * c, r])
        .matmul(rows.matrix(r, &device).transpose())
        .reshape([a, b, c, r]);
    t.swap_dims(2, 3)
}

/// The filters at one pixels-per-degree.
struct Filters {
    y: Taps,
    cx: Taps,
    cz: [Taps; 2],
    gauss: Taps,
    edge: Taps,
    point: Taps,
}

impl Filters {
    fn new(ppd: f32) -> Filters {
        let widest = [CSF_Y.1, CSF_CX.1, CSF_CZ[0].1, CSF_CZ[1].1]
            .into_iter()
            .fold(0.0f32, f32::max);
        let radius = (3.0 * (widest / (2.0 * PI * PI)).sqrt() * ppd).ceil() as usize;
        let unit = |t: Taps| {
            let s = t.sum();
            t.scaled(1.0 / s)
        };
        let cz = CSF_CZ.map(|(a, b)| Taps::csf(a, b, ppd, radius, true));
        let cz_norm = 1.0 / (cz[0].sum().powi(2) + cz[1].sum().powi(2)).sqrt();
        let [cz0, cz1] = cz;
        // Feature detectors: a Gaussian and its first and second derivatives,
        // each sign of a derivative normalised to sum to +-1.
        let sigma = 0.5 * GW * ppd;
        let r = (3.0 * sigma).ceil() as isize;
        let xs: Vec<f32> = (-r..=r).map(|x| x as f32).collect();
        let g: Vec<f32> = xs
            .iter()
            .map(|x| (-x * x / (2.0 * sigma * sigma)).exp())
            .collect();
        let signed = |v: Vec<f32>| {
            let pos: f32 = v.iter().filter(|w| **w > 0.0).sum();
            let neg: f32 = -v.iter().filter(|w| **w < 0.0).sum::<f32>();
            Taps(
                v.into_iter()
                    .map(|w| if w > 0.0 { w / pos } else { w / neg })
                    .collect(),
            )
        };
        let dg = xs.iter().zip(&g).map(|(x, g)| -x * g).collect();
        let ddg = xs
            .iter()
            .zip(&g)
            .map(|(x, g)| (x * x / (sigma * sigma) - 1.0) * g)
            .collect();
        Filters {
            y: unit(Taps::csf(CSF_Y.0, CSF_Y.1, ppd, radius, false)),
            cx: unit(Taps::csf(CSF_CX.0, CSF_CX.1, ppd, radius, false)),
            cz: [cz0.scaled(cz_norm), cz1.scaled(cz_norm)],
            gauss: unit(Taps(g)),
            edge: signed(dg),
            point: signed(ddg),
        }
    }
}

/// YCxCz of linear RGB.
fn ycxcz(c: &V3<4>) -> V3<4> {
    let xyz = mix(&RGB_TO_XYZ, c);
    let (x, y, z) = (xyz.x / WHITE[0], xyz.y, xyz.z / WHITE[2]);
    V3 {
        x: y.clone() * 116.0 - 16.0,
        y: (x - y.clone()) * 500.0,
        z: (y - z) * 200.0,
    }
}

/// Linear RGB of YCxCz, clamped to [0, 1].
fn rgb_of_ycxcz(c: V3<4>) -> V3<4> {
    let y = (c.x + 16.0) / 116.0;
    let x = (y.clone() + c.y / 500.0) * WHITE[0];
    let z = (y.clone() - c.z / 200.0) * WHITE[2];
    let rgb = mix(&XYZ_TO_RGB, &V3 { x, y, z });
    V3 {
        x: rgb.x.clamp(0.0, 1.0),
        y: rgb.y.clamp(0.0, 1.0),
        z: rgb.z.clamp(0.0, 1.0),
    }
}

/// CIELAB's f(t).
fn lab_f(t: Tensor<4>) -> Tensor<4> {
    let delta: f32 = 6.0 / 29.0;
    let cube = delta * delta * delta;
    let linear = t.clone() / (3.0 * delta * delta) + 4.0 / 29.0;
    t.clone()
        .clamp_min(cube)
        .powf_scalar(1.0 / 3.0)
        .mask_where(t.lower_equal_elem(cube), linear)
}

/// Hunt-adjusted CIELAB of linear RGB.
pub(crate) fn hunt_lab(c: &V3<4>) -> V3<4> {
    let xyz = mix(&RGB_TO_XYZ, c);
    let fx = lab_f(xyz.x / WHITE[0]);
    let fy = lab_f(xyz.y);
    let fz = lab_f(xyz.z / WHITE[2]);
    let l = fy.clone() * 116.0 - 16.0;
    V3 {
        x: l.clone(),
        y: (fx - fy.clone()) * 500.0 * l.clone() / 100.0,
        z: (fy - fz) * 200.0 * l / 100.0,
    }
}

/// HyAB^qc of two Hunt-adjusted CIELAB colors (a small floor keeps it differentiable).
pub(crate) fn compressed_hyab(p: &V3<4>, g: &V3<4>) -> Tensor<4> {
    let chroma = ((p.y.clone() - g.y.clone()).powi_scalar(2)
        + (p.z.clone() - g.z.clone()).powi_scalar(2)
        + FLOOR)
        .sqrt();
    ((p.x.clone() - g.x.clone()).abs() + chroma).powf_scalar(QC)
}

/// FLIP's largest color difference, green against blue.
pub(crate) fn largest_difference() -> f32 {
    let lab = |rgb: [f32; 3]| {
        let f = |t: f32| {
            let d: f32 = 6.0 / 29.0;
            if t > d * d * d {
                t.cbrt()
            } else {
                t / (3.0 * d * d) + 4.0 / 29.0
            }
        };
        let xyz = RGB_TO_XYZ.map(|r| r[0] * rgb[0] + r[1] * rgb[1] + r[2] * rgb[2]);
        let (fx, fy, fz) = (f(xyz[0] / WHITE[0]), f(xyz[1]), f(xyz[2] / WHITE[2]));
        let l = 116.0 * fy - 16.0;
        [
            l,
            500.0 * (fx - fy) * l / 100.0,
            200.0 * (fy - fz) * l / 100.0,
        ]
    };
    let (g, b) = (lab([0.0, 1.0, 0.0]), lab([0.0, 0.0, 1.0]));
    ((g[0] - b[0]).abs() + ((g[1] - b[1]).powi(2) + (g[2] - b[2]).powi(2)).sqrt()).powf(QC)
}

/// FLIP's color error per pixel, in [0, 1].
fn color_error(f: &Filters, p: &V3<4>, g: &V3<4>) -> Tensor<4> {
    let filtered = |c: &V3<4>| {
        let o = ycxcz(c);
        let cz = separable(o.z.clone(), &f.cz[0], &f.cz[0]) + separable(o.z, &f.cz[1], &f.cz[1]);
        hunt_lab(&rgb_of_ycxcz(V3 {
            x: separable(o.x, &f.y, &f.y),
            y: separable(o.y, &f.cx, &f.cx),
            z: cz,
        }))
    };
    let e = compressed_hyab(&filtered(p), &filtered(g));
    let cmax = largest_difference();
    let knee = PC * cmax;
    let low = e.clone() * (PT / knee);
    let high = (e.clone() - knee) * ((1.0 - PT) / (cmax - knee)) + PT;
    low.mask_where(e.greater_equal_elem(knee), high)
}

/// Edge and point strength of the luminance of linear RGB.
fn features(f: &Filters, c: &V3<4>) -> (Tensor<4>, Tensor<4>) {
    let y = mix(&RGB_TO_XYZ, c).y;
    let dx = separable(y.clone(), &f.gauss, &f.edge);
    let dy = separable(y.clone(), &f.edge, &f.gauss);
    let ddx = separable(y.clone(), &f.gauss, &f.point);
    let ddy = separable(y, &f.point, &f.gauss);
    let length = |a: Tensor<4>, b: Tensor<4>| (a.powi_scalar(2) + b.powi_scalar(2) + FLOOR).sqrt();
    (length(dx, dy), length(ddx, ddy))
}

/// The mean FLIP error of test images `p` against references `g`: linear
/// RGB in [0, 1], [tiles, pairs, rows, columns], at `ppd` pixels per degree.
pub fn flip(p: &V3<4>, g: &V3<4>, ppd: f32) -> Tensor<1> {
    flip_map(p, g, ppd).mean()
}

/// FLIP's error per pixel of [`flip`]'s images.
pub fn flip_map(p: &V3<4>, g: &V3<4>, ppd: f32) -> Tensor<4> {
    let f = Filters::new(ppd);
    let color = color_error(&f, p, g);
    let ((edge_p, point_p), (edge_g, point_g)) = (features(&f, p), features(&f, g));
    let feature = ((edge_p - edge_g).abs().max_pair((point_p - point_g).abs())
        * std::f32::consts::FRAC_1_SQRT_2
        + FLOOR)
        .powf_scalar(QF);
    ((feature.neg() + 1.0) * color.clamp_min(FLOOR).log()).exp()
}
