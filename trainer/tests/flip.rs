//! The differentiable FLIP of the loss against NVIDIA's C++ FLIP (the
//! `nv-flip` crate, which `matmip eval` reports), on the same 8-bit images.

use burn::prelude::*;
use matmip::eval::metrics::{flip_map, FLIP_PIXELS_PER_DEGREE};
use matmip::material::srgb_to_linear;
use matmip_trainer::data::Rng;
use matmip_trainer::flip::flip;
use matmip_trainer::render::V3;
use matmip_trainer::scalar;

/// A smooth random image with sharp features, as sRGB bytes.
fn image(side: usize, rng: &mut Rng) -> Vec<u8> {
    let phase: Vec<f32> = (0..9)
        .map(|_| std::f32::consts::TAU * rng.uniform())
        .collect();
    (0..side * side)
        .flat_map(|i| {
            let (x, y) = (
                (i % side) as f32 / side as f32,
                (i / side) as f32 / side as f32,
            );
            let spot = if ((x - 0.5).abs() + (y - 0.3).abs()) < 0.1 {
                0.6
            } else {
                0.0
            };
            [0, 1, 2].map(|c| {
                let v = 0.5
                    + 0.3 * (7.0 * x + phase[3 * c]).sin() * (5.0 * y + phase[3 * c + 1]).cos()
                    + 0.15 * (31.0 * (x + y) + phase[3 * c + 2]).sin()
                    + spot;
                (v.clamp(0.0, 1.0) * 255.0).round() as u8
            })
        })
        .collect()
}

/// Channels of sRGB bytes as linear [1, 1, side, side] tensors.
fn linear(bytes: &[u8], side: usize, device: &Device) -> V3<4> {
    let plane = |c: usize| {
        let v: Vec<f32> = bytes
            .chunks(3)
            .map(|p| srgb_to_linear(p[c] as f32 / 255.0))
            .collect();
        Tensor::<1>::from_floats(v.as_slice(), device).reshape([1, 1, side, side])
    };
    V3 {
        x: plane(0),
        y: plane(1),
        z: plane(2),
    }
}

#[test]
fn flip_matches_the_reference() {
    let device = matmip_trainer::cpu_device();
    let mut rng = Rng(11);
    for side in [1usize, 4, 16, 48] {
        let (reference, test) = (image(side, &mut rng), image(side, &mut rng));
        let map = flip_map(&reference, &test, side as u32, side as u32);
        let expected = map.iter().sum::<f32>() / map.len() as f32;
        let ours = flip(
            &linear(&test, side, &device),
            &linear(&reference, side, &device),
            FLIP_PIXELS_PER_DEGREE,
        );
        let ours = scalar(ours);
        eprintln!("{side}x{side}: ours {ours}, reference {expected}");
        assert!(
            (ours - expected).abs() < 5e-4,
            "{side}x{side}: ours {ours}, reference {expected}"
        );
    }
}
