//! The GPU texel layout (shaders/texel.glsl): three vec4 planes per level,
//! and the banding that keeps each bound range inside device limits.

use crate::error::{Error, Result};
use crate::gpu::{Buffer, BufferRange, Context};
use crate::material::{Material, RoughnessTensor};

/// Bytes per texel in one plane.
pub const TEXEL_BYTES: u64 = 16;

/// Writes texel `i` of `m` into the three planes (surface, normal, tensor).
pub fn pack_into(
    m: &Material,
    surface: &mut [[f32; 4]],
    normal: &mut [[f32; 4]],
    tensor: &mut [[f32; 4]],
) {
    for i in 0..m.texels() {
        [surface[i], normal[i], tensor[i]] = texels(m, i);
    }
}

/// Texel `i` of `m` in all three planes.
pub fn texels(m: &Material, i: usize) -> [[f32; 4]; 3] {
    let (c, n, t) = (m.base_color[i], m.normal[i], m.roughness[i]);
    [
        [c[0], c[1], c[2], m.metallic[i]],
        [n[0], n[1], n[2], m.height_map[i]],
        [t.a, t.b, t.c, 0.0],
    ]
}

/// Texel `i` of `m` in `plane`'s layout.
fn texel(m: &Material, plane: Plane, i: usize) -> [f32; 4] {
    texels(m, i)[plane as usize]
}

/// A rectangle of texels of a level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x: u32,
    pub y: u32,
    pub w: u32,
    pub h: u32,
}

impl Rect {
    pub fn texels(&self) -> usize {
        self.w as usize * self.h as usize
    }

    /// Index in `m` of texel `i` (row-major) of the rectangle.
    fn index(&self, m: &Material, i: usize) -> usize {
        let (x, y) = (i % self.w as usize, i / self.w as usize);
        (self.y as usize + y) * m.width as usize + self.x as usize + x
    }
}

/// Writes `rect` of `m` in `plane`'s layout into `out` (row-major).
pub fn pack_rect(m: &Material, rect: Rect, plane: Plane, out: &mut [[f32; 4]]) {
    for (i, o) in out.iter_mut().enumerate().take(rect.texels()) {
        *o = texel(m, plane, rect.index(m, i));
    }
}

/// Writes `texels` (row-major over `rect`) of `plane` into `m`.
pub fn unpack_rect(m: &mut Material, rect: Rect, plane: Plane, texels: &[[f32; 4]]) {
    for (i, t) in texels.iter().enumerate().take(rect.texels()) {
        let j = rect.index(m, i);
        match plane {
            Plane::Surface => {
                m.base_color[j] = [t[0], t[1], t[2]];
                m.metallic[j] = t[3];
            }
            Plane::Normal => {
                m.normal[j] = [t[0], t[1], t[2]];
                m.height_map[j] = t[3];
            }
            Plane::Tensor => {
                m.roughness[j] = RoughnessTensor {
                    a: t[0],
                    b: t[1],
                    c: t[2],
                }
            }
        }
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
        Plane::Tensor => {
            m.roughness = texels
                .iter()
                .map(|t| RoughnessTensor {
                    a: t[0],
                    b: t[1],
                    c: t[2],
                })
                .collect()
        }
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
pub fn window<'a>(
    ctx: &Context,
    plane: &'a Buffer,
    first: u64,
    count: u64,
) -> (BufferRange<'a>, u32) {
    let align = ctx.device_info().min_storage_buffer_offset_alignment.max(1);
    let offset = first * TEXEL_BYTES;
    let aligned = offset / align * align;
    let range = BufferRange {
        buffer: plane,
        offset: aligned,
        size: offset + count * TEXEL_BYTES - aligned,
    };
    (range, ((offset - aligned) / TEXEL_BYTES) as u32)
}

/// Texels per window of a per-texel kernel, so each window fits one binding.
pub fn texels_per_window(ctx: &Context) -> u64 {
    let align = ctx.device_info().min_storage_buffer_offset_alignment.max(1);
    let limit = ctx.device.max_binding_bytes.saturating_sub(align) / TEXEL_BYTES;
    let groups = ctx.device_info().max_compute_workgroup_count[0] as u64 * 64;
    limit.min(groups).max(1)
}

/// A band of output rows and the source rows `[src_row0, src_end)` it reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Band {
    pub row0: u32,
    pub rows: u32,
    pub src_row0: u32,
    pub src_end: u32,
}

/// Splits `dst_rows` output rows (`dst_width` texels each) into bands whose
/// source rows (`src_rows(r)`, monotone, `src_width` texels each) and output
/// rows each fit one binding, and whose row count fits a dispatch.
pub fn bands(
    ctx: &Context,
    dst_rows: u32,
    dst_width: u32,
    src_width: u32,
    src_rows: impl Fn(u32) -> (u32, u32),
) -> Result<Vec<Band>> {
    let align = ctx.device_info().min_storage_buffer_offset_alignment.max(1);
    let limit = ctx.device.max_binding_bytes.saturating_sub(align);
    let max_rows = ctx.device_info().max_compute_workgroup_count[1];
    let fits = |first: u32, last: u32| {
        let src = (src_rows(last).1 - src_rows(first).0) as u64 * src_width as u64 * TEXEL_BYTES;
        let dst = (last - first + 1) as u64 * dst_width as u64 * TEXEL_BYTES;
        src <= limit && dst <= limit && last - first < max_rows
    };
    let mut out = vec![];
    let mut row0 = 0;
    while row0 < dst_rows {
        if !fits(row0, row0) {
            return Err(Error::DeviceLimit(format!(
                "one output row needs source rows of {src_width} texels beyond the device's binding limit of {limit} bytes"
            )));
        }
        let mut last = row0;
        while last + 1 < dst_rows && fits(row0, last + 1) {
            last += 1;
        }
        out.push(Band {
            row0,
            rows: last - row0 + 1,
            src_row0: src_rows(row0).0,
            src_end: src_rows(last).1,
        });
        row0 = last + 1;
    }
    Ok(out)
}
