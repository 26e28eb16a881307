//! The plane renderer and the ground truth on the GPU: per light-view pair,
//! level-0 radiance, the ground truth of every evaluated level, and each
//! filter's rendering of those levels, in one submission.

use glam::Vec3;
use gpu_allocator::MemoryLocation;

use super::plane::{composed_footprints, Plane};
use super::protocol::Config;
use crate::brdf::BrdfModel;
use crate::error::Result;
use crate::gpu::{push_words, spirv, Batch, Buffer, BufferRange, Context, KernelSpec};
use crate::material::Material;
use crate::mip::planes::{self, Band, TEXEL_BYTES};

/// Ground truth per level and every filter's renderings per level.
pub type Renderings = (Vec<Vec<Vec3>>, Vec<Vec<Vec<Vec3>>>);

/// `shaders/render_plane.comp`.
pub static RENDER_PLANE: KernelSpec =
    KernelSpec::linear("render_plane", spirv::RENDER_PLANE, 5, 56);

/// `shaders/ground_truth.comp`.
pub static GROUND_TRUTH: KernelSpec =
    KernelSpec::linear("ground_truth", spirv::GROUND_TRUTH, 3, 32);

/// One level resident on the GPU: its planes and plane coordinates.
struct GpuLevel {
    width: u32,
    height: u32,
    planes: [Buffer; 3],
    coords: Buffer,
}

impl GpuLevel {
    fn upload(ctx: &Context, plane: &Plane, level: &Material, k: usize) -> Result<GpuLevel> {
        let n = level.texels();
        let mut p = [
            vec![[0.0f32; 4]; n],
            vec![[0.0f32; 4]; n],
            vec![[0.0f32; 4]; n],
        ];
        let [s, nn, t] = &mut p;
        planes::pack_into(level, s, nn, t);
        let mut coords = plane.xs(&composed_footprints(plane.width0, k));
        coords.extend(plane.ys(&composed_footprints(plane.height0, k)));
        Ok(GpuLevel {
            width: level.width,
            height: level.height,
            planes: [
                Buffer::upload(ctx, "eval surface", &p[0])?,
                Buffer::upload(ctx, "eval normal", &p[1])?,
                Buffer::upload(ctx, "eval tensor", &p[2])?,
            ],
            coords: Buffer::upload(ctx, "eval coords", &coords)?,
        })
    }

    fn texels(&self) -> u64 {
        self.width as u64 * self.height as u64
    }
}

/// The composed footprints of one evaluated level: on the GPU (columns,
/// then rows, as [first, end) pairs) and the row ranges on the host for banding.
struct TruthLevel {
    ranges: Buffer,
    width: u32,
    height: u32,
    rows: Vec<(u32, u32)>,
}

/// Renders evaluation images on the GPU.
pub struct GpuRenderer<'c> {
    ctx: &'c Context,
    model: BrdfModel,
    level0: GpuLevel,
    /// Per evaluated level k = 1..: its composed footprints.
    truths: Vec<TruthLevel>,
    /// levels[f][k - 1]: filter f's level k.
    levels: Vec<Vec<GpuLevel>>,
    radiance0: Buffer,
    /// Output buffers: ground truth per level, then every filter's levels.
    outputs: Vec<Buffer>,
}

impl<'c> GpuRenderer<'c> {
    /// Uploads level 0 and levels 1..=`max_level` of every pyramid.
    pub fn new(
        ctx: &'c Context,
        model: BrdfModel,
        level0: &Material,
        pyramids: &[Vec<Material>],
        max_level: usize,
    ) -> Result<Self> {
        let plane = Plane::of(level0);
        let gl0 = GpuLevel::upload(ctx, &plane, level0, 0)?;
        let radiance0 = Buffer::new(
            ctx,
            "radiance level 0",
            gl0.texels() * TEXEL_BYTES,
            MemoryLocation::GpuOnly,
        )?;
        let mut truths = vec![];
        let mut outputs = vec![];
        for k in 1..=max_level {
            let (rx, ry) = (
                composed_footprints(plane.width0, k),
                composed_footprints(plane.height0, k),
            );
            let (w, h) = (rx.len() as u32, ry.len() as u32);
            let ranges: Vec<u32> = rx.iter().chain(&ry).flat_map(|&(a, b)| [a, b]).collect();
            truths.push(TruthLevel {
                ranges: Buffer::upload(ctx, "truth ranges", &ranges)?,
                width: w,
                height: h,
                rows: ry,
            });
            outputs.push(Buffer::new(
                ctx,
                "truth",
                w as u64 * h as u64 * TEXEL_BYTES,
                MemoryLocation::GpuOnly,
            )?);
        }
        let mut levels = vec![];
        for pyramid in pyramids {
            let mut per = vec![];
            for (k, level) in pyramid.iter().enumerate().take(max_level + 1).skip(1) {
                let l = GpuLevel::upload(ctx, &plane, level, k)?;
                outputs.push(Buffer::new(
                    ctx,
                    "render",
                    l.texels() * TEXEL_BYTES,
                    MemoryLocation::GpuOnly,
                )?);
                per.push(l);
            }
            levels.push(per);
        }
        Ok(GpuRenderer {
            ctx,
            model,
            level0: gl0,
            truths,
            levels,
            radiance0,
            outputs,
        })
    }

    fn record_render<'a>(
        &self,
        batch: &mut Batch<'a>,
        level: &'a GpuLevel,
        out: &'a Buffer,
        config: &Config,
    ) -> Result<()> {
        let ctx = self.ctx;
        let kernel = ctx.kernel(&RENDER_PLANE)?;
        let (w, h) = (level.width, level.height);
        for Band { row0, rows, .. } in planes::bands(ctx, h, w, w, |r| (r, r + 1))? {
            let (first, count) = (row0 as u64 * w as u64, rows as u64 * w as u64);
            let (p0, in_base) = planes::window(ctx, &level.planes[0], first, count);
            let (p1, _) = planes::window(ctx, &level.planes[1], first, count);
            let (p2, _) = planes::window(ctx, &level.planes[2], first, count);
            let (o, out_base) = planes::window(ctx, out, first, count);
            let (l, v) = (config.light.position, config.view);
            let mut words = vec![w, h, self.model.index(), row0, rows, in_base, out_base];
            words.extend([l.x, l.y, l.z, config.light.intensity, v.x, v.y, v.z].map(f32::to_bits));
            let groups = [w.div_ceil(RENDER_PLANE.workgroup[0]), rows, 1];
            batch.dispatch(
                &kernel,
                &[p0, p1, p2, BufferRange::whole(&level.coords), o],
                &push_words(&words),
                groups,
            )?;
        }
        Ok(())
    }

    fn record_truth<'a>(
        &'a self,
        batch: &mut Batch<'a>,
        truth: &'a TruthLevel,
        out: &'a Buffer,
    ) -> Result<()> {
        let ctx = self.ctx;
        let kernel = ctx.kernel(&GROUND_TRUTH)?;
        let (w, h, w0) = (truth.width, truth.height, self.level0.width);
        for band in planes::bands(ctx, h, w, w0, |r| truth.rows[r as usize])? {
            let src_first = band.src_row0 as u64 * w0 as u64;
            let src_count = (band.src_end - band.src_row0) as u64 * w0 as u64;
            let (src, src_base) = planes::window(ctx, &self.radiance0, src_first, src_count);
            let (dst, dst_base) = planes::window(
                ctx,
                out,
                band.row0 as u64 * w as u64,
                band.rows as u64 * w as u64,
            );
            let push = push_words(&[
                w0,
                w,
                h,
                band.row0,
                band.rows,
                band.src_row0,
                src_base,
                dst_base,
            ]);
            let groups = [w.div_ceil(GROUND_TRUTH.workgroup[0]), band.rows, 1];
            batch.dispatch(
                &kernel,
                &[src, BufferRange::whole(&truth.ranges), dst],
                &push,
                groups,
            )?;
        }
        Ok(())
    }

    /// Ground truth (`[k - 1]`) and every filter's renderings (`[f][k - 1]`)
    /// of levels 1..=max_level, linear, for one configuration.
    pub fn images(&mut self, config: &Config) -> Result<Renderings> {
        let ctx = self.ctx;
        let mut batch = Batch::new(ctx, 0)?;
        self.record_render(&mut batch, &self.level0, &self.radiance0, config)?;
        batch.barrier();
        let max_level = self.truths.len();
        for (k, truth) in self.truths.iter().enumerate() {
            self.record_truth(&mut batch, truth, &self.outputs[k])?;
        }
        for (f, per) in self.levels.iter().enumerate() {
            for (k, level) in per.iter().enumerate() {
                self.record_render(
                    &mut batch,
                    level,
                    &self.outputs[max_level * (f + 1) + k],
                    config,
                )?;
            }
        }
        batch.barrier();
        batch.submit_and_wait()?;
        let sizes: Vec<usize> = self
            .truths
            .iter()
            .map(|t| t.width as usize * t.height as usize)
            .collect();
        let mut images = vec![];
        for (i, out) in self.outputs.iter_mut().enumerate() {
            let n = sizes[i % max_level];
            images.push(out.read_with(ctx, n, |texels: &[[f32; 4]]| {
                texels
                    .iter()
                    .map(|t| Vec3::new(t[0], t[1], t[2]))
                    .collect::<Vec<_>>()
            })?);
        }
        let mut chunks = images.chunks(max_level).map(|c| c.to_vec());
        let truth = chunks.next().unwrap_or_default();
        Ok((truth, chunks.collect()))
    }
}
