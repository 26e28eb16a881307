//! The perspective scene on the GPU: each pyramid uploaded as one atlas per
//! plane (levels end to end) with a level table.

use glam::Vec3;
use gpu_allocator::MemoryLocation;

use super::perspective::{Camera, DirectionalLight};
use crate::brdf::BrdfModel;
use crate::error::{Error, Result};
use crate::gpu::{push_words, spirv, Batch, Buffer, BufferRange, Context, KernelSpec};
use crate::material::Material;
use crate::mip::planes::{self, TEXEL_BYTES};

/// `shaders/render_perspective.comp`.
pub static RENDER_PERSPECTIVE: KernelSpec =
    KernelSpec::linear("render_perspective", spirv::RENDER_PERSPECTIVE, 5, 92);

struct Atlas {
    planes: [Buffer; 3],
    levels: Buffer,
    count: u32,
}

impl Atlas {
    fn upload(ctx: &Context, pyramid: &[Material]) -> Result<Atlas> {
        let total: usize = pyramid.iter().map(|l| l.texels()).sum();
        if (total as u64) * TEXEL_BYTES > ctx.device_info().max_storage_buffer_range {
            return Err(Error::DeviceLimit(format!(
                "the perspective renderer binds a whole pyramid ({} bytes per plane), more than the device's maxStorageBufferRange {}; use a smaller material",
                total as u64 * TEXEL_BYTES,
                ctx.device_info().max_storage_buffer_range
            )));
        }
        let mut p = [
            vec![[0.0f32; 4]; total],
            vec![[0.0f32; 4]; total],
            vec![[0.0f32; 4]; total],
        ];
        let mut table: Vec<[u32; 4]> = vec![];
        let mut first = 0;
        for level in pyramid {
            let n = level.texels();
            let [s, nn, t] = &mut p;
            planes::pack_into(
                level,
                &mut s[first..first + n],
                &mut nn[first..first + n],
                &mut t[first..first + n],
            );
            table.push([first as u32, level.width, level.height, 0]);
            first += n;
        }
        Ok(Atlas {
            planes: [
                Buffer::upload(ctx, "atlas surface", &p[0])?,
                Buffer::upload(ctx, "atlas normal", &p[1])?,
                Buffer::upload(ctx, "atlas tensor", &p[2])?,
            ],
            levels: Buffer::upload(ctx, "atlas levels", &table.concat())?,
            count: pyramid.len() as u32,
        })
    }
}

/// Renders the perspective scene of several pyramids of one material.
pub struct PerspectiveRenderer<'c> {
    ctx: &'c Context,
    model: BrdfModel,
    camera: Camera,
    atlases: Vec<Atlas>,
    image: Buffer,
}

impl<'c> PerspectiveRenderer<'c> {
    /// Uploads every pyramid (all share level 0, used for the ground truth).
    pub fn new(
        ctx: &'c Context,
        model: BrdfModel,
        camera: Camera,
        pyramids: &[Vec<Material>],
    ) -> Result<Self> {
        let atlases = pyramids
            .iter()
            .map(|p| Atlas::upload(ctx, p))
            .collect::<Result<Vec<_>>>()?;
        let pixels = camera.width as u64 * camera.height as u64;
        let image = Buffer::new(
            ctx,
            "perspective image",
            pixels * TEXEL_BYTES,
            MemoryLocation::GpuOnly,
        )?;
        Ok(PerspectiveRenderer {
            ctx,
            model,
            camera,
            atlases,
            image,
        })
    }

    fn run(
        &mut self,
        atlas: usize,
        mode: u32,
        n: u32,
        light: &DirectionalLight,
    ) -> Result<Vec<Vec3>> {
        let (ctx, c) = (self.ctx, self.camera);
        let kernel = ctx.kernel(&RENDER_PERSPECTIVE)?;
        let a = &self.atlases[atlas];
        let pixels = c.width * c.height;
        let mut words = vec![
            c.width,
            c.height,
            if mode == 1 { 1 } else { a.count },
            mode,
            n,
            self.model.index(),
        ];
        let floats = [
            c.position.x,
            c.position.y,
            c.position.z,
            c.forward.x,
            c.forward.y,
            c.forward.z,
            c.right.x,
            c.right.y,
            c.right.z,
            c.up.x,
            c.up.y,
            c.up.z,
            c.tan_half_fov,
            light.direction.x,
            light.direction.y,
            light.direction.z,
            light.irradiance,
        ];
        words.extend(floats.map(f32::to_bits));
        let bindings = [
            BufferRange::whole(&a.planes[0]),
            BufferRange::whole(&a.planes[1]),
            BufferRange::whole(&a.planes[2]),
            BufferRange::whole(&a.levels),
            BufferRange::whole(&self.image),
        ];
        let mut batch = Batch::new(ctx, 0)?;
        batch.dispatch(
            &kernel,
            &bindings,
            &push_words(&words),
            [pixels.div_ceil(64), 1, 1],
        )?;
        batch.barrier();
        batch.submit_and_wait()?;
        self.image
            .read_with(ctx, pixels as usize, |px: &[[f32; 4]]| {
                px.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect()
            })
    }

    /// Pyramid `index` sampled trilinearly, one sample per pixel.
    pub fn mips(&mut self, index: usize, light: &DirectionalLight) -> Result<Vec<Vec3>> {
        self.run(index, 0, 1, light)
    }

    /// The ground truth with `n x n` rays per pixel over level 0.
    pub fn truth(&mut self, light: &DirectionalLight, n: u32) -> Result<Vec<Vec3>> {
        self.run(0, 1, n, light)
    }
}
