//! Recognises map files by the naming of ambientCG, Poly Haven, Substance,
//! glTF/Unreal packed maps and plain names (docs/materials.md).

use super::convention::NormalConvention;

/// What a file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum MapKind {
    BaseColor,
    Normal,
    Roughness,
    /// Glossiness, read as roughness = 1 - gloss.
    Gloss,
    Metallic,
    Height,
    /// Packed R occlusion, G roughness, B metallic (glTF ORM, Unreal ARM).
    OcclusionRoughnessMetallic,
    /// Ambient occlusion: box filtered beside the chain, never seen by the filters.
    Occlusion,
}

impl MapKind {
    /// Short name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            MapKind::BaseColor => "base color",
            MapKind::Normal => "normal",
            MapKind::Roughness => "roughness",
            MapKind::Gloss => "gloss",
            MapKind::Metallic => "metallic",
            MapKind::Height => "height",
            MapKind::OcclusionRoughnessMetallic => "packed ORM/ARM",
            MapKind::Occlusion => "ambient occlusion",
        }
    }
}

/// Extensions matmip decodes.
pub const EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "exr"];

fn keyword(token: &str) -> Option<(MapKind, Option<NormalConvention>)> {
    use MapKind::*;
    use NormalConvention::{Dx, Gl};
    Some(match token {
        "color" | "colour" | "col" | "basecolor" | "basecolour" | "albedo" | "diffuse" | "diff"
        | "dif" => (BaseColor, None),
        "normal" | "normals" | "nor" | "nrm" | "norm" | "nml" | "n" => (Normal, None),
        "normalgl" | "norgl" | "normalogl" | "normalopengl" => (Normal, Some(Gl)),
        "normaldx" | "nordx" | "normaldirectx" => (Normal, Some(Dx)),
        "roughness" | "rough" | "rgh" => (Roughness, None),
        "gloss" | "glossiness" => (Gloss, None),
        "metallic" | "metalness" | "metal" | "met" => (Metallic, None),
        "height" | "displacement" | "disp" | "bump" => (Height, None),
        "orm" | "arm" | "occlusionroughnessmetallic" => (OcclusionRoughnessMetallic, None),
        "ao" | "ambientocclusion" | "occlusion" | "occ" => (Occlusion, None),
        _ => return None,
    })
}

fn convention_token(token: &str) -> Option<NormalConvention> {
    match token {
        "gl" | "ogl" | "opengl" => Some(NormalConvention::Gl),
        "dx" | "directx" => Some(NormalConvention::Dx),
        _ => None,
    }
}

/// A resolution or variant suffix such as `1k`, `2048`, `4K-PNG`.
fn is_noise(token: &str) -> bool {
    let digits = token.trim_end_matches(['k', 'K']);
    token.is_empty()
        || (!digits.is_empty() && digits.chars().all(|c| c.is_ascii_digit()))
        || matches!(token, "png" | "jpg" | "exr" | "tex" | "map")
}

/// Classifies a file name: the map it holds and, for normals, the convention
/// its name declares. The last meaningful token decides, so material names
/// such as `Metal032_1K_Color` are read as base color.
pub fn classify(file_name: &str) -> Option<(MapKind, Option<NormalConvention>)> {
    let (stem, ext) = file_name.rsplit_once('.')?;
    if !EXTENSIONS.contains(&ext.to_ascii_lowercase().as_str()) {
        return None;
    }
    let lower = stem.to_ascii_lowercase();
    let tokens: Vec<&str> = lower.split(['_', '-', '.', ' ']).collect();
    let mut pending_convention = None;
    for token in tokens.iter().rev() {
        if is_noise(token) {
            continue;
        }
        if let Some(c) = convention_token(token) {
            pending_convention = Some(c);
            continue;
        }
        // A single-letter token is only a keyword when it is not the whole name.
        if token.len() == 1 && tokens.len() == 1 {
            return None;
        }
        return keyword(token).map(|(kind, named)| match kind {
            MapKind::Normal => (kind, named.or(pending_convention)),
            _ => (kind, None),
        });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use MapKind::*;
    use NormalConvention::{Dx, Gl};

    #[test]
    fn ambientcg() {
        assert_eq!(
            classify("Metal032_1K-PNG_Color.png"),
            Some((BaseColor, None))
        );
        assert_eq!(
            classify("Bricks076C_2K_NormalGL.png"),
            Some((Normal, Some(Gl)))
        );
        assert_eq!(
            classify("Bricks076C_2K_NormalDX.jpg"),
            Some((Normal, Some(Dx)))
        );
        assert_eq!(
            classify("Bricks076C_2K_Roughness.png"),
            Some((Roughness, None))
        );
        assert_eq!(
            classify("Metal032_1K_Metalness.exr"),
            Some((Metallic, None))
        );
        assert_eq!(
            classify("Bricks076C_2K_Displacement.exr"),
            Some((Height, None))
        );
        assert_eq!(
            classify("Bricks076C_2K_AmbientOcclusion.png"),
            Some((Occlusion, None))
        );
    }

    #[test]
    fn poly_haven() {
        assert_eq!(classify("rusty_metal_diff_1k.jpg"), Some((BaseColor, None)));
        assert_eq!(
            classify("rusty_metal_nor_gl_1k.exr"),
            Some((Normal, Some(Gl)))
        );
        assert_eq!(
            classify("rusty_metal_nor_dx_4k.png"),
            Some((Normal, Some(Dx)))
        );
        assert_eq!(
            classify("rusty_metal_rough_1k.png"),
            Some((Roughness, None))
        );
        assert_eq!(classify("rusty_metal_metal_1k.png"), Some((Metallic, None)));
        assert_eq!(classify("rusty_metal_disp_1k.png"), Some((Height, None)));
        assert_eq!(
            classify("rusty_metal_arm_1k.png"),
            Some((OcclusionRoughnessMetallic, None))
        );
    }

    #[test]
    fn substance_gltf_and_plain() {
        assert_eq!(classify("wood_basecolor.png"), Some((BaseColor, None)));
        assert_eq!(classify("wood_BaseColor.PNG"), Some((BaseColor, None)));
        assert_eq!(classify("wood_normal.png"), Some((Normal, None)));
        assert_eq!(classify("wood_glossiness.png"), Some((Gloss, None)));
        assert_eq!(
            classify("wood_occlusionRoughnessMetallic.png"),
            Some((OcclusionRoughnessMetallic, None))
        );
        assert_eq!(classify("height.png"), Some((Height, None)));
        assert_eq!(classify("albedo.jpeg"), Some((BaseColor, None)));
    }

    #[test]
    fn rejects_others() {
        assert_eq!(classify("readme.txt"), None);
        assert_eq!(classify("preview.png"), None);
        assert_eq!(classify("wood_emission.png"), None);
        assert_eq!(classify("n.png"), None);
        assert_eq!(classify("noextension"), None);
    }
}
