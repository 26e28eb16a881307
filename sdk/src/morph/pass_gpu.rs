//! The morph pass and the linear-blend baseline as Vulkan compute
//! (shaders/morph_blend.comp, morph_normal.comp, morph_linear.comp). The
//! passes run in bands of output rows, each binding the input rows it can
//! reach (the morph: within the warp's largest displacement).

use super::color::ColorSpace;
use super::{Alpha, Pair, Prepared};
use crate::error::{Error, Result};
use crate::gpu::{push_words, spirv, Batch, Buffer, BufferRange, Context, KernelSpec};
use crate::material::{Material, RoughnessTensor};
use crate::mip::planes::{self, TEXEL_BYTES};

/// `shaders/morph_blend.comp`.
pub static MORPH_BLEND: KernelSpec = KernelSpec::linear("morph_blend", spirv::MORPH_BLEND, 12, 84);
/// `shaders/morph_normal.comp`.
pub static MORPH_NORMAL: KernelSpec =
    KernelSpec::linear("morph_normal", spirv::MORPH_NORMAL, 3, 32);
/// `shaders/morph_linear.comp`.
pub static MORPH_LINEAR: KernelSpec =
    KernelSpec::linear("morph_linear", spirv::MORPH_LINEAR, 9, 64);

/// Texels per dispatch (65535 workgroups of 64).
const TEXELS_PER_DISPATCH: u32 = 65_535 * 64;

type Planes = [Buffer; 3];

fn upload_planes(
    ctx: &Context,
    n: usize,
    texel: impl Fn(usize) -> [[f32; 4]; 3],
) -> Result<Planes> {
    let texels: Vec<[[f32; 4]; 3]> = (0..n).map(texel).collect();
    let plane = |j: usize, name: &str| {
        Buffer::upload(ctx, name, &texels.iter().map(|t| t[j]).collect::<Vec<_>>())
    };
    Ok([
        plane(0, "morph surface")?,
        plane(1, "morph normal")?,
        plane(2, "morph tensor")?,
    ])
}

/// A prepared material's planes (color + metallic, detail + height,
/// tensor) stored with `pad` wrapped copies of its rows above and below,
/// so that any window of rows is contiguous.
struct Padded {
    planes: Planes,
    width: u32,
    height: u32,
    pad: u32,
}

impl Padded {
    /// The planes of `m`, `texel(j)` giving texel j's three plane values.
    fn of(
        ctx: &Context,
        m: &Material,
        pad: u32,
        texel: impl Fn(usize) -> [[f32; 4]; 3],
    ) -> Result<Padded> {
        let (w, h) = (m.width as usize, m.height as usize);
        let rows = h + 2 * pad as usize;
        let planes = upload_planes(ctx, rows * w, |i| {
            let y = (i / w) as i64 - pad as i64;
            texel(y.rem_euclid(h as i64) as usize * w + i % w)
        })?;
        Ok(Padded {
            planes,
            width: m.width,
            height: m.height,
            pad,
        })
    }

    /// Color + metallic, detail + height, tensor of a prepared material.
    fn prepared(ctx: &Context, p: &Prepared, pad: u32) -> Result<Padded> {
        let m = &p.material;
        Padded::of(ctx, m, pad, |j| {
            let (c, d, t) = (m.base_color[j], p.detail[j], m.roughness[j]);
            [
                [c[0], c[1], c[2], m.metallic[j]],
                [d.x, d.y, d.z, m.height_map[j]],
                [t.a, t.b, t.c, 0.0],
            ]
        })
    }

    /// Color + metallic, normal + height, tensor of a material.
    fn material(ctx: &Context, m: &Material, pad: u32) -> Result<Padded> {
        Padded::of(ctx, m, pad, |j| {
            let (c, n, t) = (m.base_color[j], m.normal[j], m.roughness[j]);
            [
                [c[0], c[1], c[2], m.metallic[j]],
                [n[0], n[1], n[2], m.height_map[j]],
                [t.a, t.b, t.c, 0.0],
            ]
        })
    }

    /// Unwrapped rows `[first, end)` a band of output rows `[r0, r1)` (of
    /// `out_h`) reads when samples lie within `reach` (uv) of the texel.
    fn rows_for(&self, (r0, r1): (u32, u32), out_h: u32, reach: f32) -> (i64, i64) {
        let h = self.height as f32;
        let lo = (((r0 as f32 + 0.5) / out_h as f32 - reach) * h - 0.5).floor() as i64 - 1;
        let hi = (((r1 as f32 - 0.5) / out_h as f32 + reach) * h - 0.5).floor() as i64 + 2;
        (
            lo.max(-(self.pad as i64)),
            (hi + 1).min(self.height as i64 + self.pad as i64),
        )
    }

    fn window_bytes(&self, rows: (i64, i64)) -> u64 {
        (rows.1 - rows.0) as u64 * self.width as u64 * TEXEL_BYTES
    }

    /// The bound windows of the three planes over `rows`, and the element of
    /// the first row's first texel.
    fn windows(&self, ctx: &Context, rows: (i64, i64)) -> ([BufferRange<'_>; 3], u32) {
        let first = (rows.0 + self.pad as i64) as u64 * self.width as u64;
        let count = (rows.1 - rows.0) as u64 * self.width as u64;
        let w = |j: usize| planes::window(ctx, &self.planes[j], first, count);
        let ((s, base), (d, _), (t, _)) = (w(0), w(1), w(2));
        ([s, d, t], base)
    }
}

/// Padding rows that cover a reach of `reach` (uv) in a plane of `h` rows.
fn pad_rows(reach: f32, h: u32) -> u32 {
    ((reach * h as f32).ceil() as u32 + 2).min(4 * h)
}

/// Splits `h` output rows into bands whose every window fits a binding.
fn morph_bands(
    ctx: &Context,
    a: &Padded,
    b: &Padded,
    (w, h): (u32, u32),
    reach: f32,
) -> Result<Vec<(u32, u32)>> {
    let align = ctx.device_info().min_storage_buffer_offset_alignment.max(1);
    let limit = ctx.device.max_binding_bytes.saturating_sub(align);
    let fits = |r0: u32, r1: u32| {
        let out = (r1 - r0 + 2) as u64 * w as u64 * TEXEL_BYTES;
        out <= limit
            && a.window_bytes(a.rows_for((r0, r1), h, reach)) <= limit
            && b.window_bytes(b.rows_for((r0, r1), h, 2.0 * reach)) <= limit
    };
    let mut bands = vec![];
    let mut r0 = 0;
    while r0 < h {
        if !fits(r0, r0 + 1) {
            return Err(Error::DeviceLimit(format!(
                "one output row of the morph reads more than the device's binding limit of {} MiB",
                limit >> 20
            )));
        }
        // The largest band from r0 that fits (fits is monotone in r1).
        let (mut lo, mut hi) = (r0 + 1, h);
        while lo < hi {
            let mid = (lo + hi).div_ceil(2);
            if fits(r0, mid) {
                lo = mid;
            } else {
                hi = mid - 1;
            }
        }
        bands.push((r0, lo));
        r0 = lo;
    }
    Ok(bands)
}

fn output_planes(ctx: &Context, n: usize, count: usize) -> Result<Vec<Buffer>> {
    (0..count)
        .map(|_| Buffer::upload(ctx, "morph output", &vec![[0.0f32; 4]; n]))
        .collect()
}

/// Dispatches `kernel` over texels `[first, end)` in chunks, `push` getting
/// the first texel of each.
fn dispatch_texels<'a>(
    batch: &mut Batch<'a>,
    kernel: &crate::gpu::Kernel,
    bindings: &[BufferRange<'a>],
    mut first: u32,
    end: u32,
    push: impl Fn(u32) -> Vec<u8>,
) -> Result<()> {
    while first < end {
        let count = TEXELS_PER_DISPATCH.min(end - first);
        batch.dispatch(kernel, bindings, &push(first), [count.div_ceil(64), 1, 1])?;
        first += count;
    }
    Ok(())
}

/// Submits `batch`, waits, and returns the GPU milliseconds between its
/// marks (the wall clock of the submission where there are no timestamps).
fn submit(batch: Batch) -> Result<f64> {
    let clock = std::time::Instant::now();
    let spans = batch.submit_and_wait()?;
    Ok(if spans.is_empty() {
        clock.elapsed().as_secs_f64() * 1e3
    } else {
        spans.iter().map(|s| s.milliseconds).sum()
    })
}

fn assemble(
    w: u32,
    h: u32,
    surface: Vec<[f32; 4]>,
    normal: Vec<[f32; 4]>,
    height: &[[f32; 4]],
    tensor: Vec<[f32; 4]>,
) -> Material {
    Material {
        width: w,
        height: h,
        base_color: surface.iter().map(|s| [s[0], s[1], s[2]]).collect(),
        normal: normal.iter().map(|n| [n[0], n[1], n[2]]).collect(),
        roughness: tensor
            .iter()
            .map(|t| RoughnessTensor {
                a: t[0],
                b: t[1],
                c: t[2],
            })
            .collect(),
        metallic: surface.iter().map(|s| s[3]).collect(),
        height_map: height.iter().map(|d| d[3]).collect(),
        occlusion: vec![],
    }
}

/// What the blend pass reads besides the output: both padded materials,
/// their LUTs, the grid and the ratio.
struct BlendInputs {
    a: Padded,
    b: Padded,
    luts: Buffer,
    nodes: Buffer,
    alpha_map: Buffer,
    /// The uniform ratio (0 with a map).
    alpha_value: f32,
    /// The ratio map's size ((0, 0) for a uniform ratio).
    alpha_size: (u32, u32),
    /// The grid's largest node displacement.
    reach: f32,
}

impl BlendInputs {
    fn upload(ctx: &Context, pair: &Pair, alpha: &Alpha) -> Result<BlendInputs> {
        let reach = pair.grid.max_displacement();
        let (am, bm) = (&pair.a.material, &pair.b.material);
        let luts: Vec<f32> = pair
            .a
            .luts
            .iter()
            .chain(&pair.b.luts)
            .flat_map(|l| l.gaussianise.iter().chain(&l.inverse).copied())
            .collect();
        let nodes: Vec<f32> = pair.grid.nodes.iter().flat_map(|p| [p.x, p.y]).collect();
        let (alpha_value, alpha_size, alpha_values) = match alpha {
            Alpha::Uniform(v) => (*v, (0, 0), vec![0.0]),
            Alpha::Map(g) => (0.0, (g.width as u32, g.height as u32), g.values.clone()),
        };
        Ok(BlendInputs {
            a: Padded::prepared(ctx, &pair.a, pad_rows(reach, am.height))?,
            b: Padded::prepared(ctx, &pair.b, pad_rows(2.0 * reach, bm.height))?,
            luts: Buffer::upload(ctx, "morph luts", &luts)?,
            nodes: Buffer::upload(ctx, "morph grid", &nodes)?,
            alpha_map: Buffer::upload(ctx, "morph alpha map", &alpha_values)?,
            alpha_value,
            alpha_size,
            reach,
        })
    }
}

/// The morph of `pair` at the user's ratio `alpha` on the GPU, and the GPU
/// milliseconds of its two passes. Maps larger than a binding run in bands
/// of output rows.
pub fn morph_gpu(ctx: &Context, pair: &Pair, alpha: &Alpha) -> Result<(Material, f64)> {
    super::check_alpha(alpha)?;
    let inputs = BlendInputs::upload(ctx, pair, &pair.ratio(alpha))?;
    let (w, h) = (pair.a.material.width, pair.a.material.height);
    let n = (w * h) as usize;
    // Surface, detail + height (one padding row above and below), tensor + ratio, normal.
    let mut out = output_planes(ctx, n, 4)?;
    out[1] = Buffer::upload(
        ctx,
        "morph detail out",
        &vec![[0.0f32; 4]; n + 2 * w as usize],
    )?;
    let bands = morph_bands(ctx, &inputs.a, &inputs.b, (w, h), inputs.reach)?;
    let mut batch = Batch::new(ctx, 3)?;
    batch.mark("start");
    record_blend(ctx, &mut batch, pair, &inputs, &out, &bands)?;
    batch.mark("blend");
    batch.barrier();
    // The wrapped padding rows of the detail plane: row h - 1 above row 0, row 0 below row h - 1.
    let bytes = w as u64 * TEXEL_BYTES;
    batch.copy_region(&out[1], h as u64 * bytes, &out[1], 0, bytes);
    batch.copy_region(&out[1], bytes, &out[1], (h as u64 + 1) * bytes, bytes);
    batch.barrier();
    record_normals(ctx, &mut batch, pair, &out, &bands)?;
    batch.mark("normal");
    let ms = submit(batch)?;
    let normals = out[3].download::<[f32; 4]>(ctx, n)?;
    let tensor = out[2].download::<[f32; 4]>(ctx, n)?;
    let detail = out[1].download::<[f32; 4]>(ctx, n + w as usize)?;
    let surface = out[0].download::<[f32; 4]>(ctx, n)?;
    Ok((
        assemble(w, h, surface, normals, &detail[w as usize..], tensor),
        ms,
    ))
}

/// Records the blend pass over `bands` of output rows: surface, detail
/// (+ height) and tensor (+ ratio) into `out[0..3]`.
fn record_blend<'a>(
    ctx: &'a Context,
    batch: &mut Batch<'a>,
    pair: &Pair,
    inputs: &'a BlendInputs,
    out: &'a [Buffer],
    bands: &[(u32, u32)],
) -> Result<()> {
    let blend = ctx.kernel(&MORPH_BLEND)?;
    let (am, bm) = (&pair.a.material, &pair.b.material);
    let (w, h, row) = (am.width, am.height, am.width as u64);
    let (a, b, reach) = (&inputs.a, &inputs.b, inputs.reach);
    let ycbcr = (pair.space == ColorSpace::YCbCr) as u32;
    for &(r0, r1) in bands {
        let (ra, rb) = (
            a.rows_for((r0, r1), h, reach),
            b.rows_for((r0, r1), h, 2.0 * reach),
        );
        let ((wa, a_base), (wb, b_base)) = (a.windows(ctx, ra), b.windows(ctx, rb));
        let band = (r1 - r0) as u64 * row;
        let (surface, out_base) = planes::window(ctx, &out[0], r0 as u64 * row, band);
        let (detail, _) = planes::window(ctx, &out[1], r0 as u64 * row, band + row);
        let (tensor, _) = planes::window(ctx, &out[2], r0 as u64 * row, band);
        let fixed = [
            BufferRange::whole(&inputs.luts),
            BufferRange::whole(&inputs.nodes),
            BufferRange::whole(&inputs.alpha_map),
            surface,
            detail,
            tensor,
        ];
        let bindings: Vec<BufferRange> = wa.into_iter().chain(wb).chain(fixed).collect();
        let out_first = r0 * w;
        dispatch_texels(batch, &blend, &bindings, out_first, r1 * w, |first| {
            push_words(&[
                w,
                h,
                am.width,
                am.height,
                bm.width,
                bm.height,
                pair.grid.n as u32,
                inputs.alpha_size.0,
                inputs.alpha_size.1,
                ycbcr,
                first,
                inputs.alpha_value.to_bits(),
                reach.to_bits(),
                ra.0 as i32 as u32,
                a_base,
                (ra.1 - ra.0) as u32,
                rb.0 as i32 as u32,
                b_base,
                (rb.1 - rb.0) as u32,
                out_first,
                out_base,
            ])
        })?;
    }
    Ok(())
}

/// Records the normal pass over `bands`: normals from the blended detail
/// and height (`out[1]`, padded) into `out[3]`.
fn record_normals<'a>(
    ctx: &'a Context,
    batch: &mut Batch<'a>,
    pair: &Pair,
    out: &'a [Buffer],
    bands: &[(u32, u32)],
) -> Result<()> {
    let normal = ctx.kernel(&MORPH_NORMAL)?;
    let (w, h) = (pair.a.material.width, pair.a.material.height);
    let row = w as u64;
    let (ka, kb) = (pair.a.height_factor, pair.b.height_factor);
    for &(r0, r1) in bands {
        let band = (r1 - r0) as u64 * row;
        let (detail, detail_base) = planes::window(ctx, &out[1], r0 as u64 * row, band + 2 * row);
        let (tensor, out_base) = planes::window(ctx, &out[2], r0 as u64 * row, band);
        let (normals, _) = planes::window(ctx, &out[3], r0 as u64 * row, band);
        let band_first = r0 * w;
        dispatch_texels(
            batch,
            &normal,
            &[detail, tensor, normals],
            band_first,
            r1 * w,
            |first| {
                push_words(&[
                    w,
                    h,
                    first,
                    ka.to_bits(),
                    kb.to_bits(),
                    band_first,
                    detail_base,
                    out_base,
                ])
            },
        )?;
    }
    Ok(())
}

/// The linear blend of `a` and `b` at `t` on the GPU (on `a`'s texel grid),
/// and the GPU milliseconds of its pass; in bands of rows like the morph.
pub fn linear_blend_gpu(
    ctx: &Context,
    a: &Material,
    b: &Material,
    t: f32,
) -> Result<(Material, f64)> {
    let (pa, pb) = (
        Padded::material(ctx, a, pad_rows(0.0, a.height))?,
        Padded::material(ctx, b, pad_rows(0.0, b.height))?,
    );
    let (w, h) = (a.width, a.height);
    let (n, row) = ((w * h) as usize, w as u64);
    let mut out = output_planes(ctx, n, 3)?;
    let kernel = ctx.kernel(&MORPH_LINEAR)?;
    let mut batch = Batch::new(ctx, 2)?;
    batch.mark("start");
    for (r0, r1) in morph_bands(ctx, &pa, &pb, (w, h), 0.0)? {
        let (ra, rb) = (pa.rows_for((r0, r1), h, 0.0), pb.rows_for((r0, r1), h, 0.0));
        let ((wa, a_base), (wb, b_base)) = (pa.windows(ctx, ra), pb.windows(ctx, rb));
        let band = (r1 - r0) as u64 * row;
        let (surface, out_base) = planes::window(ctx, &out[0], r0 as u64 * row, band);
        let (normal, _) = planes::window(ctx, &out[1], r0 as u64 * row, band);
        let (tensor, _) = planes::window(ctx, &out[2], r0 as u64 * row, band);
        let bindings: Vec<BufferRange> = wa
            .into_iter()
            .chain(wb)
            .chain([surface, normal, tensor])
            .collect();
        let out_first = r0 * w;
        dispatch_texels(&mut batch, &kernel, &bindings, out_first, r1 * w, |first| {
            push_words(&[
                w,
                h,
                a.width,
                a.height,
                b.width,
                b.height,
                first,
                t.to_bits(),
                ra.0 as i32 as u32,
                a_base,
                (ra.1 - ra.0) as u32,
                rb.0 as i32 as u32,
                b_base,
                (rb.1 - rb.0) as u32,
                out_first,
                out_base,
            ])
        })?;
    }
    batch.mark("linear");
    let ms = submit(batch)?;
    let tensor = out[2].download::<[f32; 4]>(ctx, n)?;
    let normal = out[1].download::<[f32; 4]>(ctx, n)?;
    let surface = out[0].download::<[f32; 4]>(ctx, n)?;
    Ok((assemble(w, h, surface, normal.clone(), &normal, tensor), ms))
}
