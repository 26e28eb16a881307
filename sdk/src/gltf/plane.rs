//! Materials on planes: each a 1 m square (Y up) whose texture repeats
//! `repeats` times across (+X) and as many times down (+Z) as keep its
//! texels square, side by side along +X, with tangents (normal and
//! anisotropy maps need them).
//!
//! With KTX2 images (the default) each material has the four [`Texture`]s
//! of its chain and `KHR_materials_anisotropy` with anisotropyStrength 1,
//! so the roughness tensor's stretch shows. With plain PNG images it has
//! only level 0 of baseColor, normal and metallicRoughness, as an exporter
//! writes them (viewers then make their own mips): the file to compare
//! against, and the input `matmip gltf IN.glb` rebuilds. The
//! metallicRoughness texture is also the occlusionTexture when the material
//! has ambient occlusion.

use rayon::prelude::*;
use serde_json::json;

use super::container::{Buffer, Document};
use super::textures::{png_of, Texture};
use crate::error::{Error, Result};
use crate::material::ktx2::UastcLevel;
use crate::material::Material;

/// How the images of the planes are stored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlaneImages {
    /// UASTC KTX2 of every level under `KHR_texture_basisu`; `fallback_png`:
    /// also a PNG of level 0 as each texture's core source, for viewers
    /// without KTX2 (the extension is then used but not required).
    Ktx2 { fallback_png: bool },
    /// Level 0 alone as PNG, without anisotropy.
    Png,
}

/// How the planes are written.
#[derive(Clone, Debug)]
pub struct PlaneOptions {
    /// Texture repeats across a plane (+X); down it (+Z), as many as keep its texels square.
    pub repeats: f32,
    pub images: PlaneImages,
    /// Zstandard-supercompress the KTX2 levels.
    pub zstd: bool,
    /// The UASTC encoder's level.
    pub uastc_level: UastcLevel,
}

/// Distance between the centres of neighbouring planes.
const PLANE_SPACING: f32 = 1.1;

/// The textures of one plane, in the order the JSON names them.
fn textures(images: PlaneImages) -> &'static [Texture] {
    match images {
        PlaneImages::Ktx2 { .. } => &[
            Texture::BaseColor,
            Texture::Normal,
            Texture::MetallicRoughness,
            Texture::Anisotropy,
        ],
        PlaneImages::Png => &[
            Texture::BaseColor,
            Texture::Normal,
            Texture::MetallicRoughness,
        ],
    }
}

/// A texture's image bytes and those of its PNG fallback, if any.
type EncodedTexture = (Vec<u8>, Option<Vec<u8>>);

/// One plane's encoded images, per texture.
fn plane_images(levels: &[Material], options: &PlaneOptions) -> Result<Vec<EncodedTexture>> {
    textures(options.images)
        .par_iter()
        .map(|t| match options.images {
            PlaneImages::Png => Ok((png_of(&t.image(&levels[0]), false)?, None)),
            PlaneImages::Ktx2 { fallback_png } => {
                let ktx2 = t.ktx2_of(levels, options.zstd, options.uastc_level)?;
                let png = match fallback_png {
                    true => Some(png_of(&t.image(&levels[0]), false)?),
                    false => None,
                };
                Ok((ktx2, png))
            }
        })
        .collect()
}

/// The planes of `materials`, each a name and its chain (level 0 first;
/// with [`PlaneImages::Png`] level 0 alone is enough).
pub fn material_planes(
    materials: &[(String, Vec<Material>)],
    options: &PlaneOptions,
) -> Result<Document> {
    if materials.is_empty() || materials.iter().any(|(_, levels)| levels.is_empty()) {
        return Err(Error::InvalidArgument(
            "a glTF plane needs a material with at least level 0".into(),
        ));
    }
    let encoded: Vec<_> = materials
        .iter()
        .map(|(_, levels)| plane_images(levels, options))
        .collect::<Result<_>>()?;
    let mut bin = Buffer::default();
    let r = options.repeats;
    let positions = [
        [-0.5f32, 0.0, -0.5],
        [0.5, 0.0, -0.5],
        [0.5, 0.0, 0.5],
        [-0.5, 0.0, 0.5],
    ];
    let views = [
        bin.floats(&positions.concat(), 34962),
        bin.floats(&[[0.0f32, 1.0, 0.0]; 4].concat(), 34962),
        // Tangent +X (u), bitangent cross(N, T) = -Z: up the image (v falls).
        bin.floats(&[[1.0f32, 0.0, 0.0, 1.0]; 4].concat(), 34962),
        bin.indices(&[0, 2, 1, 0, 3, 2]),
    ];
    let accessor = |view: usize, kind: &str, count: usize| json!({"bufferView": view, "componentType": 5126, "count": count, "type": kind});
    let mut position = accessor(views[0], "VEC3", 4);
    position["min"] = json!([-0.5, 0.0, -0.5]);
    position["max"] = json!([0.5, 0.0, 0.5]);
    let mut accessors = vec![
        position,
        accessor(views[1], "VEC3", 4),
        accessor(views[2], "VEC4", 4),
        json!({"bufferView": views[3], "componentType": 5123, "count": 6, "type": "SCALAR"}),
    ];
    // Per material its texture coordinates: `repeats` across, as many down
    // as keep its texels square.
    for (_, levels) in materials {
        let v = r * levels[0].width as f32 / levels[0].height as f32;
        let view = bin.floats(&[0.0, 0.0, r, 0.0, r, v, 0.0, v], 34962);
        accessors.push(accessor(view, "VEC2", 4));
    }
    let (mut images, mut texture_json, mut material_json) = (vec![], vec![], vec![]);
    let (mut nodes, mut meshes) = (vec![], vec![]);
    let ktx2 = matches!(options.images, PlaneImages::Ktx2 { .. });
    for (m, ((name, levels), encoded)) in materials.iter().zip(encoded).enumerate() {
        let first = texture_json.len();
        for (primary, fallback) in encoded {
            let mut image = |bytes: &[u8], mime: &str| {
                images.push(json!({"bufferView": bin.bytes(bytes, None), "mimeType": mime}));
                images.len() - 1
            };
            let mut texture = json!({"sampler": 0});
            if ktx2 {
                texture["extensions"] =
                    json!({"KHR_texture_basisu": {"source": image(&primary, "image/ktx2")}});
                if let Some(png) = fallback {
                    texture["source"] = json!(image(&png, "image/png"));
                }
            } else {
                texture["source"] = json!(image(&primary, "image/png"));
            }
            texture_json.push(texture);
        }
        let index = |t: Texture| {
            first
                + textures(options.images)
                    .iter()
                    .position(|&u| u == t)
                    .unwrap_or(0)
        };
        let mut material = json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorTexture": {"index": index(Texture::BaseColor)},
                "metallicRoughnessTexture": {"index": index(Texture::MetallicRoughness)},
            },
            "normalTexture": {"index": index(Texture::Normal)},
        });
        if ktx2 {
            material["extensions"] = json!({"KHR_materials_anisotropy": {
                "anisotropyStrength": 1.0,
                "anisotropyTexture": {"index": index(Texture::Anisotropy)},
            }});
        }
        if !levels[0].occlusion.is_empty() {
            material["occlusionTexture"] = json!({"index": index(Texture::MetallicRoughness)});
        }
        material_json.push(material);
        meshes.push(json!({"name": name, "primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TANGENT": 2, "TEXCOORD_0": 4 + m},
            "indices": 3,
            "material": m,
        }]}));
        let mut node = json!({"mesh": m, "name": name});
        if m > 0 {
            node["translation"] = json!([m as f32 * PLANE_SPACING, 0.0, 0.0]);
        }
        nodes.push(node);
    }
    let mut json = json!({
        "asset": {"version": "2.0", "generator": format!("matmip {}", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": material_json,
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497}],
        "textures": texture_json,
        "images": images,
        "accessors": accessors,
        "bufferViews": bin.views,
        "buffers": [{"byteLength": bin.data.len()}],
    });
    match options.images {
        PlaneImages::Ktx2 { fallback_png } => {
            json["extensionsUsed"] = json!(["KHR_texture_basisu", "KHR_materials_anisotropy"]);
            if !fallback_png {
                json["extensionsRequired"] = json!(["KHR_texture_basisu"]);
            }
        }
        PlaneImages::Png => {}
    }
    Ok(Document {
        json,
        bin: bin.data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fields of a JSON object.
    fn keys(v: &serde_json::Value) -> Vec<String> {
        v.as_object()
            .map(|o| o.keys().cloned().collect())
            .unwrap_or_default()
    }
    use crate::material::procedural::{generate, Pattern};

    #[test]
    fn plain_png_planes_have_level_0_and_no_extension() {
        let materials: Vec<(String, Vec<Material>)> = [Pattern::Bricks, Pattern::Rock]
            .iter()
            .map(|&p| (p.name().to_string(), vec![generate(p, 16, 16, 1)]))
            .collect();
        let options = PlaneOptions {
            repeats: 2.0,
            images: PlaneImages::Png,
            zstd: false,
            uastc_level: UastcLevel::Fastest,
        };
        let document = material_planes(&materials, &options).expect("planes");
        let json = &document.json;
        assert_eq!(json["materials"].as_array().map(Vec::len), Some(2));
        assert_eq!(json["textures"].as_array().map(Vec::len), Some(6));
        assert_eq!(json["nodes"][1]["translation"][0], json!(PLANE_SPACING));
        assert!(!keys(json).contains(&"extensionsUsed".to_string()));
        assert_eq!(json["materials"][1]["normalTexture"]["index"], 4);
        assert!(json["images"]
            .as_array()
            .is_some_and(|i| i.iter().all(|i| i["mimeType"] == "image/png")));
    }
}
