//! Materials through the C ABI: from caller memory or from a folder.

use std::ffi::{c_char, c_void, CStr};
use std::path::Path;
use std::sync::Arc;

use super::{guard, handle_of, id, insert, write_out, Failure, MatmipStatus, Object};
use crate::material::{defaults, load_folder, srgb_to_linear, unit, LoadOptions, MAX_SIZE};
use crate::{Material, RoughnessTensor};

/// A material (level 0): base color, normal, roughness, metallic and height. Made by
/// matmip_material_create, matmip_material_load_folder or matmip_morph, destroyed by
/// matmip_material_destroy.
pub struct MatmipMaterial {
    _private: [u8; 0],
}

/// Pixel formats of caller images. 8- and 16-bit formats hold color as
/// sRGB and vectors as 0.5 v + 0.5; float formats hold linear values and
/// vectors as they are. Grey maps read (and are written to) the first channel.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MatmipPixelFormat {
    R8Unorm = 0,
    R16Unorm = 1,
    R32Float = 2,
    Rgb8Unorm = 3,
    Rgba8Unorm = 4,
    Rgb16Unorm = 5,
    Rgba16Unorm = 6,
    Rgb32Float = 7,
    Rgba32Float = 8,
}

c_enum_from_u32!(
    MatmipPixelFormat,
    "pixel format",
    [
        R8Unorm,
        R16Unorm,
        R32Float,
        Rgb8Unorm,
        Rgba8Unorm,
        Rgb16Unorm,
        Rgba16Unorm,
        Rgb32Float,
        Rgba32Float
    ]
);

impl MatmipPixelFormat {
    /// Bytes per pixel: the least row stride per texel of width.
    pub fn pixel_bytes(self) -> usize {
        self.channels() * self.channel_bytes()
    }

    pub(crate) fn channels(self) -> usize {
        use MatmipPixelFormat::*;
        match self {
            R8Unorm | R16Unorm | R32Float => 1,
            Rgb8Unorm | Rgb16Unorm | Rgb32Float => 3,
            Rgba8Unorm | Rgba16Unorm | Rgba32Float => 4,
        }
    }

    /// Bytes per channel.
    pub(crate) fn channel_bytes(self) -> usize {
        use MatmipPixelFormat::*;
        match self {
            R8Unorm | Rgb8Unorm | Rgba8Unorm => 1,
            R16Unorm | Rgb16Unorm | Rgba16Unorm => 2,
            R32Float | Rgb32Float | Rgba32Float => 4,
        }
    }

    /// Whether values are stored encoded (unorm) rather than linear (float).
    pub(crate) fn encoded(self) -> bool {
        self.channel_bytes() < 4
    }
}

/// One caller image: `height` rows of `row_stride` bytes from `data`.
/// A null `data` means "not given" (the documented default is used).
#[repr(C)]
#[derive(Clone, Copy)]
pub struct MatmipImage {
    pub data: *const c_void,
    /// Bytes from one row to the next (at least width x pixel size).
    pub row_stride: usize,
    /// A `MatmipPixelFormat`.
    pub format: u32,
}

/// A material in caller memory; all images share `width` x `height`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct MatmipMaterialDesc {
    pub width: u32,
    pub height: u32,
    pub base_color: MatmipImage,
    pub normal: MatmipImage,
    /// Perceptual roughness (alpha = r^2).
    pub roughness: MatmipImage,
    pub metallic: MatmipImage,
    pub height_map: MatmipImage,
    /// 0: OpenGL (+Y up, glTF), 1: DirectX (+Y down).
    pub normal_convention: u32,
}

/// Reads every pixel of `image` as `channels` f32 values (decoding unorm).
fn read_pixels(
    image: &MatmipImage,
    width: u32,
    height: u32,
    what: &str,
) -> Result<Option<(usize, Vec<f32>)>, Failure> {
    if image.data.is_null() {
        return Ok(None);
    }
    let format = MatmipPixelFormat::from_u32(image.format)
        .map_err(|f| Failure::new(f.0, format!("{what}: {}", f.1)))?;
    let (nc, cb) = (format.channels(), format.channel_bytes());
    let row = width as usize * nc * cb;
    let bytes = super::image_span(image.row_stride, height, row)
        .map_err(|f| Failure::new(f.0, format!("{what}: {}", f.1)))?;
    // SAFETY: the caller promises `height` rows of `row_stride` bytes at `data`.
    let data = unsafe { std::slice::from_raw_parts(image.data as *const u8, bytes) };
    let mut out = Vec::with_capacity(width as usize * height as usize * nc);
    for y in 0..height as usize {
        let line = &data[y * image.row_stride..y * image.row_stride + row];
        out.extend(line.chunks_exact(cb).map(|c| match cb {
            1 => c[0] as f32 / 255.0,
            2 => u16::from_ne_bytes([c[0], c[1]]) as f32 / 65535.0,
            _ => f32::from_ne_bytes([c[0], c[1], c[2], c[3]]),
        }));
    }
    if out.iter().any(|v| !v.is_finite()) {
        return Err(Failure::new(
            MatmipStatus::InvalidData,
            format!("{what}: holds NaN or Inf"),
        ));
    }
    Ok(Some((nc, out)))
}

fn material_from(desc: &MatmipMaterialDesc) -> Result<Material, Failure> {
    let (w, h) = (desc.width, desc.height);
    if !(1..=MAX_SIZE).contains(&w) || !(1..=MAX_SIZE).contains(&h) {
        return Err(Failure::new(
            MatmipStatus::InvalidArgument,
            format!("size {w}x{h} is outside 1..={MAX_SIZE} per side"),
        ));
    }
    if desc.normal_convention > 1 {
        return Err(Failure::new(
            MatmipStatus::InvalidArgument,
            format!("unknown normal convention {}", desc.normal_convention),
        ));
    }
    let n = w as usize * h as usize;
    let pixel = |values: &(usize, Vec<f32>), i: usize, c: usize| {
        values.1[i * values.0 + c.min(values.0 - 1)]
    };
    let mut m = Material::constant(
        w,
        h,
        [srgb_to_linear(defaults::BASE_COLOR_SRGB); 3],
        defaults::NORMAL,
        RoughnessTensor::from_perceptual(defaults::ROUGHNESS),
        defaults::METALLIC,
        defaults::HEIGHT,
    );
    if let Some(v) = read_pixels(&desc.base_color, w, h, "base_color")? {
        let encoded = MatmipPixelFormat::from_u32(desc.base_color.format)?.encoded();
        m.base_color = (0..n)
            .map(|i| {
                std::array::from_fn(|c| {
                    if encoded {
                        srgb_to_linear(pixel(&v, i, c))
                    } else {
                        pixel(&v, i, c)
                    }
                })
            })
            .collect();
    }
    if let Some(v) = read_pixels(&desc.normal, w, h, "normal")? {
        if v.0 < 3 {
            return Err(Failure::new(
                MatmipStatus::InvalidArgument,
                "normal: needs an RGB or RGBA format",
            ));
        }
        let encoded = MatmipPixelFormat::from_u32(desc.normal.format)?.encoded();
        let flip = if desc.normal_convention == 1 {
            -1.0
        } else {
            1.0
        };
        m.normal = (0..n)
            .map(|i| {
                let c: [f32; 3] = std::array::from_fn(|k| {
                    if encoded {
                        2.0 * pixel(&v, i, k) - 1.0
                    } else {
                        pixel(&v, i, k)
                    }
                });
                unit([c[0], flip * c[1], c[2]])
            })
            .collect();
    }
    if let Some(v) = read_pixels(&desc.roughness, w, h, "roughness")? {
        m.roughness = (0..n)
            .map(|i| RoughnessTensor::from_perceptual(pixel(&v, i, 0)))
            .collect();
    }
    if let Some(v) = read_pixels(&desc.metallic, w, h, "metallic")? {
        m.metallic = (0..n).map(|i| pixel(&v, i, 0).clamp(0.0, 1.0)).collect();
    }
    if let Some(v) = read_pixels(&desc.height_map, w, h, "height_map")? {
        m.height_map = (0..n).map(|i| pixel(&v, i, 0)).collect();
    }
    Ok(m)
}

/// A material from caller memory (copied; the caller keeps its buffers).
///
/// @param desc The material's images (not NULL); base color and normal may be NULL images (defaults are used).
/// @param out Receives the new material (not NULL); destroy it with matmip_material_destroy.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_ARGUMENT
///   (a size outside 1..=16384, an unknown pixel format, a row stride too small or whose
///   rows overflow the address space, an unknown normal convention);
///   MATMIP_STATUS_INVALID_DATA (NaN or Inf, a normal map that is not one).
///
/// # Safety
/// `desc` points to a valid descriptor whose non-null images hold `height`
/// rows of `row_stride` bytes; `out` points to writable storage.
#[no_mangle]
pub unsafe extern "C" fn matmip_material_create(
    desc: *const MatmipMaterialDesc,
    out: *mut *mut MatmipMaterial,
) -> MatmipStatus {
    guard("matmip_material_create", || {
        if desc.is_null() {
            return Err(Failure::new(MatmipStatus::NullPointer, "desc is null"));
        }
        // SAFETY: non-null, valid per the contract.
        let m = material_from(unsafe { &*desc })?;
        write_out(
            out,
            handle_of(insert(Object::Material(Arc::new(m)))?),
            "out",
        )
    })
}

/// A material from a folder of maps (the names `matmip mips` reads).
///
/// @param path The folder (not NULL, UTF-8).
/// @param out Receives the new material (not NULL); destroy it with matmip_material_destroy.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_ARGUMENT
///   (path not UTF-8, a map size outside 1..=16384); MATMIP_STATUS_NOT_FOUND (no folder,
///   or no map in it); MATMIP_STATUS_DECODE; MATMIP_STATUS_INVALID_DATA (NaN or Inf,
///   maps of different sizes).
///
/// # Safety
/// `path` is a NUL-terminated UTF-8 string; `out` points to writable storage.
#[no_mangle]
pub unsafe extern "C" fn matmip_material_load_folder(
    path: *const c_char,
    out: *mut *mut MatmipMaterial,
) -> MatmipStatus {
    guard("matmip_material_load_folder", || {
        if path.is_null() {
            return Err(Failure::new(MatmipStatus::NullPointer, "path is null"));
        }
        // SAFETY: non-null NUL-terminated string per the contract.
        let text = unsafe { CStr::from_ptr(path) }
            .to_str()
            .map_err(|_| Failure::new(MatmipStatus::InvalidArgument, "path is not UTF-8"))?;
        let (m, _) = load_folder(Path::new(text), &LoadOptions::default())?;
        write_out(
            out,
            handle_of(insert(Object::Material(Arc::new(m)))?),
            "out",
        )
    })
}

/// The size of a material.
///
/// @param material The material.
/// @param width, height Receive its size (not NULL).
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_HANDLE.
///
/// # Safety
/// `width` and `height` point to writable storage.
#[no_mangle]
pub unsafe extern "C" fn matmip_material_size(
    material: *const MatmipMaterial,
    width: *mut u32,
    height: *mut u32,
) -> MatmipStatus {
    guard("matmip_material_size", || {
        let m = super::material(id(material))?;
        write_out(width, m.width, "width")?;
        write_out(height, m.height, "height")
    })
}

/// Destroys a material (null is ignored).
///
/// @param material A material, or NULL.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_INVALID_HANDLE if it is not a material.
#[no_mangle]
pub extern "C" fn matmip_material_destroy(material: *mut MatmipMaterial) -> MatmipStatus {
    super::destroy(id(material), "material")
}
