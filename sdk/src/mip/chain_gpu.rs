//! The mip chain on the GPU, in one submission: encode level 0 for the
//! filter, downsample level by level (one timestamp each), decode every level.

use std::time::Instant;

use gpu_allocator::MemoryLocation;

use super::planes::{self, TEXEL_BYTES};
use super::{footprint, Filter, Pyramid, WallTimes};
use crate::error::Result;
use crate::gpu::{push_words, spirv, Batch, Buffer, Context, KernelRequest, KernelSpec};
use crate::material::{level_sizes, Material};

/// `shaders/downsample.comp`.
pub static DOWNSAMPLE: KernelSpec = KernelSpec::linear("downsample", spirv::DOWNSAMPLE, 6, 40);

/// `shaders/filter_encode.comp`.
pub static FILTER_ENCODE: KernelSpec =
    KernelSpec::linear("filter_encode", spirv::FILTER_ENCODE, 3, 16);

/// `shaders/filter_decode.comp`.
pub static FILTER_DECODE: KernelSpec =
    KernelSpec::linear("filter_decode", spirv::FILTER_DECODE, 3, 16);

type Planes = [Buffer; 3];

fn upload_planes(ctx: &Context, m: &Material) -> Result<Planes> {
    let n = m.texels();
    let mut normal = None;
    let mut tensor = None;
    // Pack all three planes in one pass over the material.
    let surface = Buffer::upload_with(ctx, "level0 surface", n, |s: &mut [[f32; 4]]| {
        normal = Some(Buffer::upload_with(
            ctx,
            "level0 normal",
            n,
            |nn: &mut [[f32; 4]]| {
                tensor = Some(Buffer::upload_with(
                    ctx,
                    "level0 tensor",
                    n,
                    |t: &mut [[f32; 4]]| planes::pack_into(m, s, nn, t),
                ));
            },
        ));
    })?;
    let missing = || crate::Error::Internal("plane upload did not run".into());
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

/// The kernels a chain of `filter` runs.
pub(crate) fn kernel_requests(filter: Filter) -> Vec<KernelRequest> {
    let mut requests = vec![(&DOWNSAMPLE, vec![])];
    if filter != Filter::Box {
        requests.extend([(&FILTER_ENCODE, vec![]), (&FILTER_DECODE, vec![])]);
    }
    requests
}

/// Records the dispatches of one level, banded to fit the binding limit.
pub(crate) fn record_level<'a>(
    ctx: &Context,
    batch: &mut Batch<'a>,
    src: &'a Planes,
    dst: &'a Planes,
    (sw, sh): (u32, u32),
    (dw, dh): (u32, u32),
    renormalise: bool,
) -> Result<()> {
    let kernel = ctx.kernel(&DOWNSAMPLE)?;
    for band in planes::bands(ctx, dh, dw, sw, |r| footprint(r, sh, dh))? {
        let src_first = band.src_row0 as u64 * sw as u64;
        let src_count = (band.src_end - band.src_row0) as u64 * sw as u64;
        let dst_first = band.row0 as u64 * dw as u64;
        let dst_count = band.rows as u64 * dw as u64;
        let (s0, src_base) = planes::window(ctx, &src[0], src_first, src_count);
        let (s1, _) = planes::window(ctx, &src[1], src_first, src_count);
        let (s2, _) = planes::window(ctx, &src[2], src_first, src_count);
        let (d0, dst_base) = planes::window(ctx, &dst[0], dst_first, dst_count);
        let (d1, _) = planes::window(ctx, &dst[1], dst_first, dst_count);
        let (d2, _) = planes::window(ctx, &dst[2], dst_first, dst_count);
        let push = push_words(&[
            sw,
            sh,
            dw,
            dh,
            band.row0,
            band.rows,
            band.src_row0,
            src_base,
            dst_base,
            renormalise as u32,
        ]);
        let groups = [dw.div_ceil(DOWNSAMPLE.workgroup[0]), band.rows, 1];
        batch.dispatch(&kernel, &[s0, s1, s2, d0, d1, d2], &push, groups)?;
    }
    Ok(())
}

/// Records a per-texel kernel (encode or decode) over all `texels` of a
/// level, in windows that fit the binding limit.
fn record_texels<'a>(
    ctx: &Context,
    batch: &mut Batch<'a>,
    spec: &'static KernelSpec,
    planes: &'a Planes,
    texels: u64,
    filter: Filter,
) -> Result<()> {
    let kernel = ctx.kernel(spec)?;
    let (id, variant) = filter.shader_ids();
    let window = planes::texels_per_window(ctx);
    let mut first = 0;
    while first < texels {
        let count = window.min(texels - first);
        let (r0, base) = planes::window(ctx, &planes[0], first, count);
        let (r1, _) = planes::window(ctx, &planes[1], first, count);
        let (r2, _) = planes::window(ctx, &planes[2], first, count);
        let groups = [(count as u32).div_ceil(spec.workgroup[0]), 1, 1];
        batch.dispatch(
            &kernel,
            &[r0, r1, r2],
            &push_words(&[id, variant, count as u32, base]),
            groups,
        )?;
        first += count;
    }
    Ok(())
}

/// The chain of `level0` by `filter` down to 1x1 on the GPU, level 0 included.
pub fn pyramid_gpu(ctx: &Context, filter: Filter, level0: &Material) -> Result<Pyramid> {
    ctx.kernels_for(&kernel_requests(filter))?;
    let sizes = level_sizes(level0.width, level0.height);
    let clock = Instant::now();
    let mut levels: Vec<Planes> = vec![upload_planes(ctx, level0)?];
    for &(w, h) in &sizes[1..] {
        levels.push(alloc_planes(ctx, w as u64 * h as u64)?);
    }
    let upload_ms = ms(clock);
    let clock = Instant::now();
    let mut batch = Batch::new(ctx, sizes.len() as u32 + 2)?;
    let texels = |k: usize| sizes[k].0 as u64 * sizes[k].1 as u64;
    batch.mark("start");
    let linear = filter != Filter::Box;
    if linear {
        record_texels(
            ctx,
            &mut batch,
            &FILTER_ENCODE,
            &levels[0],
            texels(0),
            filter,
        )?;
        batch.barrier();
        batch.mark("encode");
    }
    for k in 1..sizes.len() {
        record_level(
            ctx,
            &mut batch,
            &levels[k - 1],
            &levels[k],
            sizes[k - 1],
            sizes[k],
            !linear,
        )?;
        batch.barrier();
        batch.mark(format!("level {k}"));
    }
    if linear {
        for (k, planes_k) in levels.iter().enumerate().skip(1) {
            record_texels(ctx, &mut batch, &FILTER_DECODE, planes_k, texels(k), filter)?;
        }
        batch.barrier();
        batch.mark("decode");
    }
    let gpu_spans = batch.submit_and_wait()?;
    let execute_ms = ms(clock);
    let clock = Instant::now();
    let mut out = vec![level0.clone()];
    for (k, planes_k) in levels.iter_mut().enumerate().skip(1) {
        let (w, h) = sizes[k];
        let n = w as usize * h as usize;
        let mut level = Material {
            width: w,
            height: h,
            base_color: vec![],
            normal: vec![],
            roughness: vec![],
            metallic: vec![],
            height_map: vec![],
            occlusion: vec![],
        };
        for (buffer, plane) in planes_k.iter_mut().zip(planes::PLANES) {
            buffer.read_with(ctx, n, |texels: &[[f32; 4]]| {
                planes::unpack_plane(&mut level, plane, texels)
            })?;
        }
        out.push(level);
    }
    let wall = WallTimes {
        upload_ms,
        execute_ms,
        download_ms: ms(clock),
    };
    Ok(Pyramid {
        method: filter.name().to_string(),
        levels: out,
        gpu_spans,
        wall,
    })
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}
