//! The GPU texel layout (shaders/texel.glsl): three vec4 planes per level,
//! and the banding that keeps each bound range inside device limits.

use crate::gpu::{Buffer, BufferRange, Context};
use crate::material::{Material, RoughnessTensor};
use crate::error::{Error, Result};

/// Bytes per texel in one plane.
pub const TEXEL_BYTES: u64 = 16;

/// Writes texel `i` of `m` into the three planes (surface, normal, tensor).
pub fn pack_into(m: &Material, surface: &mut [[f32; 4]], normal: &mut [[f32; 4]], tensor: &mut [[f32; 4]]) {
    for i in 0..m.texels() {
        let (c, n, t) = (m.base_color[i], m.normal[i], m.roughness[i]);
        surface[i] = [c[0], c[1], c[2], m.metallic[i]];
        normal[i] = [n[0], n[1], n[2], m.height_map[i]];
        tensor[i] = [t.a, t.b, t.c, 0.0];
    }
}

/// Unpacks one plane into the matching fields of `m`.
pub fn unpack_plane(m: &mut Material, plane: Plane, texels: &[[f32; 4]]) {
    match plane {
        Plane::Surface => {
            m.base_color = texels.iter().map(|s| [s[0], s[1], s[2]]).collect();
            m.metallic = texels.iter().map(|s| s[3]).collect();
        }
        Plane::Normal => {
            m.normal = texels.iter().map(|n| [n[0], n[1], n[2]]).collect();
            m.height_map = texels.iter().map(|n| n[3]).collect();
        }
        Plane::Tensor => m.roughness = texels.iter().map(|t| RoughnessTensor { a: t[0], b: t[1], c: t[2] }).collect(),
    }
}

/// The three planes of a level, in binding order.
#[derive(Clone, Copy)]
pub enum Plane {
    Surface,
    Normal,
    Tensor,
}

pub const PLANES: [Plane; 3] = [Plane::Surface, Plane::Normal, Plane::Tensor];

/// A bound window onto `count` texels starting at texel `first` of a plane:
/// the descriptor range starts at an offset aligned for the device, and
/// `base` is the texel index of `first` inside that range.
pub fn window<'a>(ctx: &Context, plane: &'a Buffer, first: u64, count: u64) -> (BufferRange<'a>, u32) {
    let align = ctx.device_info().min_storage_buffer_offset_alignment.max(1);
    let offset = first * TEXEL_BYTES;
    let aligned = offset / align * align;
    let range = BufferRange { buffer: plane, offset: aligned, size: offset + count * TEXEL_BYTES - aligned };
    (range, ((offset - aligned) / TEXEL_BYTES) as u32)
}

/// Texels per window of a per-texel kernel, so each window fits one binding.
pub fn texels_per_window(ctx: &Context) -> u64 {
    let align = ctx.device_info().min_storage_buffer_offset_alignment.max(1);
    let limit = ctx.device.max_binding_bytes.saturating_sub(align) / TEXEL_BYTES;
    let groups = ctx.device_info().max_compute_workgroup_count[0] as u64 * 64;
    limit.min(groups).max(1)
}

/// Output rows per band so that the source rows of a band (two per output
/// row, three for the last) fit one binding.
pub fn rows_per_band(ctx: &Context, src_width: u32, dst_height: u32) -> Result<u32> {
    let limit = ctx.device.max_binding_bytes;
    let align = ctx.device_info().min_storage_buffer_offset_alignment.max(1);
    let row = src_width as u64 * TEXEL_BYTES;
    let usable = limit.saturating_sub(align + row);
    let rows = usable / (2 * row);
    if rows == 0 {
        return Err(Error::GpuMemory(format!(
            "a row of {src_width} texels needs {} bytes per binding, more than the device's limit {limit}",
            3 * row + align
        )));
    }
    Ok(rows.min(dst_height as u64).min(65535) as u32)
}
