//! The morph pass and the linear-blend baseline as Vulkan compute
//! (shaders/morph_blend.comp, morph_normal.comp, morph_linear.comp). Each
//! input plane is bound whole (the pass reads anywhere the warp points), so
//! a plane must fit the device's binding limit.

use super::colour::ColourSpace;
use super::{Alpha, Pair, Prepared};
use crate::error::{Error, Result};
use crate::gpu::{push_words, spirv, Batch, Buffer, BufferRange, Context, KernelSpec};
use crate::material::{Material, RoughnessTensor};
use crate::mip::planes::TEXEL_BYTES;

/// `shaders/morph_blend.comp`.
pub static MORPH_BLEND: KernelSpec = KernelSpec::linear("morph_blend", spirv::MORPH_BLEND, 12, 48);
/// `shaders/morph_normal.comp`.
pub static MORPH_NORMAL: KernelSpec = KernelSpec::linear("morph_normal", spirv::MORPH_NORMAL, 3, 20);
/// `shaders/morph_linear.comp`.
pub static MORPH_LINEAR: KernelSpec = KernelSpec::linear("morph_linear", spirv::MORPH_LINEAR, 9, 32);

/// Texels per dispatch (65535 workgroups of 64).
const TEXELS_PER_DISPATCH: u32 = 65_535 * 64;

type Planes = [Buffer; 3];

fn check_fits(ctx: &Context, m: &Material) -> Result<()> {
    let bytes = m.texels() as u64 * TEXEL_BYTES;
    if bytes > ctx.device.max_binding_bytes {
        return Err(Error::GpuMemory(format!(
            "a {}x{} plane takes {} MiB, more than the {} MiB this device binds at once; morph it on the CPU or at a smaller size",
            m.width,
            m.height,
            bytes >> 20,
            ctx.device.max_binding_bytes >> 20
        )));
    }
    Ok(())
}

fn upload_planes(ctx: &Context, n: usize, texel: impl Fn(usize) -> [[f32; 4]; 3]) -> Result<Planes> {
    let texels: Vec<[[f32; 4]; 3]> = (0..n).map(texel).collect();
    let plane = |j: usize, name: &str| Buffer::upload(ctx, name, &texels.iter().map(|t| t[j]).collect::<Vec<_>>());
    Ok([plane(0, "morph surface")?, plane(1, "morph normal")?, plane(2, "morph tensor")?])
}

/// Colour + metallic, detail + height, tensor.
fn prepared_planes(ctx: &Context, p: &Prepared) -> Result<Planes> {
    let m = &p.material;
    upload_planes(ctx, m.texels(), |i| {
        let (c, d, t) = (m.base_color[i], p.detail[i], m.roughness[i]);
        [[c[0], c[1], c[2], m.metallic[i]], [d.x, d.y, d.z, m.height_map[i]], [t.a, t.b, t.c, 0.0]]
    })
}

/// Colour + metallic, normal + height, tensor.
fn material_planes(ctx: &Context, m: &Material) -> Result<Planes> {
    upload_planes(ctx, m.texels(), |i| {
        let (c, n, t) = (m.base_color[i], m.normal[i], m.roughness[i]);
        [[c[0], c[1], c[2], m.metallic[i]], [n[0], n[1], n[2], m.height_map[i]], [t.a, t.b, t.c, 0.0]]
    })
}

fn output_planes(ctx: &Context, n: usize, count: usize) -> Result<Vec<Buffer>> {
    (0..count).map(|_| Buffer::upload(ctx, "morph output", &vec![[0.0f32; 4]; n])).collect()
}

/// Dispatches `kernel` over `texels` in chunks, `push` getting the first texel.
fn dispatch_texels(batch: &mut Batch, kernel: &crate::gpu::Kernel, bindings: &[BufferRange<'_>], texels: u32, push: impl Fn(u32) -> Vec<u8>) -> Result<()> {
    let mut first = 0;
    while first < texels {
        let count = TEXELS_PER_DISPATCH.min(texels - first);
        batch.dispatch(kernel, bindings, &push(first), [count.div_ceil(64), 1, 1])?;
        first += count;
    }
    Ok(())
}

fn milliseconds(spans: &[crate::gpu::GpuSpan], clock: std::time::Instant) -> f64 {
    if spans.is_empty() {
        clock.elapsed().as_secs_f64() * 1e3
    } else {
        spans.iter().map(|s| s.milliseconds).sum()
    }
}

fn assemble(w: u32, h: u32, surface: Vec<[f32; 4]>, normal: Vec<[f32; 4]>, height: &[[f32; 4]], tensor: Vec<[f32; 4]>) -> Material {
    Material {
        width: w,
        height: h,
        base_color: surface.iter().map(|s| [s[0], s[1], s[2]]).collect(),
        normal: normal.iter().map(|n| [n[0], n[1], n[2]]).collect(),
        roughness: tensor.iter().map(|t| RoughnessTensor { a: t[0], b: t[1], c: t[2] }).collect(),
        metallic: surface.iter().map(|s| s[3]).collect(),
        height_map: height.iter().map(|d| d[3]).collect(),
    }
}

/// The morph of `pair` at the user's ratio `alpha` on the GPU, and the GPU
/// milliseconds of its two passes.
pub fn morph_gpu(ctx: &Context, pair: &Pair, alpha: &Alpha) -> Result<(Material, f64)> {
    super::check_alpha(alpha)?;
    let alpha = pair.ratio(alpha);
    check_fits(ctx, &pair.a.material)?;
    check_fits(ctx, &pair.b.material)?;
    let (a, b) = (prepared_planes(ctx, &pair.a)?, prepared_planes(ctx, &pair.b)?);
    let luts: Vec<f32> = pair.a.luts.iter().chain(&pair.b.luts).flat_map(|l| l.gaussianise.iter().chain(&l.inverse).copied()).collect();
    let luts = Buffer::upload(ctx, "morph luts", &luts)?;
    let nodes = Buffer::upload(ctx, "morph grid", &pair.grid.nodes.iter().flat_map(|p| [p.x, p.y]).collect::<Vec<f32>>())?;
    let (alpha_value, alpha_size, alpha_values) = match &alpha {
        Alpha::Uniform(v) => (*v, (0, 0), vec![0.0]),
        Alpha::Map(g) => (0.0, (g.width as u32, g.height as u32), g.values.clone()),
    };
    let alpha_map = Buffer::upload(ctx, "morph alpha map", &alpha_values)?;
    let (am, bm) = (&pair.a.material, &pair.b.material);
    let (w, h) = (am.width, am.height);
    let texels = w * h;
    let mut out = output_planes(ctx, texels as usize, 4)?;
    let blend = ctx.kernel(&MORPH_BLEND)?;
    let normal = ctx.kernel(&MORPH_NORMAL)?;
    let mut batch = Batch::new(ctx, 3)?;
    batch.mark("start");
    {
        let bindings: Vec<BufferRange> = a.iter().chain(&b).chain([&luts, &nodes, &alpha_map]).chain(&out[..3]).map(BufferRange::whole).collect();
        let ycbcr = (pair.space == ColourSpace::YCbCr) as u32;
        dispatch_texels(&mut batch, &blend, &bindings, texels, |first| {
            push_words(&[w, h, am.width, am.height, bm.width, bm.height, pair.grid.n as u32, alpha_size.0, alpha_size.1, ycbcr, first, alpha_value.to_bits()])
        })?;
        batch.mark("blend");
        batch.barrier();
        let bindings = [BufferRange::whole(&out[1]), BufferRange::whole(&out[2]), BufferRange::whole(&out[3])];
        let (ka, kb) = (pair.a.height_factor, pair.b.height_factor);
        dispatch_texels(&mut batch, &normal, &bindings, texels, |first| push_words(&[w, h, first, ka.to_bits(), kb.to_bits()]))?;
        batch.mark("normal");
    }
    let clock = std::time::Instant::now();
    let spans = batch.submit_and_wait()?;
    let ms = milliseconds(&spans, clock);
    let n = texels as usize;
    let normals = out[3].download::<[f32; 4]>(ctx, n)?;
    let tensor = out[2].download::<[f32; 4]>(ctx, n)?;
    let detail = out[1].download::<[f32; 4]>(ctx, n)?;
    let surface = out[0].download::<[f32; 4]>(ctx, n)?;
    Ok((assemble(w, h, surface, normals, &detail, tensor), ms))
}

/// The linear blend of `a` and `b` at `t` on the GPU (on `a`'s texel grid),
/// and the GPU milliseconds of its pass.
pub fn linear_blend_gpu(ctx: &Context, a: &Material, b: &Material, t: f32) -> Result<(Material, f64)> {
    check_fits(ctx, a)?;
    check_fits(ctx, b)?;
    let (pa, pb) = (material_planes(ctx, a)?, material_planes(ctx, b)?);
    let texels = a.width * a.height;
    let mut out = output_planes(ctx, texels as usize, 3)?;
    let kernel = ctx.kernel(&MORPH_LINEAR)?;
    let mut batch = Batch::new(ctx, 2)?;
    batch.mark("start");
    {
        let bindings: Vec<BufferRange> = pa.iter().chain(&pb).chain(&out).map(BufferRange::whole).collect();
        dispatch_texels(&mut batch, &kernel, &bindings, texels, |first| push_words(&[a.width, a.height, a.width, a.height, b.width, b.height, first, t.to_bits()]))?;
        batch.mark("linear");
    }
    let clock = std::time::Instant::now();
    let spans = batch.submit_and_wait()?;
    let ms = milliseconds(&spans, clock);
    let n = texels as usize;
    let tensor = out[2].download::<[f32; 4]>(ctx, n)?;
    let normal = out[1].download::<[f32; 4]>(ctx, n)?;
    let surface = out[0].download::<[f32; 4]>(ctx, n)?;
    Ok((assemble(a.width, a.height, surface, normal.clone(), &normal, tensor), ms))
}
