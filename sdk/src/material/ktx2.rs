//! KTX 2.0 output: one file per map holding its whole mip chain, with a
//! basic data format descriptor (Khronos Data Format 1.3) and optional Zstandard
//! supercompression (KTX2 scheme 2) per level.
//!
//! Formats: base color R8G8B8A8_SRGB (alpha 255); normal and tensor
//! R16G16B16A16_SFLOAT (the unit normal n, and a, b, c of the roughness
//! tensor, alpha 1 and 0); anisotropy R8G8B8A8_UNORM (KHR_materials_anisotropy
//! direction 0.5 d + 0.5 and strength); roughness, anisotropy roughness and
//! height R16_UNORM; metallic R8_UNORM. Levels are stored smallest first, as
//! the specification asks, each uncompressed one aligned to 16 bytes.

use half::f16;

use super::raster::quantise;
use super::{map_values, LevelMap, Material, NormalConvention};

const IDENTIFIER: [u8; 12] = [
    0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A,
];

/// How hard Basis Universal's UASTC encoder searches (its `-uastc_level`,
/// 0-4): the faster levels encode several times faster for a little more
/// error.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub enum UastcLevel {
    Fastest,
    Faster,
    #[default]
    Default,
    Slower,
    VerySlow,
}

impl UastcLevel {
    /// Every level, fastest first.
    pub const ALL: [UastcLevel; 5] = [
        UastcLevel::Fastest,
        UastcLevel::Faster,
        UastcLevel::Default,
        UastcLevel::Slower,
        UastcLevel::VerySlow,
    ];

    /// The name the CLI takes.
    pub fn name(self) -> &'static str {
        match self {
            UastcLevel::Fastest => "fastest",
            UastcLevel::Faster => "faster",
            UastcLevel::Default => "default",
            UastcLevel::Slower => "slower",
            UastcLevel::VerySlow => "veryslow",
        }
    }

    /// The level called `name`.
    pub fn from_name(name: &str) -> Option<UastcLevel> {
        UastcLevel::ALL.into_iter().find(|l| l.name() == name)
    }

    /// Basis Universal's number for it (0 fastest .. 4).
    pub fn number(self) -> u32 {
        self as u32
    }
}

/// Zstandard, the KTX2 supercompression scheme 2.
pub const SUPERCOMPRESSION_ZSTD: u32 = 2;

/// How one map's texels are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ktx2Format {
    R8G8B8A8Srgb,
    R8G8B8A8Unorm,
    R16G16B16A16Sfloat,
    R16Unorm,
    R8Unorm,
}

impl Ktx2Format {
    /// The format `map` is stored in.
    pub fn of_map(map: LevelMap) -> Ktx2Format {
        match map {
            LevelMap::BaseColor => Ktx2Format::R8G8B8A8Srgb,
            LevelMap::Anisotropy | LevelMap::OcclusionRoughnessMetallic => {
                Ktx2Format::R8G8B8A8Unorm
            }
            LevelMap::Normal | LevelMap::Tensor => Ktx2Format::R16G16B16A16Sfloat,
            LevelMap::Metallic => Ktx2Format::R8Unorm,
            LevelMap::Roughness
            | LevelMap::Height
            | LevelMap::AnisotropyRoughness
            | LevelMap::Occlusion => Ktx2Format::R16Unorm,
        }
    }

    /// The VkFormat's name.
    pub fn name(self) -> &'static str {
        match self {
            Ktx2Format::R8G8B8A8Srgb => "VK_FORMAT_R8G8B8A8_SRGB",
            Ktx2Format::R8G8B8A8Unorm => "VK_FORMAT_R8G8B8A8_UNORM",
            Ktx2Format::R16G16B16A16Sfloat => "VK_FORMAT_R16G16B16A16_SFLOAT",
            Ktx2Format::R16Unorm => "VK_FORMAT_R16_UNORM",
            Ktx2Format::R8Unorm => "VK_FORMAT_R8_UNORM",
        }
    }

    /// The VkFormat enumerant.
    pub fn vk_format(self) -> u32 {
        match self {
            Ktx2Format::R8G8B8A8Srgb => 43,
            Ktx2Format::R8G8B8A8Unorm => 37,
            Ktx2Format::R16G16B16A16Sfloat => 97,
            Ktx2Format::R16Unorm => 70,
            Ktx2Format::R8Unorm => 9,
        }
    }

    fn channels(self) -> usize {
        match self {
            Ktx2Format::R16Unorm | Ktx2Format::R8Unorm => 1,
            _ => 4,
        }
    }

    /// Bytes per channel (the header's typeSize).
    fn channel_bytes(self) -> usize {
        match self {
            Ktx2Format::R8G8B8A8Srgb | Ktx2Format::R8G8B8A8Unorm | Ktx2Format::R8Unorm => 1,
            _ => 2,
        }
    }

    /// Bytes per texel.
    pub fn texel_bytes(self) -> usize {
        self.channels() * self.channel_bytes()
    }

    /// The maps' values are written encoded (sRGB color, 0.5 v + 0.5) in the UNORM formats.
    fn encoded(self) -> bool {
        self != Ktx2Format::R16G16B16A16Sfloat
    }

    /// The texels of `values` (`nc` per texel) in this format.
    fn pack(self, nc: usize, values: &[f32]) -> Vec<u8> {
        let texels = values.len() / nc;
        let mut out = Vec::with_capacity(texels * self.texel_bytes());
        for t in 0..texels {
            let v = &values[t * nc..(t + 1) * nc];
            // RGB maps get alpha 1 (color, direction) or 1 / 0 (normal / tensor).
            let alpha = if nc == 3 { [1.0] } else { [0.0] };
            let rgba: Vec<f32> = if self.channels() == 4 {
                v.iter().copied().chain(alpha).collect()
            } else {
                vec![v[0]]
            };
            for x in rgba {
                match self.channel_bytes() {
                    1 => out.push(quantise(x, 8) as u8),
                    _ if self == Ktx2Format::R16G16B16A16Sfloat => {
                        out.extend(f16::from_f32(x).to_le_bytes())
                    }
                    _ => out.extend(quantise(x, 16).to_le_bytes()),
                }
            }
        }
        out
    }

    /// The basic data format descriptor block (KDF 1.3 section 5): RGBSDA
    /// color model, BT.709 primaries, sRGB or linear transfer, one sample
    /// per channel.
    fn descriptor(self) -> Vec<u8> {
        let samples = self.channels();
        let block_size = 24 + 16 * samples as u32;
        let transfer = if self == Ktx2Format::R8G8B8A8Srgb {
            2
        } else {
            1
        };
        let mut d = vec![];
        let mut word = |v: u32| d.extend(v.to_le_bytes());
        word(0); // vendorId 0 (Khronos), descriptorType 0 (basic)
        word(2 | (block_size << 16)); // versionNumber 2 (KDF 1.3)
        word(1 | (1 << 8) | (transfer << 16)); // colorModel RGBSDA, primaries BT709, transfer, flags 0 (straight alpha)
        word(0); // texel block 1x1x1x1
        word(self.texel_bytes() as u32); // bytesPlane0
        word(0);
        let bits = 8 * self.channel_bytes() as u32;
        for c in 0..samples as u32 {
            let channel = if c == 3 { 15 } else { c }; // R, G, B, alpha
            let float = self == Ktx2Format::R16G16B16A16Sfloat;
            // Qualifiers: float and signed for half floats; alpha of sRGB data is linear.
            let qualifiers = if float {
                0x80 | 0x40
            } else if channel == 15 && transfer == 2 {
                0x10
            } else {
                0
            };
            word((c * bits) | ((bits - 1) << 16) | ((channel | qualifiers) << 24));
            word(0); // sample position 0
            if float {
                word((-1.0f32).to_bits());
                word(1.0f32.to_bits());
            } else {
                word(0);
                word((1u32 << bits) - 1);
            }
        }
        d
    }
}

fn pad_to(out: &mut Vec<u8>, align: usize) {
    while !out.len().is_multiple_of(align) {
        out.push(0);
    }
}

/// The texels of `map` of `level` in its format (normals in `convention`).
pub fn level_bytes(level: &Material, map: LevelMap, convention: NormalConvention) -> Vec<u8> {
    let format = Ktx2Format::of_map(map);
    let (nc, values) = map_values(level, map, format.encoded(), convention);
    format.pack(nc, &values)
}

/// The KTX2 file of `map` over all `levels` (level 0 first), normals in
/// `convention`, each level Zstandard-compressed when `zstd`.
pub fn encode_ktx2(
    levels: &[Material],
    map: LevelMap,
    convention: NormalConvention,
    zstd: bool,
) -> Vec<u8> {
    let format = Ktx2Format::of_map(map);
    let raw = levels
        .iter()
        .map(|level| level_bytes(level, map, convention))
        .collect();
    let header = Header {
        vk_format: format.vk_format(),
        type_size: format.channel_bytes() as u32,
        size: levels.first().map_or((0, 0), |l| (l.width, l.height)),
        descriptor: format.descriptor(),
    };
    container(&header, raw, zstd)
}

/// What a KTX2 file says of all its levels.
pub(crate) struct Header {
    /// VkFormat (0, VK_FORMAT_UNDEFINED, for Basis Universal data).
    pub vk_format: u32,
    pub type_size: u32,
    /// Level 0's width and height.
    pub size: (u32, u32),
    /// The basic data format descriptor block.
    pub descriptor: Vec<u8>,
}

/// The KTX2 file of `header` holding the bytes of each level (level 0
/// first), each Zstandard-compressed when `zstd`. Levels are stored
/// smallest first, uncompressed ones aligned to 16 bytes.
pub(crate) fn container(header: &Header, levels: Vec<Vec<u8>>, zstd: bool) -> Vec<u8> {
    let payloads: Vec<(Vec<u8>, u64)> = levels
        .into_iter()
        .map(|raw| {
            let length = raw.len() as u64;
            let stored = if zstd {
                ruzstd::encoding::compress_to_vec(
                    &raw[..],
                    ruzstd::encoding::CompressionLevel::Fastest,
                )
            } else {
                raw
            };
            (stored, length)
        })
        .collect();
    let mut dfd = header.descriptor.clone();
    dfd.splice(0..0, (dfd.len() as u32 + 4).to_le_bytes());
    let writer = format!("KTXwriter\0matmip {}\0", env!("CARGO_PKG_VERSION"));
    let mut kvd = ((writer.len()) as u32).to_le_bytes().to_vec();
    kvd.extend(writer.as_bytes());
    pad_to(&mut kvd, 4);
    let level_count = payloads.len();
    let index_end = 12 + 68 + 24 * level_count;
    let dfd_offset = index_end;
    let kvd_offset = dfd_offset + dfd.len();
    let mut out = Vec::new();
    out.extend(IDENTIFIER);
    let (w, h) = header.size;
    for v in [
        header.vk_format,
        header.type_size,
        w,
        h,
        0,
        0,
        1,
        level_count as u32,
        if zstd { SUPERCOMPRESSION_ZSTD } else { 0 },
    ] {
        out.extend(v.to_le_bytes());
    }
    for v in [
        dfd_offset as u32,
        dfd.len() as u32,
        kvd_offset as u32,
        kvd.len() as u32,
    ] {
        out.extend(v.to_le_bytes());
    }
    out.extend(0u64.to_le_bytes()); // no supercompression global data
    out.extend(0u64.to_le_bytes());
    // Level data follows the descriptor and key/values, smallest level first.
    let mut offset = kvd_offset + kvd.len();
    let mut placed = vec![(0u64, 0u64); level_count];
    for k in (0..level_count).rev() {
        if !zstd {
            offset = offset.next_multiple_of(16);
        }
        placed[k] = (offset as u64, payloads[k].0.len() as u64);
        offset += payloads[k].0.len();
    }
    for (k, (start, length)) in placed.iter().enumerate() {
        out.extend(start.to_le_bytes());
        out.extend(length.to_le_bytes());
        out.extend(payloads[k].1.to_le_bytes());
    }
    out.extend(&dfd);
    out.extend(&kvd);
    for k in (0..level_count).rev() {
        out.resize(placed[k].0 as usize, 0);
        out.extend(&payloads[k].0);
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::material::procedural::{generate, Pattern};
    use crate::mip::{pyramid_cpu, Filter};
    use std::io::Read;

    fn levels() -> Vec<Material> {
        pyramid_cpu(Filter::Box, &generate(Pattern::Bricks, 40, 24, 2))
    }

    /// Each level's bytes, Zstandard-decoded when `zstd`.
    pub(crate) fn decoded(reader: &ktx2::Reader<&[u8]>, zstd: bool) -> Vec<Vec<u8>> {
        reader
            .levels()
            .map(|l| {
                if !zstd {
                    return l.data.to_vec();
                }
                let mut out = vec![];
                ruzstd::decoding::StreamingDecoder::new(l.data)
                    .expect("zstd frame")
                    .read_to_end(&mut out)
                    .expect("inflate");
                assert_eq!(out.len() as u64, l.uncompressed_byte_length);
                out
            })
            .collect()
    }

    #[test]
    fn files_read_back_with_their_formats_descriptors_and_levels() {
        let levels = levels();
        for zstd in [false, true] {
            for map in LevelMap::ALL {
                let bytes = encode_ktx2(&levels, map, NormalConvention::Gl, zstd);
                let reader =
                    ktx2::Reader::new(&bytes[..]).unwrap_or_else(|e| panic!("{map}: {e:?}"));
                let header = reader.header();
                let format = Ktx2Format::of_map(map);
                assert_eq!(
                    header.format.map(|f| f.value()),
                    Some(format.vk_format()),
                    "{map}"
                );
                assert_eq!(
                    (
                        header.pixel_width,
                        header.pixel_height,
                        header.level_count as usize
                    ),
                    (40, 24, levels.len())
                );
                assert_eq!(header.supercompression_scheme.is_some(), zstd);
                // The KTXwriter value is NUL-terminated, as the specification says.
                assert_eq!(
                    reader.writer(),
                    Some(concat!("matmip ", env!("CARGO_PKG_VERSION"), "\0"))
                );
                // Our descriptor equals the one the ktx2 crate derives from the VkFormat.
                let derived = ktx2::dfd::Basic::from_format(header.format.expect("format"))
                    .expect("known format")
                    .0;
                let ours = reader.basic_dfd().expect("basic DFD");
                assert_eq!(ours.transfer_function, derived.transfer_function, "{map}");
                assert_eq!(
                    ours.sample_information.len(),
                    derived.sample_information.len(),
                    "{map}"
                );
                assert_eq!(ours.bytes_planes[0], derived.bytes_planes[0], "{map}");
                for (a, b) in ours
                    .sample_information
                    .iter()
                    .zip(&derived.sample_information)
                {
                    assert_eq!(
                        (a.bit_offset, a.bit_length, a.channel_type),
                        (b.bit_offset, b.bit_length, b.channel_type),
                        "{map}"
                    );
                    assert_eq!((a.lower, a.upper), (b.lower, b.upper), "{map}");
                }
                for (k, data) in decoded(&reader, zstd).iter().enumerate() {
                    assert_eq!(
                        data.len(),
                        levels[k].texels() * format.texel_bytes(),
                        "{map} level {k}"
                    );
                }
            }
        }
    }

    #[test]
    fn texels_hold_the_maps_values() {
        let levels = levels();
        let bytes = encode_ktx2(&levels, LevelMap::Normal, NormalConvention::Gl, true);
        let reader = ktx2::Reader::new(&bytes[..]).expect("parse");
        let level2 = &decoded(&reader, true)[2];
        let n = levels[2].normal[5];
        let texel: Vec<f32> = (0..4)
            .map(|c| {
                f16::from_le_bytes([level2[5 * 8 + 2 * c], level2[5 * 8 + 2 * c + 1]]).to_f32()
            })
            .collect();
        assert!(
            (0..3).all(|c| (texel[c] - n[c]).abs() < 1e-3),
            "{texel:?} vs {n:?}"
        );
        let bytes = encode_ktx2(&levels, LevelMap::BaseColor, NormalConvention::Gl, false);
        let reader = ktx2::Reader::new(&bytes[..]).expect("parse");
        let level0 = &decoded(&reader, false)[0];
        let srgb = crate::material::linear_to_srgb(levels[0].base_color[7][1]);
        assert_eq!(level0[7 * 4 + 1], (srgb * 255.0).round() as u8);
        assert_eq!(level0[7 * 4 + 3], 255);
    }
}
