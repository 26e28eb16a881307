//! MIPNet on the GPU: per level, `downsample` writes the box level, then
//! `mipnet` rewrites its normal and tensor. Maps larger than a tile run tile
//! by tile (aligned power-of-two tiles, the last one in a row or column
//! taking the remainder) down to each tile's 1x1, then the stitched coarse
//! levels continue as one map; the module docs of [`crate::mipnet`] say why
//! this equals the whole-map result.

use std::time::Instant;

use gpu_allocator::MemoryLocation;

use super::Model;
use crate::error::{Error, Result};
use crate::gpu::{push_words, spirv, Batch, Buffer, BufferRange, Context, GpuSpan, Kernel, KernelSpec};
use crate::material::{level_sizes, Material, RoughnessTensor};
use crate::mip::planes::{self, Rect, TEXEL_BYTES};
use crate::mip::{record_level, Pyramid, WallTimes};

/// `shaders/mipnet.comp`: specialised on (W_A, W_B).
pub static MIPNET: KernelSpec = KernelSpec::linear("mipnet", spirv::MIPNET, 7, 28);

/// How [`pyramid_gpu`] runs.
#[derive(Clone, Copy, Debug, Default)]
pub struct GpuOptions {
    /// Tile side in texels (a power of two >= 4); by default the largest
    /// that keeps every binding of a tile within the device's limits.
    pub tile: Option<u32>,
}

/// The weights packed as `shaders/mipnet.comp` reads them: per layer, for
/// each block of 8 outputs and each input (padded to 4), two vec4; then the biases.
fn pack_weights(model: &Model) -> Vec<[f32; 4]> {
    let mut out = vec![];
    for layer in model.a.layers.iter().chain(&model.b.layers) {
        let (inputs, outputs) = (layer.inputs.div_ceil(4) * 4, layer.outputs.div_ceil(8) * 8);
        let weight = |i: usize, o: usize| if i < layer.inputs && o < layer.outputs { layer.weight[i * layer.outputs + o] } else { 0.0 };
        for o8 in 0..outputs / 8 {
            for i in 0..inputs {
                for half in 0..2 {
                    out.push(std::array::from_fn(|j| weight(i, o8 * 8 + half * 4 + j)));
                }
            }
        }
        for o4 in 0..outputs / 4 {
            out.push(std::array::from_fn(|j| layer.bias.get(o4 * 4 + j).copied().unwrap_or(0.0)));
        }
    }
    out
}

/// The uploaded network and its pipeline.
struct Network {
    weights: Buffer,
    kernel: std::sync::Arc<Kernel>,
}

impl Network {
    fn new(ctx: &Context, model: &Model) -> Result<Network> {
        if model.width_a % 8 != 0 || model.width_b % 8 != 0 {
            return Err(Error::InvalidArgument(format!(
                "{}: the GPU kernel needs hidden widths that are multiples of 8, not {}/{}",
                model.source, model.width_a, model.width_b
            )));
        }
        let weights = Buffer::upload(ctx, "mipnet weights", &pack_weights(model))?;
        let kernel = ctx.kernel_specialized(&MIPNET, &[model.width_a as u32, model.width_b as u32])?;
        Ok(Network { weights, kernel })
    }
}

/// The default tile side: the largest power of two whose biggest tile
/// (2T - 1 texels a side, with the remainder) fits one binding per plane.
fn default_tile(ctx: &Context) -> u32 {
    let limit = ctx.device.max_binding_bytes;
    let mut tile = 4u32;
    while tile < 4096 && ((4 * tile - 1) as u64).pow(2) * TEXEL_BYTES <= limit {
        tile *= 2;
    }
    tile
}

/// Splits `n` texels into tiles of `tile`, the last taking the remainder.
fn spans(n: u32, tile: u32) -> Vec<(u32, u32)> {
    let count = (n / tile).max(1);
    (0..count).map(|i| (i * tile, if i + 1 == count { n - i * tile } else { tile })).collect()
}

/// The MIPNet chain of `level0` down to 1x1 on the GPU, level 0 included.
/// `progress(done, total)` is called after each tile.
pub fn pyramid_gpu(ctx: &Context, model: &Model, level0: &Material, options: &GpuOptions, progress: &mut dyn FnMut(usize, usize)) -> Result<Pyramid> {
    let tile = options.tile.unwrap_or_else(|| default_tile(ctx));
    if tile < 4 || !tile.is_power_of_two() {
        return Err(Error::InvalidArgument(format!("tile side {tile} is not a power of two >= 4")));
    }
    let clock = Instant::now();
    let net = Network::new(ctx, model)?;
    let sizes = level_sizes(level0.width, level0.height);
    let mut out: Vec<Material> = vec![level0.clone()];
    out.extend(sizes[1..].iter().map(|&(w, h)| Material::constant(w, h, [0.0; 3], [0.0, 0.0, 1.0], RoughnessTensor::default(), 0.0, 0.0)));
    let upload_ms = ms(clock);

    let clock = Instant::now();
    let (xs, ys) = (spans(level0.width, tile), spans(level0.height, tile));
    let tiled = xs.len() > 1 || ys.len() > 1;
    let tile_levels = if tiled { tile.trailing_zeros() as usize } else { sizes.len() - 1 };
    let total = xs.len() * ys.len() + tiled as usize;
    let mut gpu_spans = vec![];
    for (t, (&(y, h), &(x, w))) in ys.iter().flat_map(|y| xs.iter().map(move |x| (y, x))).enumerate() {
        gpu_spans.extend(run_chain(ctx, &net, &mut out, 0, tile_levels, Rect { x, y, w, h })?);
        progress(t + 1, total);
    }
    if tiled && tile_levels + 1 < sizes.len() {
        let whole = Rect { x: 0, y: 0, w: level0.width, h: level0.height };
        gpu_spans.extend(run_chain(ctx, &net, &mut out, tile_levels, sizes.len() - 1, whole)?);
    }
    progress(total, total);
    let wall = WallTimes { upload_ms, execute_ms: ms(clock), download_ms: 0.0 };
    Ok(Pyramid { method: format!("mipnet ({})", model.source), levels: out, gpu_spans, wall })
}

type Planes = [Buffer; 3];

fn upload_rect(ctx: &Context, m: &Material, rect: Rect) -> Result<Planes> {
    let n = rect.texels();
    let upload = |name: &str, fill: &dyn Fn(&mut [[f32; 4]])| Buffer::upload_with(ctx, name, n, |p: &mut [[f32; 4]]| fill(p));
    Ok([
        upload("surface", &|p| planes::pack_rect(m, rect, planes::Plane::Surface, p))?,
        upload("normal", &|p| planes::pack_rect(m, rect, planes::Plane::Normal, p))?,
        upload("tensor", &|p| planes::pack_rect(m, rect, planes::Plane::Tensor, p))?,
    ])
}

/// Levels `first + 1..=last` of `rect` (level-0 coordinates) from levels
/// `first - 1` (past level 0) and `first` of `out`, written back into `out`.
fn run_chain(ctx: &Context, net: &Network, out: &mut [Material], first: usize, last: usize, rect: Rect) -> Result<Vec<GpuSpan>> {
    let sizes = level_sizes(rect.w, rect.h);
    let at = |k: usize| Rect { x: rect.x >> k, y: rect.y >> k, w: sizes[k].0, h: sizes[k].1 };
    let mut levels: Vec<Option<Planes>> = (0..=last).map(|_| None).collect();
    for k in first.saturating_sub(1)..=first {
        levels[k] = Some(upload_rect(ctx, &out[k], at(k))?);
    }
    for k in first + 1..=last {
        let bytes = at(k).texels() as u64 * TEXEL_BYTES;
        let alloc = |name| Buffer::new(ctx, name, bytes, MemoryLocation::GpuOnly);
        levels[k] = Some([alloc("surface")?, alloc("normal")?, alloc("tensor")?]);
    }
    let missing = || Error::GpuMemory("mipnet level planes missing".into());
    let mut batch = Batch::new(ctx, (last - first + 1) as u32)?;
    batch.mark("start");
    for k in first + 1..=last {
        let (src, dst) = (levels[k - 1].as_ref().ok_or_else(missing)?, levels[k].as_ref().ok_or_else(missing)?);
        record_level(ctx, &mut batch, src, dst, sizes[k - 1], sizes[k], true)?;
        batch.barrier();
        let k2 = if k >= 2 { levels[k - 2].as_ref() } else { None };
        let has_b = k2.is_some();
        let k2 = k2.unwrap_or(src);
        let (k2_size, (k1w, k1h), (w, h)) = (if k >= 2 { sizes[k - 2] } else { sizes[k - 1] }, sizes[k - 1], sizes[k]);
        let whole = BufferRange::whole;
        let bindings = [whole(&net.weights), whole(&k2[1]), whole(&k2[2]), whole(&src[1]), whole(&src[2]), whole(&dst[1]), whole(&dst[2])];
        let push = push_words(&[k2_size.0, k2_size.1, k1w, k1h, w, h, has_b as u32]);
        batch.dispatch(&net.kernel, &bindings, &push, [(w * h).div_ceil(MIPNET.workgroup[0]), 1, 1])?;
        batch.barrier();
        batch.mark(format!("level {k}"));
    }
    let spans = batch.submit_and_wait()?;
    for k in first + 1..=last {
        let planes = levels[k].as_mut().ok_or_else(missing)?;
        let rect = at(k);
        for (buffer, plane) in planes.iter_mut().zip(planes::PLANES) {
            buffer.read_with(ctx, rect.texels(), |texels: &[[f32; 4]]| planes::unpack_rect(&mut out[k], rect, plane, texels))?;
        }
    }
    Ok(spans)
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_cover_the_side_and_the_last_takes_the_remainder() {
        assert_eq!(spans(100, 32), vec![(0, 32), (32, 32), (64, 36)]);
        assert_eq!(spans(20, 32), vec![(0, 20)]);
        assert_eq!(spans(64, 32), vec![(0, 32), (32, 32)]);
    }
}
