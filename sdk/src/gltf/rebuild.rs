//! An existing glTF's materials rebuilt with matmip's chains: each
//! material's normal and metallicRoughness textures become one chain (by
//! MIPNet or the chosen filter), its baseColor and occlusion textures box
//! chains, every one written as a UASTC KTX2 image with all its levels under
//! `KHR_texture_basisu`, and the roughness tensor as
//! `KHR_materials_anisotropy`.
//!
//! Everything else passes through as it was read: meshes, buffers, the
//! original images (now unused unless another texture uses them), other
//! extensions and extras. New bytes go into buffer 0 (the GLB BIN chunk, or
//! a new first buffer when the input has none). A texture used by several
//! materials is rebuilt once.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Instant;

use rayon::prelude::*;
use serde_json::{json, Value};

use super::container::{pad, Document, GltfFile};
use super::textures::{png_of, Texture};
use crate::backend::Backend;
use crate::error::{Error, Result};
use crate::material::basisu::Rgba8;
use crate::material::ktx2::UastcLevel;
use crate::material::{
    next_level_size, quantise, srgb_to_linear, Material, RoughnessTensor, MAX_SIZE,
};
use crate::mip::{box_next, Method};

/// How the rebuilt textures are written.
#[derive(Clone, Debug)]
pub struct RebuildOptions {
    /// Zstandard-supercompress the KTX2 levels.
    pub zstd: bool,
    pub uastc_level: UastcLevel,
    /// Also a PNG of each new texture's level 0 as its core source, for
    /// viewers without KTX2; `KHR_texture_basisu` is then not required.
    pub fallback_png: bool,
}

/// What happened to one material.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MaterialReport {
    pub index: usize,
    pub name: String,
    /// Whether its textures were rebuilt (else it passed through as it was).
    pub rebuilt: bool,
    /// The texture roles written for it.
    pub textures: Vec<&'static str>,
    /// The size of its normal/metallicRoughness chain's level 0.
    pub size: Option<(u32, u32)>,
    /// Levels of that chain.
    pub levels: usize,
    /// Textures it shares with an earlier material, which were not rebuilt again.
    pub shared: Vec<&'static str>,
    /// The wrap modes (S, T) of the surface textures' sampler: chains never
    /// read across a border, so they are reported, not used.
    pub wrap: Option<[&'static str; 2]>,
    pub notices: Vec<String>,
    /// Seconds building the chains and encoding UASTC (PNG fallbacks included).
    pub filter_seconds: f64,
    pub uastc_seconds: f64,
}

/// A rebuilt glTF: the document to write and what was done per material.
pub struct Rebuilt {
    pub document: Document,
    pub materials: Vec<MaterialReport>,
    /// The relative URIs of the files the document still refers to (buffers
    /// and images beside the input), to be copied when it is written elsewhere.
    pub external_uris: Vec<String>,
}

/// A material's texture reference: the texture and its textureInfo.
#[derive(Clone)]
struct TextureRef {
    texture: usize,
    image: usize,
    info: Value,
}

impl TextureRef {
    /// The texture coordinates it samples with: texCoord and KHR_texture_transform.
    fn mapping(&self) -> (Value, Value) {
        (
            self.info.get("texCoord").cloned().unwrap_or(json!(0)),
            self.info
                .pointer("/extensions/KHR_texture_transform")
                .cloned()
                .unwrap_or(Value::Null),
        )
    }

    /// A textureInfo of `texture` that samples as this one does: its
    /// texCoord, extensions (KHR_texture_transform) and extras, with the
    /// occlusion strength when it has one (a normal scale is folded into
    /// the texels, so it is never kept).
    fn info_for(&self, texture: usize) -> Value {
        let mut info = json!({"index": texture});
        for key in ["texCoord", "strength", "extensions", "extras"] {
            if let Some(v) = self.info.get(key) {
                info[key] = v.clone();
            }
        }
        info
    }
}

/// Which chain a texture comes from: the key under which a chain shared
/// by several materials is built once.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum ChainKey {
    /// Normal and metallicRoughness textures (either may be missing), with
    /// the normal scale and roughness/metallic factors folded in, and
    /// whether the metallicRoughness texture's R is the occlusion.
    Surface {
        normal: Option<usize>,
        metallic_roughness: Option<usize>,
        factors: [u32; 3],
        packed_occlusion: bool,
    },
    BaseColor(usize),
    Occlusion(usize),
}

/// The texture slots of one material that matmip rebuilds.
struct Plan {
    base_color: Option<TextureRef>,
    normal: Option<TextureRef>,
    metallic_roughness: Option<TextureRef>,
    occlusion: Option<TextureRef>,
    normal_scale: f32,
    roughness_factor: f32,
    metallic_factor: f32,
}

impl Plan {
    fn surface_key(&self) -> Option<ChainKey> {
        if self.normal.is_none() && self.metallic_roughness.is_none() {
            return None;
        }
        Some(ChainKey::Surface {
            normal: self.normal.as_ref().map(|t| t.texture),
            metallic_roughness: self.metallic_roughness.as_ref().map(|t| t.texture),
            factors: [
                self.normal_scale,
                self.roughness_factor,
                self.metallic_factor,
            ]
            .map(f32::to_bits),
            packed_occlusion: self.packed_occlusion(),
        })
    }

    /// The occlusion texture samples the metallicRoughness texture's image (glTF's packed ORM).
    fn packed_occlusion(&self) -> bool {
        match (&self.occlusion, &self.metallic_roughness) {
            (Some(o), Some(mr)) => o.image == mr.image && o.mapping() == mr.mapping(),
            _ => false,
        }
    }
}

/// A texture's sole image, when it is one matmip decodes (PNG, JPEG), or why not.
fn source_image(file: &GltfFile, texture: usize) -> std::result::Result<usize, String> {
    let t = file
        .array("textures")
        .get(texture)
        .ok_or_else(|| format!("textures[{texture}] does not exist"))?;
    if let Some(extensions) = t.get("extensions").and_then(Value::as_object) {
        if let Some(name) = extensions.keys().next() {
            return Err(format!(
                "textures[{texture}] has its image under {name}, which matmip does not decode"
            ));
        }
    }
    let image = t
        .get("source")
        .and_then(Value::as_u64)
        .ok_or_else(|| format!("textures[{texture}] has no source image"))?;
    Ok(image as usize)
}

/// The plan for material `index`, or why it passes through untouched.
fn plan(file: &GltfFile, material: &Value) -> std::result::Result<Plan, String> {
    if let Some(extensions) = material.get("extensions").and_then(Value::as_object) {
        for name in [
            "KHR_materials_anisotropy",
            "KHR_materials_pbrSpecularGlossiness",
        ] {
            if extensions.contains_key(name) {
                return Err(format!(
                    "it already uses {name}, which matmip does not read"
                ));
            }
        }
    }
    let slot = |pointer: &str| -> std::result::Result<Option<TextureRef>, String> {
        let Some(info) = material.pointer(pointer) else {
            return Ok(None);
        };
        let texture = info
            .get("index")
            .and_then(Value::as_u64)
            .ok_or_else(|| format!("{pointer} has no index"))? as usize;
        Ok(Some(TextureRef {
            texture,
            image: source_image(file, texture)?,
            info: info.clone(),
        }))
    };
    let number = |pointer: &str, default: f32| {
        material
            .pointer(pointer)
            .and_then(Value::as_f64)
            .map_or(default, |v| v as f32)
    };
    let plan = Plan {
        base_color: slot("/pbrMetallicRoughness/baseColorTexture")?,
        normal: slot("/normalTexture")?,
        metallic_roughness: slot("/pbrMetallicRoughness/metallicRoughnessTexture")?,
        occlusion: slot("/occlusionTexture")?,
        normal_scale: number("/normalTexture/scale", 1.0),
        roughness_factor: number("/pbrMetallicRoughness/roughnessFactor", 1.0),
        metallic_factor: number("/pbrMetallicRoughness/metallicFactor", 1.0),
    };
    let any = [
        &plan.base_color,
        &plan.normal,
        &plan.metallic_roughness,
        &plan.occlusion,
    ]
    .iter()
    .any(|t| t.is_some());
    if !any {
        return Err("it has no textures".into());
    }
    if let (Some(n), Some(mr)) = (&plan.normal, &plan.metallic_roughness) {
        if n.mapping() != mr.mapping() {
            return Err("its normal and metallicRoughness textures use different texture coordinates (texCoord or KHR_texture_transform); matmip needs them texel for texel".into());
        }
    }
    Ok(plan)
}

/// A decoded image: RGBA values in [0, 1] as stored (no color decoding).
struct Decoded {
    width: u32,
    height: u32,
    texels: Vec<[f32; 4]>,
}

/// Decodes image `image`, its size checked from its header first (a few
/// bytes can declare a huge image).
fn decode(file: &GltfFile, image: usize) -> Result<Decoded> {
    let bytes = file.image_bytes(image)?;
    let bad = |e: image::ImageError| file.invalid(format!("images[{image}]: {e}"));
    let reader = image::ImageReader::new(std::io::Cursor::new(&bytes))
        .with_guessed_format()
        .map_err(|e| file.invalid(format!("images[{image}]: {e}")))?;
    let (width, height) = reader.into_dimensions().map_err(bad)?;
    if !(1..=MAX_SIZE).contains(&width) || !(1..=MAX_SIZE).contains(&height) {
        return Err(Error::BadSize {
            path: PathBuf::from(format!("{} images[{image}]", file.path.display())),
            width,
            height,
            max: MAX_SIZE,
        });
    }
    let decoded = image::load_from_memory(&bytes).map_err(bad)?.into_rgba32f();
    Ok(Decoded {
        width: decoded.width(),
        height: decoded.height(),
        texels: decoded.pixels().map(|p| p.0).collect(),
    })
}

/// The textures of one chain, encoded: (texture, KTX2, PNG fallback).
type Encoded = Vec<(Texture, Vec<u8>, Option<Vec<u8>>)>;

/// Encodes `images` (each texture's levels) as KTX2 and, with fallbacks, PNG.
fn encode(images: Vec<(Texture, Vec<Rgba8>, bool)>, options: &RebuildOptions) -> Result<Encoded> {
    images
        .into_par_iter()
        .map(|(texture, levels, alpha)| {
            let ktx2 = texture.ktx2(&levels, alpha, options.zstd, options.uastc_level)?;
            let png = match options.fallback_png {
                true => Some(png_of(&levels[0], alpha)?),
                false => None,
            };
            Ok((texture, ktx2, png))
        })
        .collect()
}

/// The surface chain: normal and roughness/metallic (and a packed
/// occlusion) as a material, filtered by `method`.
fn surface_chain(
    file: &GltfFile,
    plan: &Plan,
    backend: &Backend,
    method: &Method,
    notices: &mut Vec<String>,
) -> Result<Vec<Material>> {
    let normal = plan
        .normal
        .as_ref()
        .map(|t| decode(file, t.image))
        .transpose()?;
    let mr = plan
        .metallic_roughness
        .as_ref()
        .map(|t| decode(file, t.image))
        .transpose()?;
    let (width, height) = match (&normal, &mr) {
        (Some(n), Some(m)) if (n.width, n.height) != (m.width, m.height) => {
            return Err(file.invalid(format!(
                "the normal texture is {}x{} and the metallicRoughness texture {}x{}: matmip needs them texel for texel",
                n.width, n.height, m.width, m.height
            )))
        }
        (Some(d), _) | (None, Some(d)) => (d.width, d.height),
        (None, None) => return Err(file.invalid("a surface chain without textures")),
    };
    let mut m = Material::flat(width, height);
    if let Some(n) = &normal {
        let s = plan.normal_scale;
        m.normal = n
            .texels
            .iter()
            .map(|t| {
                let v = glam::Vec3::new(
                    (2.0 * t[0] - 1.0) * s,
                    (2.0 * t[1] - 1.0) * s,
                    2.0 * t[2] - 1.0,
                );
                v.normalize_or(glam::Vec3::Z).to_array()
            })
            .collect();
    }
    let (rf, mf) = (plan.roughness_factor, plan.metallic_factor);
    match &mr {
        Some(d) => {
            m.roughness = d
                .texels
                .iter()
                .map(|t| RoughnessTensor::from_perceptual(t[1] * rf))
                .collect();
            m.metallic = d
                .texels
                .iter()
                .map(|t| (t[2] * mf).clamp(0.0, 1.0))
                .collect();
            if plan.packed_occlusion() {
                m.occlusion = d.texels.iter().map(|t| t[0]).collect();
            }
        }
        None => {
            notices.push(format!(
                "no metallicRoughness texture: one is made from roughnessFactor {rf} and metallicFactor {mf}"
            ));
            m.roughness = vec![RoughnessTensor::from_perceptual(rf); m.texels()];
            m.metallic = vec![mf.clamp(0.0, 1.0); m.texels()];
        }
    }
    Ok(backend.pyramid(method, m, &mut |_, _| {})?.levels)
}

/// The box chain of one RGBA image's channels, each a level's values.
fn box_channels(
    d: &Decoded,
    channels: usize,
    linear: impl Fn(usize, f32) -> f32,
) -> Vec<(u32, u32, Vec<Vec<f32>>)> {
    let level0: Vec<Vec<f32>> = (0..channels)
        .map(|c| d.texels.iter().map(|t| linear(c, t[c])).collect())
        .collect();
    let mut out = vec![(d.width, d.height, level0)];
    while let Some((w, h, level)) = out.last().filter(|(w, h, _)| *w > 1 || *h > 1) {
        let next = level.iter().map(|v| box_next(v, *w, *h)).collect();
        let (nw, nh) = next_level_size(*w, *h);
        out.push((nw, nh, next));
    }
    out
}

/// The base color's box chain as RGBA images (alpha kept when any is below 1).
fn base_color_images(file: &GltfFile, image: usize) -> Result<(Vec<Rgba8>, bool)> {
    let d = decode(file, image)?;
    let alpha = d.texels.iter().any(|t| t[3] < 1.0);
    let levels = box_channels(&d, 4, |c, v| if c < 3 { srgb_to_linear(v) } else { v });
    let images = levels
        .into_iter()
        .map(|(w, h, v)| {
            let mut m = Material::flat(w, h);
            m.base_color = (0..m.texels())
                .map(|i| [v[0][i], v[1][i], v[2][i]])
                .collect();
            let mut image = Texture::BaseColor.image(&m);
            for (t, &a) in image.texels.chunks_exact_mut(4).zip(&v[3]) {
                t[3] = quantise(a, 8) as u8;
            }
            image
        })
        .collect();
    Ok((images, alpha))
}

/// The occlusion texture's box chain (its R).
fn occlusion_images(file: &GltfFile, image: usize) -> Result<Vec<Rgba8>> {
    let d = decode(file, image)?;
    let levels = box_channels(&d, 1, |_, v| v);
    Ok(levels
        .into_iter()
        .map(|(w, h, mut v)| {
            let mut m = Material::flat(w, h);
            m.occlusion = v.remove(0);
            Texture::Occlusion.image(&m)
        })
        .collect())
}

/// The document being edited: its JSON, buffer 0's bytes, and the textures made so far.
struct Editor {
    json: Value,
    bin: Vec<u8>,
    /// (chain, texture) -> the new texture's index.
    made: HashMap<(ChainKey, Texture), usize>,
    /// sampler (or none) -> the sampler the new textures use.
    samplers: HashMap<Option<u64>, Option<usize>>,
}

/// The top-level array `name` of `json`, taken out of it (empty when it is
/// missing or not an array), to be put back by the caller.
fn take_array(json: &mut Value, name: &str) -> Vec<Value> {
    match json[name].take() {
        Value::Array(list) => list,
        _ => vec![],
    }
}

impl Editor {
    /// Appends `value` to the top-level array `array`; its index.
    fn push(&mut self, array: &str, value: Value) -> usize {
        let mut list = take_array(&mut self.json, array);
        list.push(value);
        let index = list.len() - 1;
        self.json[array] = Value::Array(list);
        index
    }

    /// A view of `bytes` in buffer 0.
    fn view(&mut self, bytes: &[u8]) -> usize {
        pad(&mut self.bin, 0);
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.push(
            "bufferViews",
            json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}),
        )
    }

    /// The sampler for a texture rebuilt from one using `original`: the
    /// same one, or a copy that filters between mip levels when it did not.
    fn sampler(&mut self, original: Option<u64>) -> Option<usize> {
        if let Some(s) = self.samplers.get(&original) {
            return *s;
        }
        let made = original.map(|i| {
            let sampler = self.json["samplers"][i as usize].clone();
            let mipmapped = sampler
                .get("minFilter")
                .and_then(Value::as_u64)
                .is_none_or(|f| (9984..=9987).contains(&f));
            if mipmapped {
                i as usize
            } else {
                let mut copy = sampler;
                copy["minFilter"] = json!(9987);
                self.push("samplers", copy)
            }
        });
        self.samplers.insert(original, made);
        made
    }

    /// Adds the encoded textures of chain `key` (the sampler taken from
    /// texture `like`) and returns each one's new index.
    fn add(&mut self, key: &ChainKey, encoded: Encoded, like: usize) -> Vec<(Texture, usize)> {
        let original = self.json["textures"][like]
            .get("sampler")
            .and_then(Value::as_u64);
        let sampler = self.sampler(original);
        let mut out = vec![];
        for (texture, ktx2, png) in encoded {
            let view = self.view(&ktx2);
            let image = self.push(
                "images",
                json!({"bufferView": view, "mimeType": "image/ktx2"}),
            );
            let mut t = json!({"extensions": {"KHR_texture_basisu": {"source": image}}});
            if let Some(s) = sampler {
                t["sampler"] = json!(s);
            }
            if let Some(png) = png {
                let view = self.view(&png);
                t["source"] = json!(self.push(
                    "images",
                    json!({"bufferView": view, "mimeType": "image/png"})
                ));
            }
            let index = self.push("textures", t);
            self.made.insert((key.clone(), texture), index);
            out.push((texture, index));
        }
        out
    }

    /// Adds `name` to the top-level list `list` once.
    fn declare(&mut self, list: &str, name: &str) {
        let mut names = take_array(&mut self.json, list);
        if !names.iter().any(|n| n == name) {
            names.push(json!(name));
        }
        self.json[list] = Value::Array(names);
    }
}

/// Moves every buffer one index up for a new buffer 0: the references of
/// the first `views` buffer views (the input's), and those of the meshopt
/// extensions inside them.
fn make_room_for_buffer_0(json: &mut Value, views: usize) {
    let shift = |v: &mut Value| {
        if let Some(b) = v.get("buffer").and_then(Value::as_u64) {
            v["buffer"] = json!(b + 1);
        }
    };
    if let Some(all) = json.get_mut("bufferViews").and_then(Value::as_array_mut) {
        for view in all.iter_mut().take(views) {
            shift(view);
            if let Some(extensions) = view.get_mut("extensions").and_then(Value::as_object_mut) {
                extensions.values_mut().for_each(shift);
            }
        }
    }
    let buffers = json["buffers"]
        .as_array_mut()
        .map(std::mem::take)
        .unwrap_or_default();
    json["buffers"] = Value::Array([vec![json!({"byteLength": 0})], buffers].concat());
}

/// Rebuilds every material of `file` whose textures matmip can read, with
/// `method` on `backend`; `progress(done, total, name)` is called before
/// each material and once at the end.
pub fn rebuild(
    file: &GltfFile,
    backend: &Backend,
    method: &Method,
    options: &RebuildOptions,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Rebuilt> {
    let bin = match file.glb_bin {
        true => file.buffers[0].clone(),
        false => vec![],
    };
    let input_views = file.array("bufferViews").len();
    let mut editor = Editor {
        json: file.json.clone(),
        bin,
        made: HashMap::new(),
        samplers: HashMap::new(),
    };
    let materials = file.array("materials").to_vec();
    let mut reports = vec![];
    for (index, material) in materials.iter().enumerate() {
        let name = material
            .get("name")
            .and_then(Value::as_str)
            .map_or_else(|| format!("material {index}"), str::to_string);
        progress(index, materials.len(), &name);
        let mut report = MaterialReport {
            index,
            name,
            rebuilt: false,
            textures: vec![],
            size: None,
            levels: 0,
            shared: vec![],
            wrap: None,
            notices: vec![],
            filter_seconds: 0.0,
            uastc_seconds: 0.0,
        };
        match plan(file, material) {
            Ok(plan) => {
                rebuild_material(
                    file,
                    &plan,
                    backend,
                    method,
                    options,
                    &mut editor,
                    &mut report,
                    index,
                )?;
                report.rebuilt = true;
            }
            Err(why) => report
                .notices
                .push(format!("passed through as it was: {why}")),
        }
        reports.push(report);
    }
    progress(materials.len(), materials.len(), "");
    if reports.iter().any(|r| r.rebuilt) {
        editor.declare("extensionsUsed", "KHR_texture_basisu");
        if reports
            .iter()
            .any(|r| r.textures.contains(&Texture::Anisotropy.role()))
        {
            editor.declare("extensionsUsed", "KHR_materials_anisotropy");
        }
        if !options.fallback_png {
            editor.declare("extensionsRequired", "KHR_texture_basisu");
        }
    }
    // New data needs a buffer 0 without a URI: the GLB's BIN chunk, or a
    // new first buffer ahead of a .gltf's own.
    if !file.glb_bin && !editor.bin.is_empty() {
        make_room_for_buffer_0(&mut editor.json, input_views);
    }
    if file.glb_bin || !editor.bin.is_empty() {
        pad(&mut editor.bin, 0);
        editor.json["buffers"][0]["byteLength"] = json!(editor.bin.len());
    }
    let mut external_uris: Vec<String> = ["buffers", "images"]
        .iter()
        .flat_map(|list| editor.json[*list].as_array().cloned().unwrap_or_default())
        .filter_map(|v| v.get("uri").and_then(Value::as_str).map(str::to_string))
        .filter(|uri| !uri.starts_with("data:"))
        .collect();
    external_uris.dedup();
    Ok(Rebuilt {
        document: Document {
            json: editor.json,
            bin: editor.bin,
        },
        materials: reports,
        external_uris,
    })
}

/// One of a material's chains and the textures it gives.
#[derive(Clone, Copy)]
enum Chain {
    Surface,
    BaseColor { image: usize },
    Occlusion { image: usize },
}

/// Each texture's levels (with whether its alpha is kept), and the
/// chain's level 0 size and level count for the surface chain.
type ChainImages = (
    Vec<(Texture, Vec<Rgba8>, bool)>,
    Option<((u32, u32), usize)>,
);

/// The chains of `plan`: (key, the texture whose sampler they take, their
/// textures, the chain).
fn chains(plan: &Plan) -> Vec<(ChainKey, usize, Vec<Texture>, Chain)> {
    let mut chains = vec![];
    if let Some(key) = plan.surface_key() {
        let like = plan.normal.as_ref().or(plan.metallic_roughness.as_ref());
        let mut textures = vec![Texture::MetallicRoughness];
        if plan.normal.is_some() {
            textures.extend([Texture::Normal, Texture::Anisotropy]);
        }
        chains.push((key, like.map_or(0, |t| t.texture), textures, Chain::Surface));
    }
    if let Some(t) = &plan.base_color {
        let chain = Chain::BaseColor { image: t.image };
        chains.push((
            ChainKey::BaseColor(t.texture),
            t.texture,
            vec![Texture::BaseColor],
            chain,
        ));
    }
    if let Some(t) = plan.occlusion.as_ref().filter(|_| !plan.packed_occlusion()) {
        let chain = Chain::Occlusion { image: t.image };
        chains.push((
            ChainKey::Occlusion(t.texture),
            t.texture,
            vec![Texture::Occlusion],
            chain,
        ));
    }
    chains
}

/// Builds `chain`'s levels of `textures`.
fn build(
    chain: Chain,
    textures: &[Texture],
    file: &GltfFile,
    plan: &Plan,
    backend: &Backend,
    method: &Method,
    notices: &mut Vec<String>,
) -> Result<ChainImages> {
    Ok(match chain {
        Chain::Surface => {
            let levels = surface_chain(file, plan, backend, method, notices)?;
            let size = ((levels[0].width, levels[0].height), levels.len());
            let images = textures
                .iter()
                .map(|&t| (t, levels.iter().map(|l| t.image(l)).collect(), false))
                .collect();
            (images, Some(size))
        }
        Chain::BaseColor { image } => {
            let (images, alpha) = base_color_images(file, image)?;
            (vec![(Texture::BaseColor, images, alpha)], None)
        }
        Chain::Occlusion { image } => {
            let images = occlusion_images(file, image)?;
            (vec![(Texture::Occlusion, images, false)], None)
        }
    })
}

/// Sets `value` at `path` under `root`, making the objects on the way.
fn set_at(root: &mut Value, path: &[&str], value: Value) {
    let mut at = root;
    for key in path {
        if !at.is_object() {
            *at = json!({});
        }
        at = &mut at[*key];
    }
    *at = value;
}

/// Removes `keys` from the object at `path` under `root`, if there is one.
fn remove_at(root: &mut Value, path: &[&str], keys: &[&str]) {
    let pointer: String = path.iter().map(|k| format!("/{k}")).collect();
    if let Some(object) = root.pointer_mut(&pointer).and_then(Value::as_object_mut) {
        for key in keys {
            object.remove(*key);
        }
    }
}

/// glTF's name of a wrap mode.
fn wrap_name(mode: Option<u64>) -> &'static str {
    match mode {
        Some(33071) => "clamp-to-edge",
        Some(33648) => "mirrored-repeat",
        _ => "repeat",
    }
}

/// The wrap modes of texture `texture`'s sampler (repeat without one).
fn wrap_of(file: &GltfFile, texture: usize) -> [&'static str; 2] {
    let sampler = file.array("textures")[texture]
        .get("sampler")
        .and_then(Value::as_u64)
        .and_then(|s| file.array("samplers").get(s as usize));
    let mode = |key: &str| sampler.and_then(|s| s.get(key)).and_then(Value::as_u64);
    [wrap_name(mode("wrapS")), wrap_name(mode("wrapT"))]
}

/// Builds (or reuses) the chains of material `index` and points its
/// textureInfos at the new textures.
#[allow(clippy::too_many_arguments)]
fn rebuild_material(
    file: &GltfFile,
    plan: &Plan,
    backend: &Backend,
    method: &Method,
    options: &RebuildOptions,
    editor: &mut Editor,
    report: &mut MaterialReport,
    index: usize,
) -> Result<()> {
    report.wrap = (plan.normal.as_ref())
        .or(plan.metallic_roughness.as_ref())
        .map(|t| wrap_of(file, t.texture));
    let mut made: Vec<(Texture, usize)> = vec![];
    // The chains not made for an earlier material, and their images.
    let mut built = vec![];
    let clock = Instant::now();
    for (key, like, textures, chain) in chains(plan) {
        let known: Vec<(Texture, usize)> = textures
            .iter()
            .filter_map(|&t| editor.made.get(&(key.clone(), t)).map(|&i| (t, i)))
            .collect();
        if known.len() == textures.len() {
            report.shared.extend(textures.iter().map(|t| t.role()));
            made.extend(known);
            continue;
        }
        let (images, size) = build(
            chain,
            &textures,
            file,
            plan,
            backend,
            method,
            &mut report.notices,
        )?;
        if let Some((size, levels)) = size {
            report.size = Some(size);
            report.levels = levels;
        }
        built.push((key, like, images));
    }
    report.filter_seconds = clock.elapsed().as_secs_f64();
    // Every texture of the material encoded at once, one thread each.
    let clock = Instant::now();
    let counts: Vec<usize> = built.iter().map(|(_, _, images)| images.len()).collect();
    let mut encoded = encode(
        built
            .iter_mut()
            .flat_map(|(_, _, images)| images.drain(..))
            .collect(),
        options,
    )?;
    report.uastc_seconds = clock.elapsed().as_secs_f64();
    for ((key, like, _), count) in built.iter().zip(counts) {
        let rest = encoded.split_off(count);
        made.extend(editor.add(key, std::mem::replace(&mut encoded, rest), *like));
    }
    let material = &mut editor.json["materials"][index];
    let info = |slot: &Option<TextureRef>, new: usize| {
        slot.as_ref()
            .map_or(json!({"index": new}), |t| t.info_for(new))
    };
    // The surface chain's textures sample as its normal (or metallicRoughness) texture does.
    let surface = plan.normal.clone().or(plan.metallic_roughness.clone());
    let pbr = "pbrMetallicRoughness";
    for &(texture, new) in &made {
        report.textures.push(texture.role());
        match texture {
            Texture::BaseColor => set_at(
                material,
                &[pbr, "baseColorTexture"],
                info(&plan.base_color, new),
            ),
            Texture::Normal => set_at(material, &["normalTexture"], info(&plan.normal, new)),
            Texture::MetallicRoughness => {
                let mut mr = info(&surface, new);
                remove_at(&mut mr, &[], &["strength"]);
                set_at(material, &[pbr, "metallicRoughnessTexture"], mr);
                // The factors are folded into the texels.
                remove_at(material, &[pbr], &["roughnessFactor", "metallicFactor"]);
                if plan.packed_occlusion() {
                    set_at(material, &["occlusionTexture"], info(&plan.occlusion, new));
                }
            }
            Texture::Occlusion => {
                set_at(material, &["occlusionTexture"], info(&plan.occlusion, new))
            }
            Texture::Anisotropy => {
                let mut anisotropy = info(&surface, new);
                remove_at(&mut anisotropy, &[], &["strength"]);
                let extension = json!({"anisotropyStrength": 1.0, "anisotropyTexture": anisotropy});
                set_at(
                    material,
                    &["extensions", "KHR_materials_anisotropy"],
                    extension,
                );
            }
        }
    }
    report.textures.sort();
    report.shared.sort();
    Ok(())
}
