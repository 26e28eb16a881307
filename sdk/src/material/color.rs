//! The exact sRGB transfer curve (IEC 61966-2-1), not a 2.2 power, and
//! luminance.

use crate::shader_ids::{LUMA_B, LUMA_G, LUMA_R};

/// sRGB-encoded value in [0, 1] to linear.
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// The BT.709 luminance weights of linear R, G and B.
pub const BT709: [f32; 3] = [LUMA_R, LUMA_G, LUMA_B];

/// Luminance of linear RGB (BT.709 weights, shaders/reflectance.glsl).
pub fn luminance(c: [f32; 3]) -> f32 {
    BT709[0] * c[0] + BT709[1] * c[1] + BT709[2] * c[2]
}

/// Linear value in [0, 1] to sRGB-encoded.
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.0031308 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_every_8_bit_code() {
        for code in 0..=255u32 {
            let v = code as f32 / 255.0;
            let back = linear_to_srgb(srgb_to_linear(v));
            assert!((back - v).abs() < 1e-5, "code {code}: {v} -> {back}");
        }
    }

    #[test]
    fn matches_the_standard_at_known_points() {
        // 0.5 sRGB is 0.21404 linear; the curve is continuous at the knee.
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
        assert!((srgb_to_linear(0.04045) - 0.04045 / 12.92).abs() < 1e-9);
        assert!((linear_to_srgb(1.0) - 1.0).abs() < 1e-6);
        // Not a gamma 2.2 curve: that would give 0.2176.
        assert!((srgb_to_linear(0.5) - 0.5f32.powf(2.2)).abs() > 3e-3);
    }
}
