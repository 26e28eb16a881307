//! The trainer's differentiable renderer against the SDK's BRDF on random
//! inputs: the loss and the evaluation must measure the same thing.

use burn::prelude::*;
use glam::Vec3;
use matmip::brdf::tensor::from_directional;
use matmip::brdf::{radiance, BrdfModel, PointLight, Surface};
use matmip::eval::protocol::uniform_hemisphere;
use matmip_trainer::floats;
use matmip_trainer::render::{self, Texels, V3};

struct Rng(u32);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (self.0 >> 8) as f32 / (1u32 << 24) as f32
    }
}

fn tensor(v: Vec<f32>, device: &Device) -> Tensor<1> {
    let n = v.len();
    Tensor::from_data(TensorData::new(v, [n]), device)
}

fn v3(v: &[Vec3], device: &Device) -> V3<1> {
    V3 {
        x: tensor(v.iter().map(|p| p.x).collect(), device),
        y: tensor(v.iter().map(|p| p.y).collect(), device),
        z: tensor(v.iter().map(|p| p.z).collect(), device),
    }
}

#[test]
fn burn_renderer_matches_the_sdk_to_1e4() {
    let device = matmip_trainer::cpu_device();
    let mut rng = Rng(5);
    let n = 4096;
    let (mut normals, mut surfaces, mut positions, mut lights, mut views, mut intensities) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for _ in 0..n {
        let nn = Vec3::new(rng.next() - 0.5, rng.next() - 0.5, 0.6 + rng.next()).normalize();
        normals.push(nn);
        surfaces.push(Surface {
            base_color: [rng.next(), rng.next(), rng.next()],
            metallic: rng.next(),
            roughness: from_directional(
                0.1 + 0.9 * rng.next(),
                0.1 + 0.9 * rng.next(),
                6.3 * rng.next(),
            ),
        });
        positions.push(Vec3::new(
            2.0 * rng.next() - 1.0,
            2.0 * rng.next() - 1.0,
            0.01 * (rng.next() - 0.5),
        ));
        lights.push(uniform_hemisphere(rng.next(), rng.next()) * 1.5);
        views.push(uniform_hemisphere(rng.next(), rng.next()));
        intensities.push(1.0 + 9.0 * rng.next());
    }
    let texels = Texels {
        normal: v3(&normals, &device),
        a: tensor(surfaces.iter().map(|s| s.roughness.a).collect(), &device),
        b: tensor(surfaces.iter().map(|s| s.roughness.b).collect(), &device),
        c: tensor(surfaces.iter().map(|s| s.roughness.c).collect(), &device),
        base: v3(
            &surfaces
                .iter()
                .map(|s| Vec3::from(s.base_color))
                .collect::<Vec<_>>(),
            &device,
        ),
        metallic: tensor(surfaces.iter().map(|s| s.metallic).collect(), &device),
        position: v3(&positions, &device),
    };
    for model in [
        BrdfModel::Ggx,
        BrdfModel::Beckmann,
        BrdfModel::AshikhminShirley,
    ] {
        let out = render::radiance(
            model,
            &texels,
            &v3(&lights, &device),
            tensor(intensities.clone(), &device),
            &v3(&views, &device),
        );
        let (x, y, z) = (floats(out.x), floats(out.y), floats(out.z));
        let mut worst = 0.0f32;
        for i in 0..n {
            let light = PointLight {
                position: lights[i],
                intensity: intensities[i],
            };
            let sdk = radiance(
                model,
                &surfaces[i],
                normals[i],
                positions[i],
                &light,
                views[i],
            );
            let ours = Vec3::new(x[i], y[i], z[i]);
            let rel = ((ours - sdk).abs() / sdk.abs().max(Vec3::splat(1e-4))).max_element();
            worst = worst.max(rel);
        }
        assert!(worst < 1e-4, "{model:?}: max relative error {worst}");
    }
}

#[test]
fn tone_map_matches_the_sdk() {
    let device = matmip_trainer::cpu_device();
    let xs: Vec<f32> = (0..2000).map(|i| (i as f32 * 0.01).powi(2)).collect();
    let ours = floats(render::tone_map(tensor(xs.clone(), &device)));
    for (x, o) in xs.iter().zip(ours) {
        let sdk = matmip::brdf::tone_map(Vec3::splat(*x)).x;
        assert!((o - sdk).abs() < 1e-6, "{x}: {o} vs {sdk}");
    }
}
