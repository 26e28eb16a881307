//! Histogram-aware color blending (MatMorpher Algorithm 1, after Burley's
//! histogram-preserving blending, JCGT 2019): each color channel goes
//! through its material's gaussianisation G = T^-1 o CDF, the gaussians are
//! blended with variance-preserving weights and soft-clipped, and the result
//! comes back through each material's inverse CDF.
//!
//! T is the CDF of a Gaussian of mean 0.5 and sigma 1/6 truncated to [0, 1].
//! The CDF of a channel is the piecewise-linear curve through its distinct
//! values at their mid-ranks, so a gappy histogram (8-bit data has at most
//! 256 values) maps its gaps linearly between the neighbouring values
//! instead of snapping them to a bin (the reference viewer's nearest lookup).
//! Both curves are tabulated as LUTs of [`LUT_SIZE`] uniform samples of
//! [0, 1] and read with linear interpolation (CPU and GPU alike).

use crate::material::{luminance, BT709};

/// Samples per LUT (16384 intervals: the round trip of a continuous
/// channel stays well under one 8-bit sRGB code value).
pub const LUT_SIZE: usize = 16385;
const MEAN: f64 = 0.5;
const SIGMA: f64 = 1.0 / 6.0;

/// Which color space the histogram path works in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ColorSpace {
    /// R, G and B each through the histogram path.
    #[default]
    Rgb,
    /// Only Y through the histogram path; Cb and Cr blend linearly.
    YCbCr,
}

impl ColorSpace {
    /// Channels that go through the histogram path.
    pub fn histogram_channels(self) -> usize {
        match self {
            ColorSpace::Rgb => 3,
            ColorSpace::YCbCr => 1,
        }
    }
}

/// B - Y and R - Y scale to Cb and Cr by these divisors, 2 (1 - weight),
/// so that both span [-0.5, 0.5].
const CB_SCALE: f32 = 2.0 * (1.0 - BT709[2]);
const CR_SCALE: f32 = 2.0 * (1.0 - BT709[0]);

/// Linear RGB to Y'CbCr (BT.709 weights, Cb and Cr offset by 0.5).
pub fn to_ycbcr(c: [f32; 3]) -> [f32; 3] {
    let y = luminance(c);
    [y, (c[2] - y) / CB_SCALE + 0.5, (c[0] - y) / CR_SCALE + 0.5]
}

/// The inverse of [`to_ycbcr`].
pub fn from_ycbcr(v: [f32; 3]) -> [f32; 3] {
    let (y, cb, cr) = (v[0], v[1] - 0.5, v[2] - 0.5);
    let r = y + CR_SCALE * cr;
    let b = y + CB_SCALE * cb;
    let g = (y - BT709[0] * r - BT709[2] * b) / BT709[1];
    [r, g, b]
}

/// erf by Abramowitz & Stegun 7.1.26 (absolute error < 1.5e-7).
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let y = 1.0 - poly * (-x * x).exp();
    y.copysign(x)
}

fn phi(x: f64) -> f64 {
    0.5 * (1.0 + erf(x / std::f64::consts::SQRT_2))
}

/// T: the truncated Gaussian's CDF on [0, 1].
fn truncated_cdf(g: f64) -> f64 {
    let (lo, hi) = (phi(-MEAN / SIGMA), phi((1.0 - MEAN) / SIGMA));
    ((phi((g.clamp(0.0, 1.0) - MEAN) / SIGMA) - lo) / (hi - lo)).clamp(0.0, 1.0)
}

/// T^-1 by bisection.
fn truncated_inverse(u: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if truncated_cdf(mid) < u {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The piecewise-linear curve through `xs` (increasing) -> `ys` at `x`.
fn piecewise(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let i = xs.partition_point(|&v| v <= x);
    if i == 0 {
        return ys[0];
    }
    if i == xs.len() {
        return ys[xs.len() - 1];
    }
    let t = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
    ys[i - 1] + t * (ys[i] - ys[i - 1])
}

/// Reads a LUT of [`LUT_SIZE`] samples of [0, 1] at `x` (clamped).
pub fn lookup(lut: &[f32], x: f32) -> f32 {
    let u = x.clamp(0.0, 1.0) * (lut.len() - 1) as f32;
    let i = (u as usize).min(lut.len() - 2);
    let t = u - i as f32;
    lut[i] + t * (lut[i + 1] - lut[i])
}

/// The two LUTs of one channel.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelLuts {
    /// x -> G(x) = T^-1(CDF(x)).
    pub gaussianise: Vec<f32>,
    /// g -> CDF^-1(T(g)).
    pub inverse: Vec<f32>,
}

impl ChannelLuts {
    /// The LUTs of `values` (clamped to [0, 1]; at least one value).
    pub fn of(values: impl Iterator<Item = f32>) -> ChannelLuts {
        let mut sorted: Vec<f64> = values.map(|v| v.clamp(0.0, 1.0) as f64).collect();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len().max(1) as f64;
        // Distinct values at their mid-ranks, closed by (0, 0) and (1, 1).
        let (mut xs, mut us) = (vec![], vec![]);
        let mut i = 0;
        while i < sorted.len() {
            let j = sorted[i..].partition_point(|&v| v <= sorted[i]) + i;
            xs.push(sorted[i]);
            us.push(0.5 * (i + j) as f64 / n);
            i = j;
        }
        if xs.first().is_none_or(|&x| x > 0.0) {
            xs.insert(0, 0.0);
            us.insert(0, 0.0);
        }
        if xs.last().is_some_and(|&x| x < 1.0) {
            xs.push(1.0);
            us.push(1.0);
        }
        let sample = |j: usize| j as f64 / (LUT_SIZE - 1) as f64;
        ChannelLuts {
            gaussianise: (0..LUT_SIZE)
                .map(|j| truncated_inverse(piecewise(&xs, &us, sample(j))) as f32)
                .collect(),
            inverse: (0..LUT_SIZE)
                .map(|j| piecewise(&us, &xs, truncated_cdf(sample(j))) as f32)
                .collect(),
        }
    }
}

/// Burley's soft-clipped contrast: the variance-preserving rescale
/// (g - 0.5) / W + 0.5 near the middle, bent smoothly into [0, 1]; identity
/// at W = 1.
pub fn soft_clip(g: f32, w: f32) -> f32 {
    let u = if g > 0.5 { 1.0 - g } else { g };
    let r = if u >= 0.5 - 0.25 * w {
        (u - 0.5) / w + 0.5
    } else if w >= 2.0 / 3.0 {
        let v = u / (2.0 - w);
        8.0 * (1.0 / w - 1.0) * v * v + (3.0 - 2.0 / w) * v
    } else if u >= 0.5 - 0.75 * w {
        let v = (u - (0.5 - 0.75 * w)) / w;
        v * v
    } else {
        0.0
    };
    if g > 0.5 {
        1.0 - r
    } else {
        r
    }
}

/// The histogram blend of one channel: `x1` of the first material and `x2`
/// of the second at ratio `alpha`.
pub fn blend(a: &ChannelLuts, b: &ChannelLuts, x1: f32, x2: f32, alpha: f32) -> f32 {
    // The ends are the inputs themselves. The LUT round trip is only close to
    // the identity: across a gap in a histogram the inverse is steep between
    // two LUT samples, and interpolating it there gives values the material
    // never had (65 codes off on a photographed color map).
    if alpha <= 0.0 {
        return x1;
    }
    if alpha >= 1.0 {
        return x2;
    }
    let g = (1.0 - alpha) * lookup(&a.gaussianise, x1) + alpha * lookup(&b.gaussianise, x2);
    let w = ((1.0 - alpha) * (1.0 - alpha) + alpha * alpha).sqrt();
    let g = soft_clip(g, w);
    (1.0 - alpha) * lookup(&a.inverse, g) + alpha * lookup(&b.inverse, g)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn std_dev(v: &[f32]) -> f32 {
        let mean = v.iter().sum::<f32>() / v.len() as f32;
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / v.len() as f32).sqrt()
    }

    #[test]
    fn the_round_trip_of_gappy_8_bit_data_is_within_a_tenth_of_a_code_value() {
        // Only even codes occur: a gappy histogram.
        let values: Vec<f32> = (0..10_000)
            .map(|i| ((i * 37 % 128) * 2) as f32 / 255.0)
            .collect();
        let luts = ChannelLuts::of(values.iter().copied());
        for &x in &values {
            let back = lookup(&luts.inverse, lookup(&luts.gaussianise, x));
            assert!((back - x).abs() < 0.1 / 255.0, "{x} -> {back}");
        }
        // A value inside a gap lands between its neighbours, not on a bin.
        let mid = lookup(&luts.inverse, lookup(&luts.gaussianise, 3.0 / 255.0));
        assert!(mid > 2.2 / 255.0 && mid < 3.8 / 255.0, "{}", mid * 255.0);
    }

    #[test]
    fn the_ends_of_a_blend_are_exactly_the_inputs() {
        // Two clusters of 8-bit codes with a wide gap between them.
        let codes: Vec<f32> = (0..4096)
            .map(|i| if i % 7 == 0 { 230 + i % 5 } else { 20 + i % 40 } as f32 / 255.0)
            .collect();
        let a = ChannelLuts::of(codes.iter().copied());
        let b = ChannelLuts::of(codes.iter().rev().map(|v| 1.0 - v));
        for (&x1, &x2) in codes.iter().zip(codes.iter().rev()) {
            assert_eq!(blend(&a, &b, x1, x2, 0.0), x1);
            assert_eq!(blend(&a, &b, x1, x2, 1.0), x2);
        }
    }

    #[test]
    fn soft_clip_is_continuous_identity_at_one_and_stays_in_range() {
        for w in [1.0f32, 0.9, 0.75, std::f32::consts::FRAC_1_SQRT_2, 0.6, 0.5] {
            let mut last = soft_clip(0.0, w);
            for i in 1..=1000 {
                let g = i as f32 / 1000.0;
                let v = soft_clip(g, w);
                assert!(
                    (0.0..=1.0).contains(&v) && v >= last - 1e-6 && v - last < 0.01,
                    "w {w} g {g}: {v} after {last}"
                );
                last = v;
                if w == 1.0 {
                    assert!((v - g).abs() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn the_halfway_blend_keeps_contrast_where_a_linear_blend_loses_it() {
        // Two independent textures of the same distribution.
        let a: Vec<f32> = (0..20_000u32)
            .map(|i| ((i.wrapping_mul(2_654_435_761) >> 8) % 1000) as f32 / 1000.0)
            .collect();
        let b: Vec<f32> = (0..20_000u32)
            .map(|i| ((i.wrapping_mul(40_503) >> 3) % 997) as f32 / 997.0)
            .collect();
        let (la, lb) = (
            ChannelLuts::of(a.iter().copied()),
            ChannelLuts::of(b.iter().copied()),
        );
        let morph: Vec<f32> = a
            .iter()
            .zip(&b)
            .map(|(&x, &y)| blend(&la, &lb, x, y, 0.5))
            .collect();
        let linear: Vec<f32> = a.iter().zip(&b).map(|(&x, &y)| 0.5 * (x + y)).collect();
        let inputs = 0.5 * (std_dev(&a) + std_dev(&b));
        assert!(
            std_dev(&morph) >= 0.9 * inputs,
            "morph {} inputs {inputs}",
            std_dev(&morph)
        );
        assert!(
            std_dev(&linear) < 0.8 * inputs,
            "linear {} inputs {inputs}",
            std_dev(&linear)
        );
    }

    #[test]
    fn ycbcr_round_trips() {
        let c = [0.2, 0.7, 0.4];
        let back = from_ycbcr(to_ycbcr(c));
        assert!(c.iter().zip(&back).all(|(a, b)| (a - b).abs() < 1e-5));
    }
}
