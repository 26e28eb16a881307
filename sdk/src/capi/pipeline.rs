//! Contexts, models and pyramids through the C ABI.

use std::ffi::{c_char, c_void, CStr};
use std::path::Path;
use std::sync::Arc;

use super::material::{MatmipMaterial, MatmipPixelFormat};
use super::{guard, handle_of, id, insert, write_out, Failure, MatmipStatus, Object};
use crate::brdf::BrdfModel;
use crate::material::ktx2::UastcLevel;
use crate::material::{
    ktx2_file, map_values, quantise, write_atomically, LevelMap, NormalConvention,
};
use crate::mip::{Filter, Method};
use crate::mipnet::Model;
use crate::{Backend, BackendKind, ContextOptions, Material, Validation};

/// Where matmip builds chains: a Vulkan device or the CPU backend. Made by
/// matmip_context_create or matmip_context_create_from_vulkan, destroyed by
/// matmip_context_destroy; pyramids and materials made on it outlive it.
pub struct MatmipContext {
    _private: [u8; 0],
}

/// A trained MIPNet model: made by matmip_model_load_file or matmip_model_from_memory,
/// destroyed by matmip_model_destroy.
pub struct MatmipModel {
    _private: [u8; 0],
}

/// A mip chain, level 0 (the input) to 1x1: made by matmip_pyramid_generate, destroyed by
/// matmip_pyramid_destroy.
pub struct MatmipPyramid {
    _private: [u8; 0],
}

/// Options of `matmip_context_create`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct MatmipContextOptions {
    /// 0: validation layer in debug builds when installed, 1: required, 2: off.
    pub validation: u32,
    /// Device index or name substring (as MATMIP_DEVICE); null: the best device.
    pub device: *const c_char,
    /// 0: auto (Vulkan on a physical GPU, else the CPU backend), 1: Vulkan
    /// (lavapipe included), 2: the CPU backend (no Vulkan).
    pub backend: u32,
}

/// Mip methods of `matmip_pyramid_generate`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MatmipFilter {
    Mipnet = 0,
    Box = 1,
    Toksvig = 2,
    ToksvigGodot = 3,
    ToksvigEa = 4,
    Lean = 5,
    SggxLinear = 6,
    SggxWeighted = 7,
    AlbedoWeighted = 8,
}

/// BRDFs (they pick the built-in MIPNet model).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MatmipBrdf {
    Ggx = 0,
    Beckmann = 1,
    AshikhminShirley = 2,
}

/// Maps of a pyramid level (see the README's table of `matmip mips` outputs).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MatmipMap {
    BaseColor = 0,
    Normal = 1,
    Roughness = 2,
    Metallic = 3,
    Height = 4,
    Tensor = 5,
    Anisotropy = 6,
    AnisotropyRoughness = 7,
}

c_enum_from_u32!(
    MatmipFilter,
    "filter",
    [
        Mipnet,
        Box,
        Toksvig,
        ToksvigGodot,
        ToksvigEa,
        Lean,
        SggxLinear,
        SggxWeighted,
        AlbedoWeighted
    ]
);
c_enum_from_u32!(MatmipBrdf, "BRDF", [Ggx, Beckmann, AshikhminShirley]);
c_enum_from_u32!(
    MatmipMap,
    "map",
    [
        BaseColor,
        Normal,
        Roughness,
        Metallic,
        Height,
        Tensor,
        Anisotropy,
        AnisotropyRoughness
    ]
);

impl MatmipFilter {
    /// The analytic filter; `None` for MIPNet.
    fn analytic(self) -> Option<Filter> {
        use crate::mip::ToksvigVariant;
        match self {
            MatmipFilter::Mipnet => None,
            MatmipFilter::Box => Some(Filter::Box),
            MatmipFilter::Toksvig => Some(Filter::Toksvig(ToksvigVariant::Filament)),
            MatmipFilter::ToksvigGodot => Some(Filter::Toksvig(ToksvigVariant::Godot)),
            MatmipFilter::ToksvigEa => Some(Filter::Toksvig(ToksvigVariant::Ea)),
            MatmipFilter::Lean => Some(Filter::Lean),
            MatmipFilter::SggxLinear => Some(Filter::SggxLinear),
            MatmipFilter::SggxWeighted => Some(Filter::SggxWeighted),
            MatmipFilter::AlbedoWeighted => Some(Filter::AlbedoWeighted),
        }
    }
}

impl From<MatmipBrdf> for BrdfModel {
    fn from(b: MatmipBrdf) -> BrdfModel {
        match b {
            MatmipBrdf::Ggx => BrdfModel::Ggx,
            MatmipBrdf::Beckmann => BrdfModel::Beckmann,
            MatmipBrdf::AshikhminShirley => BrdfModel::AshikhminShirley,
        }
    }
}

impl From<MatmipMap> for LevelMap {
    fn from(m: MatmipMap) -> LevelMap {
        match m {
            MatmipMap::BaseColor => LevelMap::BaseColor,
            MatmipMap::Normal => LevelMap::Normal,
            MatmipMap::Roughness => LevelMap::Roughness,
            MatmipMap::Metallic => LevelMap::Metallic,
            MatmipMap::Height => LevelMap::Height,
            MatmipMap::Tensor => LevelMap::Tensor,
            MatmipMap::Anisotropy => LevelMap::Anisotropy,
            MatmipMap::AnisotropyRoughness => LevelMap::AnisotropyRoughness,
        }
    }
}

/// Progress of a long call: `done` of `total` steps, with the caller's `user` pointer.
pub type MatmipProgress = Option<extern "C" fn(done: u32, total: u32, user: *mut c_void)>;

pub(crate) fn text_arg<'a>(p: *const c_char, what: &str) -> Result<&'a str, Failure> {
    if p.is_null() {
        return Err(Failure::new(
            MatmipStatus::NullPointer,
            format!("{what} is null"),
        ));
    }
    // SAFETY: non-null NUL-terminated string per each function's contract.
    unsafe { CStr::from_ptr(p) }.to_str().map_err(|_| {
        Failure::new(
            MatmipStatus::InvalidArgument,
            format!("{what} is not UTF-8"),
        )
    })
}

/// Creates a context: matmip's own Vulkan instance and device, or the CPU
/// backend (`options.backend`; null options: auto).
///
/// @param options NULL for the defaults, or the options.
/// @param out Receives the new context (not NULL); destroy it with matmip_context_destroy.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_ARGUMENT
///   (an unknown validation or backend value, a device name that is not UTF-8);
///   MATMIP_STATUS_NO_DEVICE (no Vulkan device, or none matching `device`, or the
///   validation layer required and missing); MATMIP_STATUS_VULKAN.
///
/// # Safety
/// `options` is null or valid (its `device` null or NUL-terminated); `out` is writable.
#[no_mangle]
pub unsafe extern "C" fn matmip_context_create(
    options: *const MatmipContextOptions,
    out: *mut *mut MatmipContext,
) -> MatmipStatus {
    guard("matmip_context_create", || {
        let mut o = ContextOptions::default();
        let mut kind = BackendKind::Auto;
        if !options.is_null() {
            // SAFETY: non-null, valid per the contract.
            let given = unsafe { *options };
            o.validation = match given.validation {
                0 => Validation::Auto,
                1 => Validation::Required,
                2 => Validation::Off,
                v => {
                    return Err(Failure::new(
                        MatmipStatus::InvalidArgument,
                        format!("unknown validation mode {v}"),
                    ))
                }
            };
            if !given.device.is_null() {
                o.device = Some(text_arg(given.device, "options.device")?.to_string());
            }
            kind = *BackendKind::ALL
                .get(given.backend as usize)
                .ok_or_else(|| {
                    Failure::new(
                        MatmipStatus::InvalidArgument,
                        format!("unknown backend {}", given.backend),
                    )
                })?;
        }
        let backend = Backend::open(kind, &o)?;
        write_out(
            out,
            handle_of(insert(Object::Context(Arc::new(backend)))?),
            "out",
        )
    })
}

/// Destroys a context (null is ignored). Pyramids made on it stay valid.
///
/// @param context A context, or NULL.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_INVALID_HANDLE if it is not a context.
#[no_mangle]
pub extern "C" fn matmip_context_destroy(context: *mut MatmipContext) -> MatmipStatus {
    super::destroy(id(context), "context")
}

/// Loads a model: `weights_path` (.safetensors) and the .json beside it.
///
/// @param weights_path The .safetensors file (not NULL, UTF-8); its .json must lie beside it.
/// @param out Receives the new model (not NULL); destroy it with matmip_model_destroy.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_ARGUMENT
///   (path not UTF-8); MATMIP_STATUS_NOT_FOUND; MATMIP_STATUS_DECODE;
///   MATMIP_STATUS_MODEL (the message names the file and the field).
///
/// # Safety
/// `weights_path` is NUL-terminated; `out` is writable.
#[no_mangle]
pub unsafe extern "C" fn matmip_model_load_file(
    weights_path: *const c_char,
    out: *mut *mut MatmipModel,
) -> MatmipStatus {
    guard("matmip_model_load_file", || {
        let model = Model::load(Path::new(text_arg(weights_path, "weights_path")?))?;
        write_out(
            out,
            handle_of(insert(Object::Model(Arc::new(model)))?),
            "out",
        )
    })
}

/// A model from memory: the safetensors bytes and the metadata JSON text.
///
/// @param weights, weights_len The safetensors bytes (not NULL).
/// @param metadata_json The metadata (not NULL, UTF-8).
/// @param out Receives the new model (not NULL); destroy it with matmip_model_destroy.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_ARGUMENT
///   (metadata not UTF-8); MATMIP_STATUS_MODEL.
///
/// # Safety
/// `weights` holds `weights_len` bytes; `metadata_json` is NUL-terminated; `out` is writable.
#[no_mangle]
pub unsafe extern "C" fn matmip_model_from_memory(
    weights: *const u8,
    weights_len: usize,
    metadata_json: *const c_char,
    out: *mut *mut MatmipModel,
) -> MatmipStatus {
    guard("matmip_model_from_memory", || {
        if weights.is_null() {
            return Err(Failure::new(MatmipStatus::NullPointer, "weights is null"));
        }
        // SAFETY: `weights_len` readable bytes per the contract.
        let bytes = unsafe { std::slice::from_raw_parts(weights, weights_len) };
        let model = Model::from_bytes(
            bytes,
            text_arg(metadata_json, "metadata_json")?,
            "model from memory",
        )?;
        write_out(
            out,
            handle_of(insert(Object::Model(Arc::new(model)))?),
            "out",
        )
    })
}

/// Destroys a model (null is ignored).
///
/// @param model A model, or NULL.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_INVALID_HANDLE if it is not a model.
#[no_mangle]
pub extern "C" fn matmip_model_destroy(model: *mut MatmipModel) -> MatmipStatus {
    super::destroy(id(model), "model")
}

/// The method of `filter` (a `MatmipFilter`) for `brdf`; `model` (0: the
/// built-in one) is MIPNet's.
fn method(filter: u32, brdf: BrdfModel, model: u64) -> Result<Method, Failure> {
    if let Some(f) = MatmipFilter::from_u32(filter)?.analytic() {
        return Ok(Method::Filter(f));
    }
    let model = if model == 0 {
        Arc::new(Model::builtin(brdf)?)
    } else {
        super::model(model)?
    };
    Ok(Method::mipnet(model, brdf)?)
}

/// Builds the mip chain of `material` on `context` (its Vulkan device or the
/// CPU backend) down to 1x1.
/// `filter` and `brdf` are `MatmipFilter` and `MatmipBrdf` values; `model`
/// (null: the built-in model for `brdf`) is used by MATMIP_FILTER_MIPNET;
/// `progress` (may be null) is called on this thread.
///
/// @param context Where the chain is built.
/// @param material Level 0.
/// @param filter A MatmipFilter value.
/// @param brdf A MatmipBrdf value.
/// @param model NULL for the built-in model of `brdf`, or a model (MATMIP_FILTER_MIPNET only).
/// @param progress NULL, or called with the tiles or levels done.
/// @param user Passed to `progress` untouched.
/// @param out Receives the new pyramid (not NULL); destroy it with matmip_pyramid_destroy.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_HANDLE;
///   MATMIP_STATUS_INVALID_ARGUMENT (an unknown filter or BRDF); MATMIP_STATUS_MODEL (a
///   model for another BRDF); MATMIP_STATUS_VULKAN.
///
/// # Safety
/// `out` is writable; `user` is passed through untouched.
#[no_mangle]
pub unsafe extern "C" fn matmip_pyramid_generate(
    context: *const MatmipContext,
    material: *const MatmipMaterial,
    filter: u32,
    brdf: u32,
    model: *const MatmipModel,
    progress: MatmipProgress,
    user: *mut c_void,
    out: *mut *mut MatmipPyramid,
) -> MatmipStatus {
    guard("matmip_pyramid_generate", || {
        let backend = super::context(id(context))?;
        let m = super::material(id(material))?;
        let brdf = BrdfModel::from(MatmipBrdf::from_u32(brdf)?);
        let method = method(filter, brdf, id(model))?;
        // The handle is shared: the chain takes its own copy of level 0.
        let pyramid = backend.pyramid(&method, (*m).clone(), &mut |done, total| {
            if let Some(cb) = progress {
                cb(done as u32, total as u32, user);
            }
        })?;
        write_out(
            out,
            handle_of(insert(Object::Pyramid(Arc::new(pyramid.levels)))?),
            "out",
        )
    })
}

fn levels(pyramid: *const MatmipPyramid) -> Result<Arc<Vec<Material>>, Failure> {
    super::pyramid(id(pyramid))
}

/// The number of levels (level 0 included).
///
/// @param pyramid The pyramid.
/// @param count Receives the number of levels (not NULL).
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_HANDLE.
///
/// # Safety
/// `count` is writable.
#[no_mangle]
pub unsafe extern "C" fn matmip_pyramid_level_count(
    pyramid: *const MatmipPyramid,
    count: *mut u32,
) -> MatmipStatus {
    guard("matmip_pyramid_level_count", || {
        write_out(count, levels(pyramid)?.len() as u32, "count")
    })
}

/// The size of level `level`.
///
/// @param pyramid The pyramid.
/// @param level A level below matmip_pyramid_level_count.
/// @param width, height Receive its size (not NULL).
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_HANDLE;
///   MATMIP_STATUS_INVALID_ARGUMENT (no such level).
///
/// # Safety
/// `width` and `height` are writable.
#[no_mangle]
pub unsafe extern "C" fn matmip_pyramid_level_size(
    pyramid: *const MatmipPyramid,
    level: u32,
    width: *mut u32,
    height: *mut u32,
) -> MatmipStatus {
    guard("matmip_pyramid_level_size", || {
        let p = levels(pyramid)?;
        let l = p.get(level as usize).ok_or_else(|| {
            Failure::new(
                MatmipStatus::InvalidArgument,
                format!("level {level} of {}", p.len()),
            )
        })?;
        write_out(width, l.width, "width")?;
        write_out(height, l.height, "height")
    })
}

/// Copies map `map` (a `MatmipMap`) of level `level` into `dst` as `format`
/// (a `MatmipPixelFormat`; normals in the GL convention): `height` rows of
/// `row_stride` bytes, `dst_size` bytes available. Grey maps fill every
/// color channel; a 4th channel is 1.
///
/// @param pyramid The pyramid.
/// @param level A level below matmip_pyramid_level_count.
/// @param map A MatmipMap value.
/// @param format A MatmipPixelFormat with at least the map's channels.
/// @param dst The caller's buffer (not NULL).
/// @param row_stride Bytes from one row to the next, at least width x pixel size.
/// @param dst_size Bytes available at `dst`: at least row_stride x (height - 1) + width x pixel size.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_HANDLE;
///   MATMIP_STATUS_INVALID_ARGUMENT (no such level, an unknown map or format, too few
///   channels, a row stride too small); MATMIP_STATUS_BUFFER_TOO_SMALL.
///
/// # Safety
/// `dst` holds `dst_size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn matmip_pyramid_read(
    pyramid: *const MatmipPyramid,
    level: u32,
    map: u32,
    format: u32,
    dst: *mut c_void,
    row_stride: usize,
    dst_size: usize,
) -> MatmipStatus {
    guard("matmip_pyramid_read", || {
        let p = levels(pyramid)?;
        let l = p.get(level as usize).ok_or_else(|| {
            Failure::new(
                MatmipStatus::InvalidArgument,
                format!("level {level} of {}", p.len()),
            )
        })?;
        // SAFETY: forwarded contract.
        unsafe { read_map(l, map, format, dst, row_stride, dst_size) }
    })
}

/// How `matmip_pyramid_write_ktx2` stores texels.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MatmipKtx2Encoding {
    /// Plain texels in the map's VkFormat (those of `matmip mips --format ktx2`).
    Raw = 0,
    /// UASTC blocks by Basis Universal, for glTF's KHR_texture_basisu
    /// (VK_FORMAT_UNDEFINED; viewers transcode them).
    Uastc = 1,
}

c_enum_from_u32!(MatmipKtx2Encoding, "KTX2 encoding", [Raw, Uastc]);

/// Writes the whole chain of map `map` of `pyramid` as one KTX2 file at
/// `path`, level 0 first in the index and smallest first in the file,
/// normals in the GL convention. The file is replaced atomically: a failed
/// call leaves a previous file as it was.
///
/// @param pyramid The pyramid.
/// @param map A MatmipMap value.
/// @param path The file to write (UTF-8, NUL-terminated).
/// @param encoding A MatmipKtx2Encoding value.
/// @param zstd Nonzero: Zstandard-supercompress each level.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_HANDLE;
///   MATMIP_STATUS_INVALID_ARGUMENT (an unknown map or encoding, a path that is not UTF-8,
///   UASTC in a build without the basisu feature); MATMIP_STATUS_OUTPUT (the file cannot be written).
///
/// # Safety
/// `path` is null or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn matmip_pyramid_write_ktx2(
    pyramid: *const MatmipPyramid,
    map: u32,
    path: *const c_char,
    encoding: u32,
    zstd: u32,
) -> MatmipStatus {
    guard("matmip_pyramid_write_ktx2", || {
        let levels = levels(pyramid)?;
        let map = LevelMap::from(MatmipMap::from_u32(map)?);
        let path = text_arg(path, "path")?;
        let uastc = (MatmipKtx2Encoding::from_u32(encoding)? == MatmipKtx2Encoding::Uastc)
            .then_some(UastcLevel::Default);
        let bytes = ktx2_file(&levels, map, NormalConvention::Gl, zstd != 0, uastc)?;
        write_atomically(Path::new(path), &bytes)?;
        Ok(())
    })
}

/// Writes map `map` of `l` into `dst` as `format` (see `matmip_pyramid_read`).
///
/// # Safety
/// `dst` holds `dst_size` writable bytes.
pub(crate) unsafe fn read_map(
    l: &Material,
    map: u32,
    format: u32,
    dst: *mut c_void,
    row_stride: usize,
    dst_size: usize,
) -> Result<(), Failure> {
    {
        let name = LevelMap::from(MatmipMap::from_u32(map)?);
        let format = MatmipPixelFormat::from_u32(format)?;
        let (nc, cb) = (format.channels(), format.channel_bytes());
        let (values_nc, values) = map_values(l, name, format.encoded(), NormalConvention::Gl);
        if values_nc > nc {
            return Err(Failure::new(
                MatmipStatus::InvalidArgument,
                format!("map {name} has {values_nc} channels, the format {nc}"),
            ));
        }
        let row = l.width as usize * nc * cb;
        let needed = super::image_span(row_stride, l.height, row)?;
        if dst_size < needed {
            return Err(Failure::new(
                MatmipStatus::BufferTooSmall,
                format!(
                    "the {}x{} map needs {needed} bytes, dst has {dst_size}",
                    l.width, l.height
                ),
            ));
        }
        if dst.is_null() {
            return Err(Failure::new(MatmipStatus::NullPointer, "dst is null"));
        }
        // SAFETY: `dst_size` writable bytes per the contract, and needed <= dst_size.
        let out = unsafe { std::slice::from_raw_parts_mut(dst as *mut u8, needed) };
        for y in 0..l.height as usize {
            for x in 0..l.width as usize {
                let i = y * l.width as usize + x;
                for c in 0..nc {
                    let v = if c < values_nc {
                        values[i * values_nc + c]
                    } else if c < 3 {
                        values[i * values_nc]
                    } else {
                        1.0
                    };
                    let at = y * row_stride + (x * nc + c) * cb;
                    match cb {
                        1 => out[at] = quantise(v, 8) as u8,
                        2 => out[at..at + 2].copy_from_slice(&quantise(v, 16).to_ne_bytes()),
                        _ => out[at..at + 4].copy_from_slice(&v.to_ne_bytes()),
                    }
                }
            }
        }
        Ok(())
    }
}

/// Destroys a pyramid (null is ignored).
///
/// @param pyramid A pyramid, or NULL.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_INVALID_HANDLE if it is not a pyramid.
#[no_mangle]
pub extern "C" fn matmip_pyramid_destroy(pyramid: *mut MatmipPyramid) -> MatmipStatus {
    super::destroy(id(pyramid), "pyramid")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn c_numbers_name_the_same_things_as_the_library() {
        let names = [
            "mipnet",
            "box",
            "toksvig",
            "toksvig-godot",
            "toksvig-ea",
            "lean",
            "sggx-linear",
            "sggx-weighted",
            "albedo-weighted",
        ];
        for (v, name) in names.iter().enumerate() {
            let f = MatmipFilter::from_u32(v as u32).ok().unwrap();
            assert_eq!(f.analytic().map_or("mipnet", |f| f.name()), *name);
        }
        assert!(MatmipFilter::from_u32(9).is_err());
        for (v, b) in BrdfModel::ALL.iter().enumerate() {
            assert_eq!(
                BrdfModel::from(MatmipBrdf::from_u32(v as u32).ok().unwrap()),
                *b
            );
        }
        // The C numbering is the order in which levels list their maps.
        for (v, map) in LevelMap::ALL.iter().enumerate() {
            let m = MatmipMap::from_u32(v as u32).ok().unwrap();
            assert_eq!(LevelMap::from(m), *map);
        }
        assert!(MatmipMap::from_u32(8).is_err());
    }
}
