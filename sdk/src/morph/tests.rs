//! Properties of the CPU morph pass (docs/morph.md).

use glam::{Vec2, Vec3};

use super::*;
use crate::material::linear_to_srgb;
use crate::material::procedural::{generate, Pattern};

fn wavy_grid(n: usize, amount: f32) -> Grid {
    let mut g = Grid::identity(n);
    let tau = std::f32::consts::TAU;
    g.nodes.iter_mut().for_each(|p| {
        let s = (tau * p.x * 0.5).sin() * (tau * p.y * 0.5).sin();
        *p += amount * s * Vec2::new((tau * p.y).cos(), (tau * p.x).sin());
    });
    g
}

fn pair(grid: Grid) -> Pair {
    Pair::new(
        generate(Pattern::Bricks, 64, 64, 1),
        generate(Pattern::Cellular, 64, 64, 2),
        grid,
        ColorSpace::Rgb,
    )
}

fn srgb_error(a: &Material, b: &Material) -> f32 {
    a.base_color
        .iter()
        .zip(&b.base_color)
        .flat_map(|(x, y)| (0..3).map(move |i| (linear_to_srgb(x[i]) - linear_to_srgb(y[i])).abs()))
        .fold(0.0, f32::max)
}

fn worst_normal_angle(a: &Material, b: &Material) -> f32 {
    a.normal
        .iter()
        .zip(&b.normal)
        .map(|(x, y)| {
            Vec3::from(*x)
                .dot(Vec3::from(*y))
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees()
        })
        .fold(0.0, f32::max)
}

#[test]
fn alpha_zero_returns_a_within_one_code_value() {
    let p = pair(wavy_grid(9, 0.03));
    let out = morph_cpu(&p, &Alpha::Uniform(0.0)).expect("morph");
    let a = &p.a.material;
    assert!(
        srgb_error(&out, a) <= 1.0 / 255.0,
        "color {}",
        srgb_error(&out, a) * 255.0
    );
    assert!(
        worst_normal_angle(&out, a) < 0.05,
        "normal {} degrees",
        worst_normal_angle(&out, a)
    );
    assert!(out
        .height_map
        .iter()
        .zip(&a.height_map)
        .all(|(x, y)| (x - y).abs() < 1e-5));
    assert!(out
        .metallic
        .iter()
        .zip(&a.metallic)
        .all(|(x, y)| (x - y).abs() < 1e-5));
}

#[test]
fn alpha_one_returns_b_within_resampling_error() {
    let p = pair(wavy_grid(9, 0.03));
    let out = morph_cpu(&p, &Alpha::Uniform(1.0)).expect("morph");
    let b = &p.b.material;
    assert!(
        srgb_error(&out, b) <= 1.0 / 255.0,
        "color {}",
        srgb_error(&out, b) * 255.0
    );
    assert!(
        worst_normal_angle(&out, b) < 0.5,
        "normal {} degrees",
        worst_normal_angle(&out, b)
    );
    assert!(out
        .height_map
        .iter()
        .zip(&b.height_map)
        .all(|(x, y)| (x - y).abs() < 1e-3));
}

#[test]
fn identity_grid_and_uniform_alpha_apply_the_per_texel_operators() {
    let p = pair(Grid::identity(5));
    let t = 0.3;
    let out = morph_cpu(&p, &Alpha::Uniform(t)).expect("morph");
    let (a, b) = (&p.a.material, &p.b.material);
    for i in 0..a.texels() {
        assert!(
            (out.metallic[i] - (a.metallic[i] + t * (b.metallic[i] - a.metallic[i]))).abs() < 1e-5
        );
        assert!(
            (out.height_map[i] - (a.height_map[i] + t * (b.height_map[i] - a.height_map[i]))).abs()
                < 1e-5
        );
        let ra = a.roughness[i].a + t * (b.roughness[i].a - a.roughness[i].a);
        assert!((out.roughness[i].a - ra).abs() < 1e-5);
        for c in 0..3 {
            let want = color::blend(
                &p.a.luts[c],
                &p.b.luts[c],
                a.base_color[i][c],
                b.base_color[i][c],
                t,
            )
            .max(0.0);
            assert!(
                (out.base_color[i][c] - want).abs() < 1e-5,
                "texel {i} channel {c}"
            );
        }
    }
}

#[test]
fn outputs_stay_in_range_and_the_halfway_albedo_keeps_its_contrast() {
    let p = pair(wavy_grid(9, 0.02));
    let out = morph_cpu(&p, &Alpha::Uniform(0.5)).expect("morph");
    assert!(out
        .normal
        .iter()
        .all(|n| (Vec3::from(*n).length() - 1.0).abs() < 1e-4 && n[2] > 0.0));
    assert!(out.metallic.iter().all(|m| (0.0..=1.0).contains(m)));
    assert!(out
        .roughness
        .iter()
        .all(|r| r.a >= 0.0 && r.b >= 0.0 && r.a * r.b - r.c * r.c >= -1e-6));
    let std_dev = |m: &Material, c: usize| {
        let v: Vec<f32> = m.base_color.iter().map(|x| x[c]).collect();
        let mean = v.iter().sum::<f32>() / v.len() as f32;
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / v.len() as f32).sqrt()
    };
    let linear = linear_blend_cpu(&p.a.material, &p.b.material, 0.5);
    for c in 0..3 {
        let inputs = 0.5 * (std_dev(&p.a.material, c) + std_dev(&p.b.material, c));
        assert!(
            std_dev(&out, c) >= 0.9 * inputs,
            "channel {c}: morph {} inputs {inputs} (linear {})",
            std_dev(&out, c),
            std_dev(&linear, c)
        );
    }
}

#[test]
fn the_inverse_warp_is_within_half_a_texel() {
    let p = pair(wavy_grid(17, 0.04));
    let map = Grey {
        width: 16,
        height: 16,
        values: (0..256).map(|i| (i % 16) as f32 / 15.0).collect(),
    };
    for alpha in [Alpha::Uniform(0.5), Alpha::Uniform(1.0), Alpha::Map(map)] {
        let mut worst = 0.0f32;
        for y in 0..64 {
            for x in 0..64 {
                let q = Vec2::new((x as f32 + 0.5) / 64.0, (y as f32 + 0.5) / 64.0);
                let p1 = pass_cpu::inverse_warp(&p, &alpha, q, p.grid.max_displacement());
                let forward = p1 + pass_cpu::alpha_at(&alpha, p1) * (p.grid.eval(p1) - p1);
                worst = worst.max(forward.distance(q) * 64.0);
            }
        }
        assert!(worst < 0.5, "{alpha:?}: {worst} texels");
    }
}

#[test]
fn a_flat_height_map_is_reported_not_warped_as_identity() {
    let flat = Material::constant(
        32,
        32,
        [0.5; 3],
        [0.0, 0.0, 1.0],
        crate::RoughnessTensor::isotropic(0.3),
        0.0,
        0.5,
    );
    let bricks = generate(Pattern::Bricks, 64, 64, 1);
    let err = warp_grid(
        &flat,
        &bricks,
        ("marble", "bricks"),
        &ContourOptions::default(),
        &TransportOptions::default(),
    )
    .unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("marble") && text.contains("height") && text.contains("color"),
        "{text}"
    );
    assert_eq!(err.kind(), crate::ErrorKind::NoContours);
}

#[test]
fn the_warp_grid_of_two_materials_improves_their_matching() {
    let a = generate(Pattern::Tiles, 128, 128, 1);
    let b = generate(Pattern::Tiles, 128, 128, 5);
    let w = warp_grid(
        &a,
        &b,
        ("a", "b"),
        &ContourOptions::default(),
        &TransportOptions {
            n: 33,
            ..Default::default()
        },
    )
    .expect("warp");
    let kept = if w.grid.reversed {
        &w.backward
    } else {
        &w.forward
    };
    assert!(kept.distortion <= w.forward.distortion.min(w.backward.distortion) + 1e-9);
    assert!(kept.matching_after < kept.matching_before, "{kept:?}");
    assert!(w.points.0 > 100 && w.points.1 > 100, "{:?}", w.points);
}
