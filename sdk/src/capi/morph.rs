//! Morphing through the C ABI: transport grids (computed, loaded, saved)
//! and the morph of two materials into a new one.

use std::ffi::{c_char, c_void};
use std::path::Path;
use std::sync::Arc;

use super::pipeline::{read_map, text_arg};
use super::{
    guard, handle_of, id, insert, write_out, Failure, MatmipContext, MatmipMaterial, MatmipStatus,
    Object,
};
use crate::morph::{
    warp_grid, Alpha, Channel, ColorSpace, ContourOptions, Grid, Pair, TransportOptions,
};

/// A transport grid from one material to another (MatMorpher): made by
/// matmip_warp_grid_compute or matmip_warp_grid_load, destroyed by matmip_warp_grid_destroy.
pub struct MatmipWarpGrid {
    _private: [u8; 0],
}

/// Contour channels of `matmip_warp_grid_compute`, OR-ed together.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MatmipChannel {
    Color = 1,
    Height = 2,
    Metallic = 4,
    Normal = 8,
    Roughness = 16,
}

fn channels(mask: u32) -> Result<Vec<Channel>, Failure> {
    if mask == 0 {
        return Ok(vec![Channel::Height]);
    }
    if mask & !31 != 0 {
        return Err(Failure::new(
            MatmipStatus::InvalidArgument,
            format!("unknown channel bits in {mask:#x}"),
        ));
    }
    Ok(Channel::ALL
        .iter()
        .enumerate()
        .filter(|(i, _)| mask & (1 << i) != 0)
        .map(|(_, c)| *c)
        .collect())
}

/// Computes the transport grid between materials `a` and `b` from the
/// contours of `channels` (`MatmipChannel` bits; 0: height) on an `n x n`
/// grid (0: 128), both directions solved and the less distorted kept. A
/// material without contours in those channels is
/// MATMIP_STATUS_INVALID_ARGUMENT, with a message that suggests others.
///
/// @param a, b The two materials.
/// @param channel_mask MatmipChannel bits (0: height).
/// @param n Grid nodes per side (0: 128).
/// @param out Receives the new grid (not NULL); destroy it with matmip_warp_grid_destroy.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_HANDLE;
///   MATMIP_STATUS_INVALID_ARGUMENT (no contours in those channels, an unusable n).
///
/// # Safety
/// `out` is writable.
#[no_mangle]
pub unsafe extern "C" fn matmip_warp_grid_compute(
    a: *const MatmipMaterial,
    b: *const MatmipMaterial,
    channel_mask: u32,
    n: u32,
    out: *mut *mut MatmipWarpGrid,
) -> MatmipStatus {
    guard("matmip_warp_grid_compute", || {
        let (ma, mb) = (super::material(id(a))?, super::material(id(b))?);
        let contour = ContourOptions {
            channels: channels(channel_mask)?,
            ..Default::default()
        };
        let transport = TransportOptions {
            n: if n == 0 { 128 } else { n as usize },
            ..Default::default()
        };
        let w = warp_grid(&ma, &mb, ("material a", "material b"), &contour, &transport)?;
        write_out(
            out,
            handle_of(insert(Object::Grid(Arc::new(w.grid)))?),
            "out",
        )
    })
}

/// Loads a grid file (matmip's, or the reference viewer's text format).
///
/// @param path The grid file (not NULL, UTF-8).
/// @param out Receives the new grid (not NULL); destroy it with matmip_warp_grid_destroy.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_NOT_FOUND;
///   MATMIP_STATUS_DECODE; MATMIP_STATUS_INVALID_DATA (a malformed grid).
///
/// # Safety
/// `path` is NUL-terminated; `out` is writable.
#[no_mangle]
pub unsafe extern "C" fn matmip_warp_grid_load(
    path: *const c_char,
    out: *mut *mut MatmipWarpGrid,
) -> MatmipStatus {
    guard("matmip_warp_grid_load", || {
        let grid = Grid::load(Path::new(text_arg(path, "path")?))?;
        write_out(out, handle_of(insert(Object::Grid(Arc::new(grid)))?), "out")
    })
}

/// Saves a grid in matmip's format.
///
/// @param grid The grid.
/// @param path Where to write (not NULL, UTF-8); written through a temporary file.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_HANDLE;
///   MATMIP_STATUS_OUTPUT.
///
/// # Safety
/// `path` is NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn matmip_warp_grid_save(
    grid: *const MatmipWarpGrid,
    path: *const c_char,
) -> MatmipStatus {
    guard("matmip_warp_grid_save", || {
        Ok(super::grid(id(grid))?.save(Path::new(text_arg(path, "path")?))?)
    })
}

/// Destroys a grid (null is ignored).
///
/// @param grid A grid, or NULL.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_INVALID_HANDLE if it is not a grid.
#[no_mangle]
pub extern "C" fn matmip_warp_grid_destroy(grid: *mut MatmipWarpGrid) -> MatmipStatus {
    super::destroy(id(grid), "warp_grid")
}

/// Morphs `a` into `b` at ratio `alpha` in [0, 1] (0: a, 1: b) with `grid`
/// on `context`'s GPU, making a new material (all maps, RGB histogram
/// blending) on the texel grid of the material the grid starts from.
///
/// @param context Where the morph runs (Vulkan or the CPU backend).
/// @param a, b The materials the grid was computed for.
/// @param grid Their transport grid.
/// @param alpha The ratio, in [0, 1].
/// @param out Receives the new material (not NULL); destroy it with matmip_material_destroy.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_HANDLE;
///   MATMIP_STATUS_INVALID_ARGUMENT (alpha outside [0, 1] or NaN); MATMIP_STATUS_VULKAN.
///
/// # Safety
/// `out` is writable.
#[no_mangle]
pub unsafe extern "C" fn matmip_morph(
    context: *const MatmipContext,
    a: *const MatmipMaterial,
    b: *const MatmipMaterial,
    grid: *const MatmipWarpGrid,
    alpha: f32,
    out: *mut *mut MatmipMaterial,
) -> MatmipStatus {
    guard("matmip_morph", || {
        let backend = super::context(id(context))?;
        let (ma, mb, g) = (
            super::material(id(a))?,
            super::material(id(b))?,
            super::grid(id(grid))?,
        );
        let pair = Pair::with_grid((*ma).clone(), (*mb).clone(), (*g).clone(), ColorSpace::Rgb);
        let m = backend.morph(&pair, &Alpha::Uniform(alpha))?;
        write_out(
            out,
            handle_of(insert(Object::Material(Arc::new(m)))?),
            "out",
        )
    })
}

/// Copies map `map` of `material` into `dst`, as `matmip_pyramid_read` does for a level.
///
/// @param material The material.
/// @param map, format, dst, row_stride, dst_size As for matmip_pyramid_read.
/// @return As matmip_pyramid_read.
///
/// # Safety
/// `dst` holds `dst_size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn matmip_material_read(
    material: *const MatmipMaterial,
    map: u32,
    format: u32,
    dst: *mut c_void,
    row_stride: usize,
    dst_size: usize,
) -> MatmipStatus {
    guard("matmip_material_read", || {
        let m = super::material(id(material))?;
        // SAFETY: forwarded contract.
        unsafe { read_map(&m, map, format, dst, row_stride, dst_size) }
    })
}
