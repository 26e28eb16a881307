//! The maps written per mip level: their names in file names and manifests,
//! and how each one stores its values.

/// One map of a written level: the material's five, the roughness tensor
/// and its KHR_materials_anisotropy form, then the maps only some outputs
/// have: ambient occlusion (when the material has it) and the packed
/// occlusion-roughness-metallic texture (`--pack orm`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LevelMap {
    BaseColor,
    Normal,
    Roughness,
    Metallic,
    Height,
    Tensor,
    Anisotropy,
    AnisotropyRoughness,
    Occlusion,
    OcclusionRoughnessMetallic,
}

impl LevelMap {
    /// The maps every output has, in the order they are written and listed
    /// (the optional ones follow them: [`LevelMap::OPTIONAL`]).
    pub const ALL: [LevelMap; 8] = [
        LevelMap::BaseColor,
        LevelMap::Normal,
        LevelMap::Roughness,
        LevelMap::Metallic,
        LevelMap::Height,
        LevelMap::Tensor,
        LevelMap::Anisotropy,
        LevelMap::AnisotropyRoughness,
    ];

    /// The maps some outputs add after [`LevelMap::ALL`]'s.
    pub const OPTIONAL: [LevelMap; 2] = [LevelMap::Occlusion, LevelMap::OcclusionRoughnessMetallic];

    /// The material's own maps: what a material folder holds and
    /// [`super::write_material`] writes.
    pub const MATERIAL: [LevelMap; 5] = [
        LevelMap::BaseColor,
        LevelMap::Normal,
        LevelMap::Roughness,
        LevelMap::Metallic,
        LevelMap::Height,
    ];

    /// The name in file names (`<name>_mip<k>.png`) and manifests.
    pub fn name(self) -> &'static str {
        match self {
            LevelMap::BaseColor => "basecolor",
            LevelMap::Normal => "normal",
            LevelMap::Roughness => "roughness",
            LevelMap::Metallic => "metallic",
            LevelMap::Height => "height",
            LevelMap::Tensor => "tensor",
            LevelMap::Anisotropy => "anisotropy",
            LevelMap::AnisotropyRoughness => "anisotropy-roughness",
            LevelMap::Occlusion => "occlusion",
            LevelMap::OcclusionRoughnessMetallic => "orm",
        }
    }

    /// The map of a [`LevelMap::name`].
    pub fn from_name(name: &str) -> Option<LevelMap> {
        LevelMap::ALL
            .into_iter()
            .chain(LevelMap::OPTIONAL)
            .find(|m| m.name() == name)
    }

    /// How the map stores its values, as the manifest states it.
    pub fn encoding(self) -> &'static str {
        match self {
            LevelMap::BaseColor => "RGB base color: sRGB in PNG, linear in EXR",
            LevelMap::Normal => "RGB tangent-space unit normal: 0.5 n + 0.5 in PNG, n in EXR; the chosen convention (GL: +Y green up)",
            LevelMap::Roughness => "isotropic perceptual roughness r = det(S)^(1/4) of the roughness tensor S, for engines without anisotropy",
            LevelMap::Metallic => "metallic in [0, 1]",
            LevelMap::Height => "height in [0, 1]",
            LevelMap::Tensor => "roughness tensor S = [[a, c], [c, b]] in alpha units in the tangent frame: R = a, G = b, B = c + 0.5 in PNG (c in EXR)",
            LevelMap::Anisotropy => "KHR_materials_anisotropy anisotropyTexture: RG = direction (cos, sin) of the rough axis from the tangent, 0.5 d + 0.5 in PNG (d in EXR); B = strength",
            LevelMap::AnisotropyRoughness => "the base perceptual roughness KHR_materials_anisotropy pairs with the anisotropy map (the smoother axis): put it in the metallicRoughness texture's G",
            LevelMap::Occlusion => "ambient occlusion in [0, 1] (1: unoccluded), box filtered",
            LevelMap::OcclusionRoughnessMetallic => "glTF occlusion-roughness-metallic: R = ambient occlusion (1 without an occlusion map), G = the isotropic roughness of the roughness map, B = metallic",
        }
    }

    /// Values a texel of this map holds in its files: 3 (RGB) or 1 (grey).
    pub fn channels(self) -> usize {
        match self {
            LevelMap::BaseColor
            | LevelMap::Normal
            | LevelMap::Tensor
            | LevelMap::Anisotropy
            | LevelMap::OcclusionRoughnessMetallic => 3,
            LevelMap::Roughness
            | LevelMap::Metallic
            | LevelMap::Height
            | LevelMap::AnisotropyRoughness
            | LevelMap::Occlusion => 1,
        }
    }

    /// Whether 8 bits keep the map's precision (`--png-depth auto` writes
    /// the others with 16).
    pub fn eight_bits_suffice(self) -> bool {
        matches!(self, LevelMap::BaseColor | LevelMap::Metallic)
    }
}

impl std::fmt::Display for LevelMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl serde::Serialize for LevelMap {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::LevelMap;

    #[test]
    fn names_are_distinct_and_read_back() {
        for map in LevelMap::ALL.into_iter().chain(LevelMap::OPTIONAL) {
            assert_eq!(LevelMap::from_name(map.name()), Some(map));
        }
        assert_eq!(LevelMap::from_name("colour"), None);
        assert_eq!(LevelMap::MATERIAL[..], LevelMap::ALL[..5]);
    }
}
