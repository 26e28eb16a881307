//! The textures matmip writes into glTF files from a chain: which map each
//! one holds, and its encodings (the UASTC KTX2 of every level, a PNG of
//! level 0 as the fallback for viewers without KTX2).

use crate::error::{Error, Result};
use crate::material::basisu::{uastc_ktx2, Rgba8};
use crate::material::ktx2::UastcLevel;
use crate::material::{map_values, occlusion_or_none, LevelMap, Material, NormalConvention};

/// A glTF texture of a material's chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Texture {
    /// baseColorTexture: sRGB color.
    BaseColor,
    /// normalTexture: the normal (OpenGL convention, as glTF has it).
    Normal,
    /// metallicRoughnessTexture: R ambient occlusion (1 without it, so the
    /// texture is also a packed occlusionTexture), G the anisotropy base
    /// roughness, B metallic.
    MetallicRoughness,
    /// KHR_materials_anisotropy's anisotropyTexture: RG direction, B strength.
    Anisotropy,
    /// occlusionTexture on its own: R ambient occlusion.
    Occlusion,
}

impl Texture {
    /// The glTF name of the texture's role, for reports.
    pub fn role(self) -> &'static str {
        match self {
            Texture::BaseColor => "baseColorTexture",
            Texture::Normal => "normalTexture",
            Texture::MetallicRoughness => "metallicRoughnessTexture",
            Texture::Anisotropy => "anisotropyTexture",
            Texture::Occlusion => "occlusionTexture",
        }
    }

    /// `level` as this texture stores it.
    pub fn image(self, level: &Material) -> Rgba8 {
        let gl = NormalConvention::Gl;
        let map = |m: LevelMap| Rgba8::of_map(level, m, gl);
        match self {
            Texture::BaseColor => map(LevelMap::BaseColor),
            Texture::Normal => map(LevelMap::Normal),
            Texture::Anisotropy => map(LevelMap::Anisotropy),
            Texture::Occlusion => map(LevelMap::Occlusion),
            Texture::MetallicRoughness => {
                let (_, roughness) = map_values(level, LevelMap::AnisotropyRoughness, true, gl);
                let (_, metallic) = map_values(level, LevelMap::Metallic, true, gl);
                let values: Vec<f32> = occlusion_or_none(level)
                    .into_iter()
                    .zip(&roughness)
                    .zip(&metallic)
                    .flat_map(|((o, &r), &m)| [o, r, m])
                    .collect();
                Rgba8::from_values(level, 3, &values)
            }
        }
    }

    /// The UASTC KTX2 file of `images`, this texture's levels (level 0
    /// first); `alpha`: their alpha channel is kept (base color only).
    pub fn ktx2(
        self,
        images: &[Rgba8],
        alpha: bool,
        zstd: bool,
        level: UastcLevel,
    ) -> Result<Vec<u8>> {
        let channels = match self {
            Texture::Occlusion => 1,
            Texture::BaseColor if alpha => 4,
            _ => 3,
        };
        uastc_ktx2(images, self == Texture::BaseColor, channels, zstd, level)
    }

    /// The UASTC KTX2 file of this texture over `levels`.
    pub fn ktx2_of(self, levels: &[Material], zstd: bool, level: UastcLevel) -> Result<Vec<u8>> {
        let images: Vec<Rgba8> = levels.iter().map(|l| self.image(l)).collect();
        self.ktx2(&images, false, zstd, level)
    }
}

/// An 8-bit PNG of `image`: RGBA when `alpha`, else RGB (its alpha dropped).
pub(crate) fn png_of(image: &Rgba8, alpha: bool) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let (texels, color) = if alpha {
        (image.texels.clone(), image::ExtendedColorType::Rgba8)
    } else {
        let rgb = image
            .texels
            .chunks_exact(4)
            .flat_map(|t| [t[0], t[1], t[2]])
            .collect();
        (rgb, image::ExtendedColorType::Rgb8)
    };
    let mut out = vec![];
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&texels, image.width, image.height, color)
        .map_err(|e| Error::Internal(format!("PNG fallback image: {e}")))?;
    Ok(out)
}
