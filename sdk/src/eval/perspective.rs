//! The perspective example scene: a camera looking across a large plane
//! tiled with the material, so a pixel's footprint grows from about one
//! texel at the bottom of the image to hundreds near the horizon. Mips are
//! sampled trilinearly (isotropic LOD of the pixel footprint; the tensor, the
//! normal and everything else interpolated linearly, the normal then
//! renormalised); the ground truth supersamples level 0 over each pixel with
//! stratified jittered rays. CPU reference of shaders/render_perspective.comp.
//!
//! Units are level-0 texels; the plane is z = 0 (height displacement is
//! ignored here: at these distances it is sub-pixel) and the material
//! repeats every `width x height` texels. Lights are directional.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::brdf::{eval as brdf_eval, to_local, BrdfModel, Surface};
use crate::material::{Material, RoughnessTensor};

/// A pinhole camera above the plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    /// Unit view direction, right and up vectors.
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    /// tan(vertical field of view / 2).
    pub tan_half_fov: f32,
    pub width: u32,
    pub height: u32,
}

impl Camera {
    /// The default scene camera: 150 texels above the plane, pitched 23
    /// degrees down with a 40-degree vertical field of view, so the image
    /// spans from about 1.3 texels per pixel at the bottom to a few hundred
    /// at the top.
    pub fn scene(width: u32, height: u32) -> Camera {
        let pitch = 23f32.to_radians();
        let forward = Vec3::new(0.0, pitch.cos(), -pitch.sin());
        let right = Vec3::X;
        Camera {
            position: Vec3::new(0.0, 0.0, 150.0),
            forward,
            right,
            up: right.cross(forward),
            tan_half_fov: 20f32.to_radians().tan(),
            width,
            height,
        }
    }

    /// Unit ray direction through image point (px, py) in pixels (y down).
    pub fn ray(&self, px: f32, py: f32) -> Vec3 {
        let aspect = self.width as f32 / self.height as f32;
        let sx = (2.0 * px / self.width as f32 - 1.0) * self.tan_half_fov * aspect;
        let sy = (1.0 - 2.0 * py / self.height as f32) * self.tan_half_fov;
        (self.forward + self.right * sx + self.up * sy).normalize()
    }

    /// Where the ray through (px, py) meets the plane z = 0, if it does.
    pub fn hit(&self, px: f32, py: f32) -> Option<Vec2> {
        let d = self.ray(px, py);
        (d.z < -1e-6).then(|| {
            let t = -self.position.z / d.z;
            Vec2::new(self.position.x + t * d.x, self.position.y + t * d.y)
        })
    }
}

/// A view of a glTF plane as [`crate::gltf`] writes it (1 m, Y up, the
/// texture's u along +X and v along +Z from the corner (-0.5, 0, -0.5)), in
/// the glTF's metres: a camera as three.js's `PerspectiveCamera` with
/// `lookAt` (up +Y), and a directional light.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize)]
pub struct PlaneView {
    pub position: [f32; 3],
    pub target: [f32; 3],
    /// Vertical field of view in degrees.
    pub fov: f32,
    /// The square image's side in pixels.
    pub size: u32,
    /// Towards the light, and its intensity (irradiance at normal incidence).
    pub light_direction: [f32; 3],
    pub light_intensity: f32,
}

impl PlaneView {
    /// A glTF direction in this scene (texture u = +x, v = -y, up = +z).
    fn direction(d: Vec3) -> Vec3 {
        Vec3::new(d.x, -d.z, d.y)
    }

    /// The camera in this scene's texel units, the texture repeating every
    /// `1 / texels_per_metre` metres.
    pub fn camera(&self, texels_per_metre: f32) -> Camera {
        let (p, t) = (Vec3::from(self.position), Vec3::from(self.target));
        let forward = (t - p).normalize();
        let right = forward.cross(Vec3::Y).normalize();
        let up = right.cross(forward);
        let s = texels_per_metre;
        Camera {
            position: Vec3::new((p.x + 0.5) * s, -(p.z + 0.5) * s, p.y * s),
            forward: Self::direction(forward),
            right: Self::direction(right),
            up: Self::direction(up),
            tan_half_fov: (self.fov.to_radians() / 2.0).tan(),
            width: self.size,
            height: self.size,
        }
    }

    pub fn light(&self) -> DirectionalLight {
        DirectionalLight {
            direction: Self::direction(Vec3::from(self.light_direction)).normalize(),
            irradiance: self.light_intensity,
        }
    }
}

/// A directional light: unit direction towards the light, and irradiance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    pub direction: Vec3,
    pub irradiance: f32,
}

/// A texel's shading inputs, as sampled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub base_color: Vec3,
    pub metallic: f32,
    pub normal: Vec3,
    pub roughness: RoughnessTensor,
}

impl Sample {
    fn scaled(self, w: f32) -> [f32; 10] {
        let (c, n, s) = (self.base_color * w, self.normal * w, self.roughness);
        [
            c.x,
            c.y,
            c.z,
            self.metallic * w,
            n.x,
            n.y,
            n.z,
            s.a * w,
            s.b * w,
            s.c * w,
        ]
    }

    fn from_sum(v: [f32; 10]) -> Sample {
        Sample {
            base_color: Vec3::new(v[0], v[1], v[2]),
            metallic: v[3],
            normal: Vec3::new(v[4], v[5], v[6]).normalize_or(Vec3::Z),
            roughness: RoughnessTensor {
                a: v[7],
                b: v[8],
                c: v[9],
            },
        }
    }
}

fn texel(level: &Material, x: i64, y: i64) -> Sample {
    let (w, h) = (level.width as i64, level.height as i64);
    let i = (y.rem_euclid(h) * w + x.rem_euclid(w)) as usize;
    Sample {
        base_color: Vec3::from(level.base_color[i]),
        metallic: level.metallic[i],
        normal: Vec3::from(level.normal[i]),
        roughness: level.roughness[i],
    }
}

/// Bilinear sample of `level` (wrapping) at level-0 texel coordinates `p`
/// of a material `width0` texels wide; x right, y down the image.
pub fn bilinear(level: &Material, width0: u32, p: Vec2) -> Sample {
    let scale = level.width as f32 / width0 as f32;
    let (x, y) = (p.x * scale - 0.5, p.y * scale - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let mut sum = [0.0f32; 10];
    for (dx, dy, w) in [
        (0, 0, (1.0 - fx) * (1.0 - fy)),
        (1, 0, fx * (1.0 - fy)),
        (0, 1, (1.0 - fx) * fy),
        (1, 1, fx * fy),
    ] {
        for (s, v) in sum.iter_mut().zip(texel(level, x0 + dx, y0 + dy).scaled(w)) {
            *s += v;
        }
    }
    Sample::from_sum(sum)
}

/// Trilinear sample of `pyramid` at `p` with a footprint of `size` level-0 texels.
pub fn trilinear(pyramid: &[Material], p: Vec2, size: f32) -> Sample {
    let width0 = pyramid[0].width;
    let lod = size.max(1.0).log2().min((pyramid.len() - 1) as f32);
    let k = lod.floor() as usize;
    let t = lod - k as f32;
    let a = bilinear(&pyramid[k], width0, p);
    if t <= 0.0 || k + 1 >= pyramid.len() {
        return a;
    }
    let b = bilinear(&pyramid[k + 1], width0, p);
    let mut sum = a.scaled(1.0 - t);
    for (s, v) in sum.iter_mut().zip(b.scaled(t)) {
        *s += v;
    }
    Sample::from_sum(sum)
}

/// Plane coordinates to material texel coordinates: y runs down the image.
fn to_texels(q: Vec2) -> Vec2 {
    Vec2::new(q.x, -q.y)
}

/// Radiance of a sample at plane point `q` seen from the camera.
fn shade(model: BrdfModel, camera: &Camera, s: &Sample, q: Vec2, light: &DirectionalLight) -> Vec3 {
    let view = (camera.position - Vec3::new(q.x, q.y, 0.0)).normalize();
    let surface = Surface {
        base_color: s.base_color.into(),
        metallic: s.metallic,
        roughness: s.roughness,
    };
    let (l, v) = (
        to_local(s.normal, light.direction),
        to_local(s.normal, view),
    );
    brdf_eval(model, &surface, l, v) * (light.irradiance * l.z.max(0.0))
}

/// Footprint of pixel (px, py) on the plane, in texels: the longer of the
/// plane distances to the neighbouring pixels' hits (the GPU's isotropic LOD).
pub fn footprint(camera: &Camera, px: f32, py: f32) -> f32 {
    match (
        camera.hit(px, py),
        camera.hit(px + 1.0, py),
        camera.hit(px, py + 1.0),
    ) {
        (Some(c), Some(x), Some(y)) => (x - c).length().max((y - c).length()),
        _ => f32::INFINITY,
    }
}

/// Pixels that see the sky (no plane hit) are black.
const SKY: Vec3 = Vec3::ZERO;

/// The image of a filter's pyramid: one trilinear sample per pixel centre.
pub fn render_mips_cpu(
    model: BrdfModel,
    camera: &Camera,
    pyramid: &[Material],
    light: &DirectionalLight,
) -> Vec<Vec3> {
    (0..camera.width * camera.height)
        .into_par_iter()
        .map(|i| {
            let (px, py) = (
                (i % camera.width) as f32 + 0.5,
                (i / camera.width) as f32 + 0.5,
            );
            match camera.hit(px, py) {
                Some(q) => shade(
                    model,
                    camera,
                    &trilinear(pyramid, to_texels(q), footprint(camera, px, py)),
                    q,
                    light,
                ),
                None => SKY,
            }
        })
        .collect()
}

/// Jitter in [0, 1) of sample `s` of pixel `i` along axis `axis` (hash; the shader uses the same).
pub fn jitter(i: u32, s: u32, axis: u32) -> f32 {
    let mut x =
        i.wrapping_mul(0x9e37_79b9) ^ s.wrapping_mul(0x85eb_ca6b) ^ axis.wrapping_mul(0xc2b2_ae35);
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    (x >> 8) as f32 / (1u32 << 24) as f32
}

/// The ground truth: `n x n` stratified jittered rays per pixel, each
/// shading a bilinear sample of level 0.
pub fn render_truth_cpu(
    model: BrdfModel,
    camera: &Camera,
    level0: &Material,
    light: &DirectionalLight,
    n: u32,
) -> Vec<Vec3> {
    (0..camera.width * camera.height)
        .into_par_iter()
        .map(|i| {
            let (x, y) = ((i % camera.width) as f32, (i / camera.width) as f32);
            let mut sum = Vec3::ZERO;
            for s in 0..n * n {
                let (sx, sy) = ((s % n) as f32, (s / n) as f32);
                let (px, py) = (
                    x + (sx + jitter(i, s, 0)) / n as f32,
                    y + (sy + jitter(i, s, 1)) / n as f32,
                );
                if let Some(q) = camera.hit(px, py) {
                    sum += shade(
                        model,
                        camera,
                        &bilinear(level0, level0.width, to_texels(q)),
                        q,
                        light,
                    );
                }
            }
            sum / (n * n) as f32
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brdf::tensor::{eigen, from_directional};
    use crate::material::ALPHA_EPS;

    #[test]
    fn a_plane_view_sees_the_texels_three_js_puts_there() {
        // Straight down from 0.2 m above the plane's centre (target a hair
        // ahead so lookAt has a direction): the image centre sees the
        // texel half way across, and the image top lies towards -Z (v falls).
        let view = PlaneView {
            position: [0.0, 0.2, 0.0],
            target: [0.0, 0.0, -1e-4],
            fov: 40.0,
            size: 64,
            light_direction: [0.0, 1.0, 0.0],
            light_intensity: 1.0,
        };
        let camera = view.camera(100.0);
        let centre = camera.hit(32.0, 32.0).expect("a hit");
        assert!((to_texels(centre) - Vec2::new(50.0, 50.0)).length() < 0.1);
        let top = to_texels(camera.hit(32.0, 0.0).expect("a hit"));
        assert!(top.y < 50.0 - 5.0, "{top}");
        let right = to_texels(camera.hit(63.0, 32.0).expect("a hit"));
        assert!(right.x > 55.0, "{right}");
        assert_eq!(view.light().direction, Vec3::Z);
    }

    #[test]
    fn the_scene_spans_one_to_hundreds_of_texels_per_pixel() {
        let c = Camera::scene(320, 180);
        let bottom = footprint(&c, 160.0, 179.0);
        let top = footprint(&c, 160.0, 1.0);
        assert!((0.8..2.0).contains(&bottom), "bottom {bottom}");
        assert!(top > 100.0, "top {top}");
    }

    #[test]
    fn trilinear_samples_stay_valid() {
        // Random valid tensors and unit normals at every level: any blend of
        // them is a valid tensor (the valid set is convex) and a unit normal.
        let mut seed = 3u32;
        let mut next = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32
        };
        let mut level = |w: u32, h: u32| {
            let mut m = Material::flat(w, h);
            for i in 0..m.texels() {
                m.roughness[i] =
                    from_directional(0.045 + 0.955 * next(), 0.045 + 0.955 * next(), 6.3 * next());
                let n = Vec3::new(next() - 0.5, next() - 0.5, 0.2 + next()).normalize();
                m.normal[i] = n.into();
            }
            m
        };
        let pyramid = vec![
            level(16, 16),
            level(8, 8),
            level(4, 4),
            level(2, 2),
            level(1, 1),
        ];
        for i in 0..5000 {
            let p = Vec2::new(37.0 * (i as f32).sin(), 41.0 * (i as f32 * 0.7).cos());
            let s = trilinear(&pyramid, p, 1.0 + (i % 23) as f32);
            let (l1, l2, _) = eigen(s.roughness);
            assert!(
                l1 <= 1.0 + 1e-5 && l2 >= ALPHA_EPS - 1e-6,
                "{:?}",
                s.roughness
            );
            assert!((s.normal.length() - 1.0).abs() < 1e-5);
        }
    }
}
