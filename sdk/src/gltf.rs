//! glTF 2.0 of a material on a plane: a file to drop into any viewer, with
//! the whole mip chain in each texture.
//!
//! The plane is a 1 m square (Y up) whose texture repeats `repeats` times
//! per side. Its material uses:
//! - baseColorTexture: base color, sRGB;
//! - normalTexture: the normal (OpenGL convention, as glTF has it);
//! - metallicRoughnessTexture: G the anisotropy base roughness, B metallic,
//!   and R the ambient occlusion, which is then also the occlusionTexture
//!   (glTF's packed ORM) when the material has an occlusion map;
//! - `KHR_materials_anisotropy`: the anisotropy map (RG direction, B
//!   strength) with anisotropyStrength 1, so the roughness tensor's
//!   stretch shows.
//!
//! Every texture is a UASTC KTX2 image under `KHR_texture_basisu`
//! ([`crate::material::basisu`]) holding matmip's levels, so viewers never
//! make their own mips (a PNG of level 0 can be added as each texture's
//! core source, for viewers without KTX2). The vertices carry tangents,
//! which normal and anisotropy maps need.

use rayon::prelude::*;
use serde_json::{json, Value};

use crate::error::{Error, Result};
use crate::material::basisu::{uastc_ktx2, Rgba8};
use crate::material::ktx2::UastcLevel;
use crate::material::{map_values, occlusion_or_none, LevelMap, Material, NormalConvention};

/// How the plane is written.
#[derive(Clone, Debug)]
pub struct PlaneOptions {
    /// The material's name in the file.
    pub name: String,
    /// Texture repeats across each side of the plane.
    pub repeats: f32,
    /// Zstandard-supercompress the KTX2 levels.
    pub zstd: bool,
    /// The UASTC encoder's level.
    pub uastc_level: UastcLevel,
    /// Also a PNG of level 0 of each texture, as the texture's core source,
    /// for viewers without KTX2 (which then make their own mips); the KTX2
    /// image stays the `KHR_texture_basisu` source, and the extension is
    /// then used but not required.
    pub fallback_png: bool,
}

/// A glTF document: its JSON and its one binary buffer.
pub struct Document {
    pub json: Value,
    pub bin: Vec<u8>,
}

/// The textures of the plane's material, in the order the JSON names them.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Texture {
    BaseColor,
    Normal,
    MetallicRoughness,
    Anisotropy,
}

impl Texture {
    const ALL: [Texture; 4] = [
        Texture::BaseColor,
        Texture::Normal,
        Texture::MetallicRoughness,
        Texture::Anisotropy,
    ];

    /// `level` as this texture stores it.
    fn image(self, level: &Material) -> Rgba8 {
        let gl = NormalConvention::Gl;
        let map = |m: LevelMap| Rgba8::of_map(level, m, gl);
        match self {
            Texture::BaseColor => map(LevelMap::BaseColor),
            Texture::Normal => map(LevelMap::Normal),
            Texture::Anisotropy => map(LevelMap::Anisotropy),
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

    /// The KTX2 file of this texture over `levels`.
    fn ktx2(self, levels: &[Material], options: &PlaneOptions) -> Result<Vec<u8>> {
        let images: Vec<Rgba8> = levels.iter().map(|l| self.image(l)).collect();
        let srgb = self == Texture::BaseColor;
        uastc_ktx2(&images, srgb, 3, options.zstd, options.uastc_level)
    }
}

/// The plane with the material whose chain is `levels` (level 0 first).
pub fn material_plane(levels: &[Material], options: &PlaneOptions) -> Result<Document> {
    if levels.is_empty() {
        return Err(Error::InvalidArgument(
            "a glTF plane needs at least level 0".into(),
        ));
    }
    let images: Vec<Vec<u8>> = Texture::ALL
        .par_iter()
        .map(|t| t.ktx2(levels, options))
        .collect::<Result<_>>()?;
    let fallbacks: Vec<Vec<u8>> = if options.fallback_png {
        Texture::ALL
            .par_iter()
            .map(|t| png_of(&t.image(&levels[0])))
            .collect::<Result<_>>()?
    } else {
        vec![]
    };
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
        bin.floats(&[0.0, 0.0, r, 0.0, r, r, 0.0, r], 34962),
        bin.indices(&[0, 2, 1, 0, 3, 2]),
    ];
    let accessor = |view: usize, kind: &str, count: usize| json!({"bufferView": view, "componentType": 5126, "count": count, "type": kind});
    let mut position = accessor(views[0], "VEC3", 4);
    position["min"] = json!([-0.5, 0.0, -0.5]);
    position["max"] = json!([0.5, 0.0, 0.5]);
    let accessors = json!([
        position,
        accessor(views[1], "VEC3", 4),
        accessor(views[2], "VEC4", 4),
        accessor(views[3], "VEC2", 4),
        {"bufferView": views[4], "componentType": 5123, "count": 6, "type": "SCALAR"},
    ]);
    let mut image_json: Vec<Value> = images
        .iter()
        .map(|bytes| json!({"bufferView": bin.bytes(bytes, None), "mimeType": "image/ktx2"}))
        .collect();
    image_json.extend(
        fallbacks
            .iter()
            .map(|bytes| json!({"bufferView": bin.bytes(bytes, None), "mimeType": "image/png"})),
    );
    let textures: Vec<Value> = (0..images.len())
        .map(|i| {
            let mut texture =
                json!({"sampler": 0, "extensions": {"KHR_texture_basisu": {"source": i}}});
            if options.fallback_png {
                texture["source"] = json!(images.len() + i);
            }
            texture
        })
        .collect();
    let index = |t: Texture| Texture::ALL.iter().position(|&u| u == t).unwrap_or(0);
    let mut material = json!({
        "name": options.name,
        "pbrMetallicRoughness": {
            "baseColorTexture": {"index": index(Texture::BaseColor)},
            "metallicRoughnessTexture": {"index": index(Texture::MetallicRoughness)},
        },
        "normalTexture": {"index": index(Texture::Normal)},
        "extensions": {"KHR_materials_anisotropy": {
            "anisotropyStrength": 1.0,
            "anisotropyTexture": {"index": index(Texture::Anisotropy)},
        }},
    });
    if !levels[0].occlusion.is_empty() {
        material["occlusionTexture"] = json!({"index": index(Texture::MetallicRoughness)});
    }
    let json = json!({
        "asset": {"version": "2.0", "generator": format!("matmip {}", env!("CARGO_PKG_VERSION"))},
        "extensionsUsed": ["KHR_texture_basisu", "KHR_materials_anisotropy"],
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": options.name}],
        "meshes": [{"name": options.name, "primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TANGENT": 2, "TEXCOORD_0": 3},
            "indices": 4,
            "material": 0,
        }]}],
        "materials": [material],
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497}],
        "textures": textures,
        "images": image_json,
        "accessors": accessors,
        "bufferViews": bin.views,
        "buffers": [{"byteLength": bin.data.len()}],
    });
    let mut json = json;
    if !options.fallback_png {
        json["extensionsRequired"] = json!(["KHR_texture_basisu"]);
    }
    Ok(Document {
        json,
        bin: bin.data,
    })
}

/// An 8-bit RGB PNG of `image` (its alpha dropped).
fn png_of(image: &Rgba8) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let rgb: Vec<u8> = image
        .texels
        .chunks_exact(4)
        .flat_map(|t| [t[0], t[1], t[2]])
        .collect();
    let mut out = vec![];
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(
            &rgb,
            image.width,
            image.height,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| Error::Internal(format!("PNG fallback image: {e}")))?;
    Ok(out)
}

impl Document {
    /// The binary glTF (GLB): header, JSON chunk, BIN chunk.
    pub fn to_glb(&self) -> Vec<u8> {
        let mut json = serde_json::to_vec(&self.json).unwrap_or_default();
        pad(&mut json, b' ');
        let mut bin = self.bin.clone();
        pad(&mut bin, 0);
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend(b"glTF");
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        for (chunk, kind) in [(&json, b"JSON"), (&bin, b"BIN\0")] {
            out.extend((chunk.len() as u32).to_le_bytes());
            out.extend(kind);
            out.extend(chunk.iter());
        }
        out
    }

    /// The JSON of a `.gltf` whose buffer is the file `bin_uri` beside it.
    pub fn to_gltf(&self, bin_uri: &str) -> Vec<u8> {
        let mut json = self.json.clone();
        json["buffers"][0]["uri"] = json!(bin_uri);
        serde_json::to_vec_pretty(&json).unwrap_or_default()
    }
}

/// Pads `bytes` with `fill` to a multiple of 4 bytes, as GLB chunks and
/// buffer views want.
fn pad(bytes: &mut Vec<u8>, fill: u8) {
    while !bytes.len().is_multiple_of(4) {
        bytes.push(fill);
    }
}

/// The one binary buffer and its views.
#[derive(Default)]
struct Buffer {
    data: Vec<u8>,
    views: Vec<Value>,
}

impl Buffer {
    /// Appends `bytes` (4-byte aligned) as a view, for `target` if given.
    fn bytes(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        pad(&mut self.data, 0);
        let mut view =
            json!({"buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len()});
        if let Some(target) = target {
            view["target"] = json!(target);
        }
        self.data.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }

    fn floats(&mut self, values: &[f32], target: u32) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.bytes(&bytes, Some(target))
    }

    fn indices(&mut self, values: &[u16]) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.bytes(&bytes, Some(34963))
    }
}
