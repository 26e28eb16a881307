//! MIPNet on the GPU (CPU twin: [`super::pyramid_cpu`]): the base filter's
//! pyramid first (its own kernels), then per level `downsample` writes the
//! box level (color, metallic, height) and the `mipnet_*` kernels rewrite
//! its normal and tensor on top of the base level. Maps larger than a tile run tile
//! by tile (aligned power-of-two tiles, the last one in a row or column
//! taking the remainder) down to each tile's 1x1, then the stitched coarse
//! levels continue as one map; the module docs of [`crate::mipnet`] say why
//! this equals the whole-map result.

use std::time::Instant;

use gpu_allocator::MemoryLocation;

use std::collections::HashMap;
use std::sync::Arc;

use super::Model;
use crate::error::{Error, Result};
use crate::gpu::{
    push_words, spirv, Batch, Buffer, BufferRange, Context, DeviceKind, GpuSpan, Kernel,
    KernelRequest, KernelSpec,
};
use crate::material::{level_sizes, Material, RoughnessTensor};
use crate::mip::planes::{self, Rect, TEXEL_BYTES};
use crate::mip::{record_level, Pyramid, WallTimes};

/// `shaders/mipnet_inputs.comp`: base term and network inputs of a chunk.
pub static MIPNET_INPUTS: KernelSpec =
    KernelSpec::linear("mipnet_inputs", spirv::MIPNET_INPUTS, 9, 60);
/// `shaders/mipnet_dense.comp`: [`BLOCK`] outputs of a dense layer, specialised on its input count.
pub static MIPNET_DENSE: KernelSpec =
    KernelSpec::linear("mipnet_dense", spirv::MIPNET_DENSE, 3, 24);
/// `shaders/mipnet_finish.comp`: residual and projection into the level.
pub static MIPNET_FINISH: KernelSpec =
    KernelSpec::linear("mipnet_finish", spirv::MIPNET_FINISH, 4, 16);
/// The 16-bit-storage twins of the three kernels above.
pub static MIPNET_INPUTS_F16: KernelSpec =
    KernelSpec::linear("mipnet_inputs_f16", spirv::MIPNET_INPUTS_F16, 9, 60);
pub static MIPNET_DENSE_F16: KernelSpec =
    KernelSpec::linear("mipnet_dense_f16", spirv::MIPNET_DENSE_F16, 3, 24);
pub static MIPNET_FINISH_F16: KernelSpec =
    KernelSpec::linear("mipnet_finish_f16", spirv::MIPNET_FINISH_F16, 4, 16);

/// How weights and activations are stored on the device; arithmetic is f32 in both.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// 32-bit floats: the reference path.
    F32,
    /// 16-bit floats (half the memory traffic); needs storageBuffer16BitAccess.
    F16,
}

impl Precision {
    /// The default on `ctx`: F16 on GPUs with 16-bit storage, F32 on CPU
    /// devices (lavapipe converts each half on load, which costs more than
    /// the bandwidth it saves there).
    pub fn default_for(ctx: &Context) -> Precision {
        let info = ctx.device_info();
        if info.storage_buffer_16bit && info.kind != DeviceKind::Cpu {
            Precision::F16
        } else {
            Precision::F32
        }
    }

    fn bytes(self) -> u64 {
        match self {
            Precision::F32 => 4,
            Precision::F16 => 2,
        }
    }
}

/// Outputs per invocation of `mipnet_dense` (its specialisation constant
/// GROUPS is `BLOCK / 4`, at most the shader's MAX_GROUPS, 16).
const BLOCK: usize = 16;

/// Feature rows of `inputs` inputs in the scratch buffers: `mipnet_dense`
/// reads them four at a time, the rows past `inputs` hold zeros.
fn input_rows(inputs: usize) -> usize {
    inputs.div_ceil(4) * 4
}

/// How [`pyramid_gpu`] runs.
#[derive(Clone, Copy, Debug, Default)]
pub struct GpuOptions {
    /// Tile side in texels (a power of two >= 4); by default the largest
    /// that keeps every binding of a tile within the device's limits.
    pub tile: Option<u32>,
    /// Texels per chunk of a level (a multiple of 64); by default as many as
    /// the scratch buffers' binding limit allows, at most 65536.
    pub chunk: Option<u32>,
    /// Storage precision; by default [`Precision::default_for`] the device.
    pub precision: Option<Precision>,
}

/// Where one layer lives in the packed weights and how it is dispatched.
#[derive(Clone, Copy, Debug)]
struct LayerPlan {
    /// vec4 index of its first block.
    offset: u32,
    /// Input rows it reads (a multiple of 4).
    inputs: u32,
    /// Blocks of [`BLOCK`] outputs.
    blocks: u32,
    slope: f32,
}

/// Packs the layers of one network for `mipnet_dense` (see the shader):
/// per block of [`BLOCK`] outputs, `BLOCK / 4` vec4 per input row, then
/// `BLOCK / 4` vec4 of biases. Hidden widths are padded to [`BLOCK`] with
/// zero weights (their outputs stay 0).
fn pack_mlp(mlp: &super::Mlp, first_rows: usize, out: &mut Vec<[f32; 4]>) -> Vec<LayerPlan> {
    let mut rows = first_rows;
    let last = mlp.layers.len() - 1;
    let mut plans = vec![];
    for (l, layer) in mlp.layers.iter().enumerate() {
        let blocks = layer.outputs.div_ceil(BLOCK);
        let weight = |i: usize, o: usize| {
            if i < layer.inputs && o < layer.outputs {
                layer.weight[i * layer.outputs + o]
            } else {
                0.0
            }
        };
        plans.push(LayerPlan {
            offset: out.len() as u32,
            inputs: rows as u32,
            blocks: blocks as u32,
            slope: if l == last { 1.0 } else { super::LEAKY_SLOPE },
        });
        for b in 0..blocks {
            for i in 0..rows {
                for q in 0..BLOCK / 4 {
                    out.push(std::array::from_fn(|j| weight(i, b * BLOCK + q * 4 + j)));
                }
            }
            for q in 0..BLOCK / 4 {
                out.push(std::array::from_fn(|j| {
                    layer
                        .bias
                        .get(b * BLOCK + q * 4 + j)
                        .copied()
                        .unwrap_or(0.0)
                }));
            }
        }
        rows = blocks * BLOCK;
    }
    plans
}

/// The uploaded networks and their pipelines.
struct Network {
    precision: Precision,
    weights: Buffer,
    a: Vec<LayerPlan>,
    b: Vec<LayerPlan>,
    /// Feature rows the scratch buffers need.
    rows: u32,
    /// Base filters, and H_A's and H_B's input rows.
    bases: u32,
    /// Bit 0: H_A takes the base texels around its texel; bit 1: H_B does.
    neighbours: u32,
    a_rows: u32,
    b_rows: u32,
    inputs: Arc<Kernel>,
    finish: Arc<Kernel>,
    /// `mipnet_dense` per input count.
    dense: HashMap<u32, Arc<Kernel>>,
}

impl Network {
    fn new(ctx: &Context, model: &Model, precision: Precision) -> Result<Network> {
        if precision == Precision::F16 && !ctx.device_info().storage_buffer_16bit {
            return Err(Error::InvalidArgument(format!(
                "{} has no storageBuffer16BitAccess for the f16 path",
                ctx.device_info().name
            )));
        }
        let (dense_spec, inputs_spec, finish_spec) = match precision {
            Precision::F32 => (&MIPNET_DENSE, &MIPNET_INPUTS, &MIPNET_FINISH),
            Precision::F16 => (&MIPNET_DENSE_F16, &MIPNET_INPUTS_F16, &MIPNET_FINISH_F16),
        };
        let (a_rows, b_rows) = (
            input_rows(model.a.layers[0].inputs),
            input_rows(model.b.layers[0].inputs),
        );
        let mut packed = vec![];
        let a = pack_mlp(&model.a, a_rows, &mut packed);
        let b = pack_mlp(&model.b, b_rows, &mut packed);
        let rows = a
            .iter()
            .chain(&b)
            .map(|l| l.inputs.max(l.blocks * BLOCK as u32))
            .max()
            .unwrap_or(b_rows as u32);
        // Every pipeline of the run (the base filter's too), built in parallel.
        let mut inputs_counts: Vec<u32> = a.iter().chain(&b).map(|l| l.inputs).collect();
        inputs_counts.sort_unstable();
        inputs_counts.dedup();
        let mut requests: Vec<KernelRequest> = vec![(inputs_spec, vec![]), (finish_spec, vec![])];
        requests.extend(
            inputs_counts
                .iter()
                .map(|&n| (dense_spec, vec![n, (BLOCK / 4) as u32])),
        );
        for &base in &model.bases {
            requests.extend(crate::mip::kernel_requests(base));
        }
        let built = ctx.kernels_for(&requests)?;
        let dense: HashMap<u32, Arc<Kernel>> = inputs_counts
            .into_iter()
            .zip(built[2..].iter().cloned())
            .collect();
        let weights = match precision {
            Precision::F32 => Buffer::upload(ctx, "mipnet weights", &packed)?,
            Precision::F16 => {
                // Each vec4 as four halves, two per 32-bit word (little-endian f16vec4).
                let half = |v: f32| half::f16::from_f32(v).to_bits() as u32;
                let words: Vec<u32> = packed
                    .iter()
                    .flat_map(|v| [half(v[0]) | half(v[1]) << 16, half(v[2]) | half(v[3]) << 16])
                    .collect();
                Buffer::upload(ctx, "mipnet weights f16", &words)?
            }
        };
        Ok(Network {
            precision,
            weights,
            a,
            b,
            rows,
            bases: model.bases.len() as u32,
            neighbours: model.neighbours.a as u32 | (model.neighbours.b as u32) << 1,
            a_rows: a_rows as u32,
            b_rows: b_rows as u32,
            inputs: built[0].clone(),
            finish: built[1].clone(),
            dense,
        })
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
    (0..count)
        .map(|i| (i * tile, if i + 1 == count { n - i * tile } else { tile }))
        .collect()
}

/// The MIPNet chain of `level0` down to 1x1 on the GPU, level 0 included.
/// `progress(done, total)` is called after each tile.
pub fn pyramid_gpu(
    ctx: &Context,
    model: &Model,
    level0: &Material,
    options: &GpuOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Pyramid> {
    let tile = options.tile.unwrap_or_else(|| default_tile(ctx));
    if tile < 4 || !tile.is_power_of_two() {
        return Err(Error::InvalidArgument(format!(
            "tile side {tile} is not a power of two >= 4"
        )));
    }
    if model.neighbours.any() && tile < super::NEIGHBOUR_TILE {
        return Err(Error::InvalidArgument(format!(
            "tile side {tile}: {} sees its neighbours within {n}x{n} tiles, so tiles must be at least that",
            model.label(),
            n = super::NEIGHBOUR_TILE
        )));
    }
    let clock = Instant::now();
    let net = Network::new(
        ctx,
        model,
        options
            .precision
            .unwrap_or_else(|| Precision::default_for(ctx)),
    )?;
    let mut gpu_spans = vec![];
    let mut bases = vec![];
    for &filter in &model.bases {
        let pyramid = crate::mip::pyramid_gpu(ctx, filter, level0)?;
        gpu_spans.extend(pyramid.gpu_spans);
        bases.push(pyramid.levels);
    }
    let sizes = level_sizes(level0.width, level0.height);
    let mut out: Vec<Material> = vec![level0.clone()];
    out.extend(sizes[1..].iter().map(|&(w, h)| {
        Material::constant(
            w,
            h,
            [0.0; 3],
            [0.0, 0.0, 1.0],
            RoughnessTensor::default(),
            0.0,
            0.0,
        )
    }));
    let upload_ms = ms(clock);

    let clock = Instant::now();
    let (xs, ys) = (spans(level0.width, tile), spans(level0.height, tile));
    let tiled = xs.len() > 1 || ys.len() > 1;
    let tile_levels = if tiled {
        tile.trailing_zeros() as usize
    } else {
        sizes.len() - 1
    };
    let total = xs.len() * ys.len() + tiled as usize;
    for (t, (&(y, h), &(x, w))) in ys
        .iter()
        .flat_map(|y| xs.iter().map(move |x| (y, x)))
        .enumerate()
    {
        gpu_spans.extend(run_chain(
            ctx,
            &net,
            &bases,
            &mut out,
            0,
            tile_levels,
            Rect { x, y, w, h },
            options.chunk,
        )?);
        progress(t + 1, total);
    }
    if tiled && tile_levels + 1 < sizes.len() {
        let whole = Rect {
            x: 0,
            y: 0,
            w: level0.width,
            h: level0.height,
        };
        gpu_spans.extend(run_chain(
            ctx,
            &net,
            &bases,
            &mut out,
            tile_levels,
            sizes.len() - 1,
            whole,
            options.chunk,
        )?);
    }
    progress(total, total);
    let wall = WallTimes {
        upload_ms,
        execute_ms: ms(clock),
        download_ms: 0.0,
    };
    Ok(Pyramid {
        method: model.label(),
        levels: out,
        gpu_spans,
        wall,
    })
}

type Planes = [Buffer; 3];

fn upload_rect(ctx: &Context, m: &Material, rect: Rect) -> Result<Planes> {
    let n = rect.texels();
    let upload = |name: &str, fill: &dyn Fn(&mut [[f32; 4]])| {
        Buffer::upload_with(ctx, name, n, |p: &mut [[f32; 4]]| fill(p))
    };
    Ok([
        upload("surface", &|p| {
            planes::pack_rect(m, rect, planes::Plane::Surface, p)
        })?,
        upload("normal", &|p| {
            planes::pack_rect(m, rect, planes::Plane::Normal, p)
        })?,
        upload("tensor", &|p| {
            planes::pack_rect(m, rect, planes::Plane::Tensor, p)
        })?,
    ])
}

/// The normal and tensor planes of `rect` of each of `bases`, one after the
/// other in one buffer per plane (as `mipnet_inputs` reads them).
fn upload_bases(ctx: &Context, bases: &[&Material], rect: Rect) -> Result<[Buffer; 2]> {
    let n = rect.texels();
    let upload = |name: &str, plane: planes::Plane| {
        Buffer::upload_with(ctx, name, n * bases.len(), |p: &mut [[f32; 4]]| {
            for (base, part) in bases.iter().zip(p.chunks_exact_mut(n)) {
                planes::pack_rect(base, rect, plane, part);
            }
        })
    };
    Ok([
        upload("base normals", planes::Plane::Normal)?,
        upload("base tensors", planes::Plane::Tensor)?,
    ])
}

/// Levels `first + 1..=last` of `rect` (level-0 coordinates) from levels
/// `first - 1` (past level 0) and `first` of `out` and the base filters'
/// pyramids `bases`, written back into `out`.
#[allow(clippy::too_many_arguments)]
fn run_chain(
    ctx: &Context,
    net: &Network,
    bases: &[Vec<Material>],
    out: &mut [Material],
    first: usize,
    last: usize,
    rect: Rect,
    chunk: Option<u32>,
) -> Result<Vec<GpuSpan>> {
    let sizes = level_sizes(rect.w, rect.h);
    let at = |k: usize| Rect {
        x: rect.x >> k,
        y: rect.y >> k,
        w: sizes[k].0,
        h: sizes[k].1,
    };
    let mut levels: Vec<Option<Planes>> = (0..=last).map(|_| None).collect();
    for k in first.saturating_sub(1)..=first {
        levels[k] = Some(upload_rect(ctx, &out[k], at(k))?);
    }
    let mut base_planes = vec![];
    for k in first + 1..=last {
        let bytes = at(k).texels() as u64 * TEXEL_BYTES;
        let alloc = |name| Buffer::new(ctx, name, bytes, MemoryLocation::GpuOnly);
        levels[k] = Some([alloc("surface")?, alloc("normal")?, alloc("tensor")?]);
        let level: Vec<&Material> = bases.iter().map(|p| &p[k]).collect();
        base_planes.push(upload_bases(ctx, &level, at(k))?);
    }
    let missing = || Error::Internal("mipnet level planes missing".into());
    let largest = (first + 1..=last)
        .map(|k| at(k).texels() as u32)
        .max()
        .unwrap_or(1);
    let scratch = Scratch::new(ctx, net, largest, chunk)?;
    let mut batch = Batch::new(ctx, (last - first + 1) as u32)?;
    batch.mark("start");
    for k in first + 1..=last {
        let (src, dst) = (
            levels[k - 1].as_ref().ok_or_else(missing)?,
            levels[k].as_ref().ok_or_else(missing)?,
        );
        record_level(ctx, &mut batch, src, dst, sizes[k - 1], sizes[k], true)?;
        batch.barrier();
        let k2 = if k >= 2 { levels[k - 2].as_ref() } else { None };
        let size = Sizes {
            k2: if k >= 2 { sizes[k - 2] } else { sizes[k - 1] },
            k1: sizes[k - 1],
            dst: sizes[k],
            level: k as u32,
        };
        let planes = LevelPlanes {
            k2: k2.unwrap_or(src),
            k1: src,
            base: &base_planes[k - first - 1],
            dst,
            has_b: k2.is_some(),
        };
        record_mipnet_level(&mut batch, net, &scratch, planes, size)?;
        batch.mark(format!("level {k}"));
    }
    let spans = batch.submit_and_wait()?;
    for k in first + 1..=last {
        let planes = levels[k].as_mut().ok_or_else(missing)?;
        let rect = at(k);
        for (buffer, plane) in planes.iter_mut().zip(planes::PLANES) {
            buffer.read_with(ctx, rect.texels(), |texels: &[[f32; 4]]| {
                planes::unpack_rect(&mut out[k], rect, plane, texels)
            })?;
        }
    }
    Ok(spans)
}

/// The scratch buffers of a chain: activations ping-pong (x, y) and the base
/// term, feature-major with `stride` texels per row.
struct Scratch {
    x: Buffer,
    y: Buffer,
    base: Buffer,
    stride: u32,
}

impl Scratch {
    fn new(ctx: &Context, net: &Network, largest: u32, chunk: Option<u32>) -> Result<Scratch> {
        let element = net.precision.bytes();
        let limit = ctx.device.max_binding_bytes / (net.rows as u64 * element);
        let chunk = match chunk {
            Some(c) if c == 0 || c % 64 != 0 => {
                return Err(Error::InvalidArgument(format!(
                    "chunk of {c} texels is not a positive multiple of 64"
                )))
            }
            Some(c) => c as u64,
            None => (limit / 64 * 64).clamp(64, 65536),
        };
        let stride = chunk.min((largest as u64).div_ceil(64) * 64) as u32;
        let bytes =
            |rows: u32, element: u64| (rows as u64 * stride as u64 * element).div_ceil(4) * 4;
        Ok(Scratch {
            x: Buffer::new(
                ctx,
                "mipnet x",
                bytes(net.rows, element),
                MemoryLocation::GpuOnly,
            )?,
            y: Buffer::new(
                ctx,
                "mipnet y",
                bytes(net.rows, element),
                MemoryLocation::GpuOnly,
            )?,
            base: Buffer::new(
                ctx,
                "mipnet base",
                bytes(5 * net.bases, 4),
                MemoryLocation::GpuOnly,
            )?,
            stride,
        })
    }
}

/// Level sizes of one MIPNet step, and its level k.
struct Sizes {
    k2: (u32, u32),
    k1: (u32, u32),
    dst: (u32, u32),
    level: u32,
}

/// Planes of one MIPNet step (k2 = k1 at level 1, where H_B does not run);
/// `base` holds the base filters' normals and tensors of the level.
struct LevelPlanes<'a> {
    k2: &'a Planes,
    k1: &'a Planes,
    base: &'a [Buffer; 2],
    dst: &'a Planes,
    has_b: bool,
}

/// Records the dense layers of `plans`, ping-ponging between x and y
/// starting from x; returns whether the result is in y.
fn record_mlp<'a>(
    batch: &mut Batch<'a>,
    net: &'a Network,
    scratch: &'a Scratch,
    plans: &[LayerPlan],
    count: u32,
) -> Result<bool> {
    let mut in_y = false;
    for plan in plans {
        let kernel = net
            .dense
            .get(&plan.inputs)
            .ok_or_else(|| Error::Internal("dense kernel missing".into()))?;
        let (src, dst) = if in_y {
            (&scratch.y, &scratch.x)
        } else {
            (&scratch.x, &scratch.y)
        };
        for block in 0..plan.blocks {
            let groups = (BLOCK / 4) as u32;
            let offset = plan.offset + block * (plan.inputs + 1) * groups;
            let push = push_words(&[
                offset,
                offset + plan.inputs * groups,
                block,
                count,
                scratch.stride,
                plan.slope.to_bits(),
            ]);
            batch.dispatch(
                kernel,
                &[
                    BufferRange::whole(&net.weights),
                    BufferRange::whole(src),
                    BufferRange::whole(dst),
                ],
                &push,
                [count.div_ceil(64), 1, 1],
            )?;
        }
        batch.barrier();
        in_y = !in_y;
    }
    Ok(in_y)
}

/// Records one MIPNet level, chunk by chunk: inputs, H_A, (H_B's inputs, H_B,) finish.
fn record_mipnet_level<'a>(
    batch: &mut Batch<'a>,
    net: &'a Network,
    scratch: &'a Scratch,
    planes: LevelPlanes<'a>,
    size: Sizes,
) -> Result<()> {
    let whole = BufferRange::whole;
    let texels = size.dst.0 * size.dst.1;
    // The inputs kernel reads H_A's output (delta) from y: H_A has an odd number of layers.
    let input_bindings = [
        whole(&planes.k2[1]),
        whole(&planes.k2[2]),
        whole(&planes.k1[1]),
        whole(&planes.k1[2]),
        whole(&planes.base[0]),
        whole(&planes.base[1]),
        whole(&scratch.base),
        whole(&scratch.y),
        whole(&scratch.x),
    ];
    let mut first = 0;
    while first < texels {
        let count = scratch.stride.min(texels - first);
        let groups = [count.div_ceil(64), 1, 1];
        let inputs = |stage: u32| {
            push_words(&[
                size.k2.0,
                size.k2.1,
                size.k1.0,
                size.k1.1,
                size.dst.0,
                size.dst.1,
                first,
                count,
                scratch.stride,
                stage,
                net.bases,
                net.a_rows,
                net.b_rows,
                size.level,
                net.neighbours,
            ])
        };
        batch.dispatch(&net.inputs, &input_bindings, &inputs(0), groups)?;
        batch.barrier();
        let mut in_y = record_mlp(batch, net, scratch, &net.a, count)?;
        if planes.has_b {
            if !in_y {
                return Err(Error::Internal(
                    "H_A's output must end in the y scratch buffer".into(),
                ));
            }
            batch.dispatch(&net.inputs, &input_bindings, &inputs(1), groups)?;
            batch.barrier();
            in_y = record_mlp(batch, net, scratch, &net.b, count)?;
        }
        let delta = if in_y { &scratch.y } else { &scratch.x };
        let bindings = [
            whole(&scratch.base),
            whole(delta),
            whole(&planes.dst[1]),
            whole(&planes.dst[2]),
        ];
        batch.dispatch(
            &net.finish,
            &bindings,
            &push_words(&[first, count, scratch.stride, net.bases]),
            groups,
        )?;
        batch.barrier();
        first += count;
    }
    Ok(())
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
