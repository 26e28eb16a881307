//! The box filter on the GPU: the whole chain in one submission, one
//! timestamp per level.

use std::time::Instant;

use gpu_allocator::MemoryLocation;

use super::planes::{self, TEXEL_BYTES};
use super::{Filter, Pyramid, WallTimes};
use crate::error::Result;
use crate::gpu::{push_words, spirv, Batch, Buffer, Context, KernelSpec};
use crate::material::{level_sizes, Material};

/// `shaders/box_downsample.comp`.
pub static BOX_DOWNSAMPLE: KernelSpec = KernelSpec {
    name: "box_downsample",
    spirv: spirv::BOX_DOWNSAMPLE,
    storage_buffers: 6,
    push_constant_bytes: 36,
    workgroup: [64, 1, 1],
};

type Planes = [Buffer; 3];

fn upload_planes(ctx: &Context, m: &Material) -> Result<Planes> {
    let n = m.texels();
    let mut normal = None;
    let mut tensor = None;
    // Pack all three planes in one pass over the material.
    let surface = Buffer::upload_with(ctx, "level0 surface", n, |s: &mut [[f32; 4]]| {
        normal = Some(Buffer::upload_with(ctx, "level0 normal", n, |nn: &mut [[f32; 4]]| {
            tensor = Some(Buffer::upload_with(ctx, "level0 tensor", n, |t: &mut [[f32; 4]]| planes::pack_into(m, s, nn, t)));
        }));
    })?;
    let missing = || crate::Error::GpuMemory("plane upload did not run".into());
    let normal = normal.ok_or_else(missing)??;
    let tensor = tensor.ok_or_else(missing)??;
    Ok([surface, normal, tensor])
}

fn alloc_planes(ctx: &Context, texels: u64) -> Result<Planes> {
    let bytes = texels * TEXEL_BYTES;
    Ok([
        Buffer::new(ctx, "surface", bytes, MemoryLocation::GpuOnly)?,
        Buffer::new(ctx, "normal", bytes, MemoryLocation::GpuOnly)?,
        Buffer::new(ctx, "tensor", bytes, MemoryLocation::GpuOnly)?,
    ])
}

/// Records the dispatches of one level, banded to fit the binding limit.
fn record_level(ctx: &Context, batch: &mut Batch, src: &Planes, dst: &Planes, (sw, sh): (u32, u32), (dw, dh): (u32, u32)) -> Result<()> {
    let kernel = ctx.kernel(&BOX_DOWNSAMPLE)?;
    let band = planes::rows_per_band(ctx, sw, dh)?;
    let mut row0 = 0;
    while row0 < dh {
        let rows = band.min(dh - row0);
        let src_row0 = 2 * row0;
        let src_end = if row0 + rows == dh { sh } else { 2 * (row0 + rows) };
        let src_count = (src_end - src_row0) as u64 * sw as u64;
        let src_first = src_row0 as u64 * sw as u64;
        let dst_first = row0 as u64 * dw as u64;
        let dst_count = rows as u64 * dw as u64;
        let (s0, src_base) = planes::window(ctx, &src[0], src_first, src_count);
        let (s1, _) = planes::window(ctx, &src[1], src_first, src_count);
        let (s2, _) = planes::window(ctx, &src[2], src_first, src_count);
        let (d0, dst_base) = planes::window(ctx, &dst[0], dst_first, dst_count);
        let (d1, _) = planes::window(ctx, &dst[1], dst_first, dst_count);
        let (d2, _) = planes::window(ctx, &dst[2], dst_first, dst_count);
        let push = push_words(&[sw, sh, dw, dh, row0, rows, src_row0, src_base, dst_base]);
        let groups = [dw.div_ceil(BOX_DOWNSAMPLE.workgroup[0]), rows, 1];
        batch.dispatch(&kernel, &[s0, s1, s2, d0, d1, d2], &push, groups)?;
        row0 += rows;
    }
    Ok(())
}

/// The box chain of `level0` down to 1x1 on the GPU, level 0 included.
pub fn box_pyramid_gpu(ctx: &Context, level0: &Material) -> Result<Pyramid> {
    let sizes = level_sizes(level0.width, level0.height);
    let clock = Instant::now();
    let mut levels: Vec<Planes> = vec![upload_planes(ctx, level0)?];
    for &(w, h) in &sizes[1..] {
        levels.push(alloc_planes(ctx, w as u64 * h as u64)?);
    }
    let upload_ms = ms(clock);
    let clock = Instant::now();
    let mut batch = Batch::new(ctx, sizes.len() as u32)?;
    batch.mark("start");
    for k in 1..sizes.len() {
        record_level(ctx, &mut batch, &levels[k - 1], &levels[k], sizes[k - 1], sizes[k])?;
        batch.barrier();
        batch.mark(format!("level {k}"));
    }
    let gpu_spans = batch.submit_and_wait()?;
    let execute_ms = ms(clock);
    let clock = Instant::now();
    let mut out = vec![level0.clone()];
    for (k, planes_k) in levels.iter_mut().enumerate().skip(1) {
        let (w, h) = sizes[k];
        let n = w as usize * h as usize;
        let mut level = Material { width: w, height: h, base_color: vec![], normal: vec![], roughness: vec![], metallic: vec![], height_map: vec![] };
        for (buffer, plane) in planes_k.iter_mut().zip(planes::PLANES) {
            buffer.read_with(ctx, n, |texels: &[[f32; 4]]| planes::unpack_plane(&mut level, plane, texels))?;
        }
        out.push(level);
    }
    let wall = WallTimes { upload_ms, execute_ms, download_ms: ms(clock) };
    Ok(Pyramid { filter: Filter::Box, levels: out, gpu_spans, wall })
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}
