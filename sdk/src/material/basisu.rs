//! KTX2 files of UASTC data (`KHR_texture_basisu`): each map's levels —
//! matmip's own, never mips the encoder would make — are encoded by Basis
//! Universal's UASTC encoder, the field's own (the `basis-universal`
//! crate). Viewers (three.js's KTX2Loader, Khronos' libktx) transcode
//! UASTC to whatever compressed format the GPU has.
//!
//! The encoder writes a `.basis` file; its UASTC slices are plain 4x4
//! blocks of 16 bytes, which become the KTX2 levels under a UASTC data
//! format descriptor (VK_FORMAT_UNDEFINED, colour model 166), optionally
//! Zstandard-supercompressed as the extension allows.

use basis_universal::{BasisTextureFormat, ColorSpace, Compressor, CompressorParams};

use super::ktx2::{container, Header, UastcLevel};
use super::raster::quantise;
use super::{map_values, LevelMap, Material, NormalConvention};
use crate::error::{Error, Result};

/// KHR_DF_MODEL_UASTC.
const MODEL_UASTC: u32 = 166;
/// KHR_DF_CHANNEL_UASTC_RGB, _RGBA and _RRR: three channels, four, or one.
const CHANNEL_RGB: u32 = 0;
const CHANNEL_RGBA: u32 = 3;
const CHANNEL_RRR: u32 = 4;
/// Bytes of a 4x4 UASTC block.
const BLOCK_BYTES: usize = 16;

/// The UASTC KTX2 file of `map` over all `levels` (level 0 first), normals
/// in `convention`, each level Zstandard-compressed when `zstd`.
pub fn encode_uastc_ktx2(
    levels: &[Material],
    map: LevelMap,
    convention: NormalConvention,
    zstd: bool,
    level: UastcLevel,
) -> Result<Vec<u8>> {
    let images: Vec<Rgba8> = levels
        .iter()
        .map(|level| Rgba8::of_map(level, map, convention))
        .collect();
    let channels = if map.channels() == 1 { 1 } else { 3 };
    uastc_ktx2(&images, map == LevelMap::BaseColor, channels, zstd, level)
}

/// One level as 8-bit RGBA texels, alpha 255.
pub struct Rgba8 {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<u8>,
}

impl Rgba8 {
    /// `map` of `level` as files store it (grey maps in R, G and B).
    pub fn of_map(level: &Material, map: LevelMap, convention: NormalConvention) -> Self {
        let (nc, values) = map_values(level, map, true, convention);
        Rgba8::from_values(level, nc, &values)
    }

    /// `values` of `level`'s texels, `nc` a texel in [0, 1] (one value
    /// fills R, G and B).
    pub fn from_values(level: &Material, nc: usize, values: &[f32]) -> Self {
        let texels = values
            .chunks_exact(nc)
            .flat_map(|v| {
                let c = |i: usize| quantise(v[i.min(nc - 1)], 8) as u8;
                [c(0), c(1), c(2), 255]
            })
            .collect();
        Rgba8 {
            width: level.width,
            height: level.height,
            texels,
        }
    }
}

/// The UASTC KTX2 file of `images` (level 0 first), sRGB or linear, whose
/// texels hold 4 channels, 3 (alpha 255) or 1 (the same value in R, G and
/// B), encoded at `level`.
pub fn uastc_ktx2(
    images: &[Rgba8],
    srgb: bool,
    channels: usize,
    zstd: bool,
    level: UastcLevel,
) -> Result<Vec<u8>> {
    let fail = |what: String| Error::Internal(format!("Basis Universal UASTC encoding: {what}"));
    let blocks = basis_slices(&encode_basis(images, srgb, level)?).map_err(fail)?;
    if blocks.len() != images.len() {
        return Err(fail(format!(
            "{} levels in, {} slices out",
            images.len(),
            blocks.len()
        )));
    }
    let header = Header {
        vk_format: 0,
        type_size: 1,
        size: images.first().map_or((0, 0), |l| (l.width, l.height)),
        descriptor: descriptor(srgb, channels),
    };
    Ok(container(&header, blocks, zstd))
}

/// The `.basis` file of one UASTC image whose mips are `images`.
fn encode_basis(images: &[Rgba8], srgb: bool, level: UastcLevel) -> Result<Vec<u8>> {
    let mut params = CompressorParams::new();
    params.set_basis_format(BasisTextureFormat::UASTC4x4);
    set_level(&mut params, level);
    params.set_color_space(if srgb {
        ColorSpace::Srgb
    } else {
        ColorSpace::Linear
    });
    params.set_generate_mipmaps(false);
    params.set_print_status_to_stdout(false);
    for (k, level) in images.iter().enumerate() {
        let mut image = match k {
            0 => params.source_image_mut(0),
            _ => params.source_mipmap_image_mut(0, k as u32 - 1),
        };
        image.init(&level.texels, level.width, level.height, 4);
    }
    // Files are encoded in parallel by the caller: one thread each.
    let mut compressor = Compressor::new(1);
    let fail = |what: String| Error::Internal(format!("Basis Universal UASTC encoding: {what}"));
    // SAFETY: the parameters hold the source images set above and outlive
    // `init`, which copies them into the compressor.
    unsafe {
        if !compressor.init(&params) {
            return Err(fail("the encoder refused its parameters".into()));
        }
        compressor.process().map_err(|e| fail(format!("{e:?}")))?;
    }
    Ok(compressor.basis_file().to_vec())
}

/// Sets the UASTC level of `params`. The crate's `set_uastc_quality_level`
/// ORs the level into flags that already hold the default level, so it can
/// never select a faster one; this clears the level bits first.
fn set_level(params: &mut CompressorParams, level: UastcLevel) {
    use basis_universal::sys;
    // SAFETY: `params.0` is the live parameter object the crate allocated.
    unsafe {
        let flags = sys::compressor_params_get_pack_uastc_flags(params.0);
        let mask = sys::UastcPackFlags_PackUASTCLevelMask;
        let level = level.number() as sys::UastcPackFlags;
        sys::compressor_params_set_pack_uastc_flags(params.0, (flags & !mask) | level);
    }
}

/// Little-endian unsigned integer of `n` bytes at `at` of `file`.
fn field(file: &[u8], at: usize, n: usize) -> std::result::Result<usize, String> {
    let bytes = file
        .get(at..at + n)
        .ok_or_else(|| format!("the .basis file ends at {} before offset {at}", file.len()))?;
    Ok(bytes.iter().rev().fold(0, |v, &b| (v << 8) | b as usize))
}

/// The slices of a UASTC `.basis` file, in level order (basisu's
/// `basis_file_header` and `basis_slice_desc`, packed little-endian).
fn basis_slices(file: &[u8]) -> std::result::Result<Vec<Vec<u8>>, String> {
    const SIGNATURE: usize = (b'B' as usize) << 8 | b's' as usize;
    /// basis_tex_format::cUASTC4x4.
    const UASTC: usize = 1;
    /// Bytes of a basis_slice_desc.
    const SLICE_DESC: usize = 23;
    if field(file, 0, 2)? != SIGNATURE {
        return Err("not a .basis file".into());
    }
    if field(file, 20, 1)? != UASTC {
        return Err("not UASTC data".into());
    }
    let slices = field(file, 14, 3)?;
    let descs = field(file, 65, 4)?;
    let mut levels = vec![None; slices];
    for i in 0..slices {
        let desc = descs + i * SLICE_DESC;
        let level = field(file, desc + 3, 1)?;
        let blocks = field(file, desc + 9, 2)? * field(file, desc + 11, 2)?;
        let (offset, size) = (field(file, desc + 13, 4)?, field(file, desc + 17, 4)?);
        if size != blocks * BLOCK_BYTES {
            return Err(format!("slice {i} holds {size} bytes for {blocks} blocks"));
        }
        let data = file
            .get(offset..offset + size)
            .ok_or_else(|| format!("slice {i} lies outside the file"))?;
        *levels
            .get_mut(level)
            .ok_or_else(|| format!("slice {i} is level {level} of {slices}"))? =
            Some(data.to_vec());
    }
    levels
        .into_iter()
        .enumerate()
        .map(|(k, l)| l.ok_or_else(|| format!("no slice for level {k}")))
        .collect()
}

/// The basic data format descriptor of UASTC data (KDF 1.3, KTX2 section
/// 3.10.1): 4x4 blocks of 16 bytes, one sample of 128 bits, BT.709
/// primaries, sRGB or linear transfer, `channels` RGB or R.
fn descriptor(srgb: bool, channels: usize) -> Vec<u8> {
    let transfer = if srgb { 2 } else { 1 };
    let channel = match channels {
        1 => CHANNEL_RRR,
        4 => CHANNEL_RGBA,
        _ => CHANNEL_RGB,
    };
    let mut d = vec![];
    let mut word = |v: u32| d.extend(v.to_le_bytes());
    word(0); // vendorId 0 (Khronos), descriptorType 0 (basic)
    word(2 | (40 << 16)); // versionNumber 2 (KDF 1.3), one sample: 24 + 16 bytes
    word(MODEL_UASTC | (1 << 8) | (transfer << 16)); // BT709, transfer, straight alpha
    word(3 | (3 << 8)); // texel block 4x4 (dimensions - 1)
    word(BLOCK_BYTES as u32); // bytesPlane0
    word(0);
    word((127 << 16) | (channel << 24)); // bit offset 0, 128 bits
    word(0); // sample position 0
    word(0); // sampleLower
    word(u32::MAX); // sampleUpper
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::procedural::{generate, Pattern};
    use crate::mip::{pyramid_cpu, Filter};
    use basis_universal::{TranscodeParameters, Transcoder, TranscoderTextureFormat};

    /// The UASTC KTX2 file of every map carries our own levels: the `ktx2`
    /// crate reads its header, descriptor and levels; each level holds
    /// exactly the encoder's UASTC blocks of that level, and those decode
    /// (Basis Universal's transcoder) to within a few codes of the level's
    /// own texels.
    #[test]
    fn uastc_levels_are_ours_and_decode_close_to_them() {
        let levels = pyramid_cpu(Filter::Box, &generate(Pattern::Bricks, 40, 24, 2));
        for map in [LevelMap::BaseColor, LevelMap::Normal, LevelMap::Roughness] {
            let srgb = map == LevelMap::BaseColor;
            let images: Vec<Rgba8> = levels
                .iter()
                .map(|l| Rgba8::of_map(l, map, NormalConvention::Gl))
                .collect();
            let mut by_level = vec![];
            for level in [UastcLevel::Fastest, UastcLevel::Default] {
                let basis = encode_basis(&images, srgb, level).unwrap();
                let blocks = basis_slices(&basis).unwrap();
                by_level.push(blocks.clone());
                let mut transcoder = Transcoder::new();
                transcoder.prepare_transcoding(&basis).unwrap();
                for (k, image) in images.iter().enumerate() {
                    let parameters = TranscodeParameters {
                        level_index: k as u32,
                        ..Default::default()
                    };
                    let decoded = transcoder
                        .transcode_image_level(&basis, TranscoderTextureFormat::RGBA32, parameters)
                        .unwrap();
                    let source = &image.texels;
                    assert_eq!(decoded.len(), source.len(), "{map} level {k}");
                    let error = source
                        .iter()
                        .zip(&decoded)
                        .map(|(a, b)| (*a as f64 - *b as f64).abs())
                        .sum::<f64>()
                        / source.len() as f64;
                    assert!(
                        error < 3.0,
                        "{map} {level:?} level {k}: mean error {error:.2} codes"
                    );
                }
                for zstd in [false, true] {
                    let file =
                        encode_uastc_ktx2(&levels, map, NormalConvention::Gl, zstd, level).unwrap();
                    let reader = ktx2::Reader::new(&file[..]).unwrap();
                    let header = reader.header();
                    assert_eq!(header.format, None, "VK_FORMAT_UNDEFINED");
                    assert_eq!(header.level_count as usize, levels.len());
                    assert_eq!((header.pixel_width, header.pixel_height), (40, 24));
                    assert_eq!(header.supercompression_scheme.is_some(), zstd);
                    let dfd = reader.basic_dfd().expect("basic DFD");
                    assert_eq!(dfd.color_model, Some(ktx2::ColorModel::UASTC));
                    assert_eq!(dfd.bytes_planes[0], 16);
                    let channel = dfd.sample_information[0].channel_type;
                    assert_eq!(channel as u32 == CHANNEL_RRR, map.channels() == 1, "{map}");
                    let stored = crate::material::ktx2::tests::decoded(&reader, zstd);
                    assert_eq!(stored, blocks, "{map}");
                }
            }
            // The level reaches the encoder: on the textured maps its
            // searches choose other blocks (the bricks' roughness is flat).
            if map != LevelMap::Roughness {
                assert_ne!(by_level[0], by_level[1], "{map}: fastest and default agree");
            }
        }
    }
}
