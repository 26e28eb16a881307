//! The material model: one PBR material as planes of linear, decoded texels,
//! plus loading from a folder of maps and writing levels back out.

#[cfg(feature = "basisu")]
pub mod basisu;
mod color;
mod convention;
pub mod ktx2;
mod level_map;
mod load;
mod naming;
mod png_out;
pub mod procedural;
mod raster;
mod rows;
pub use rows::MapHeader;
mod write;

pub use color::{linear_to_srgb, luminance, srgb_to_linear, BT709};
pub use convention::{detect_convention, ConventionEvidence, NormalConvention};
pub use level_map::LevelMap;
pub(crate) use load::unit;
pub use load::{
    find_maps, load_folder, FolderMaps, FolderReader, FoundMap, LoadOptions, LoadReport,
};
pub use naming::{classify, MapKind};
#[cfg(any(feature = "capi", feature = "basisu"))]
pub(crate) use raster::quantise;
pub(crate) use raster::read_input;
pub use raster::{read as read_map, Raster};
#[cfg(feature = "capi")]
pub(crate) use write::ktx2_file;
pub(crate) use write::map_values;
#[cfg(feature = "basisu")]
pub(crate) use write::occlusion_or_none;
pub use write::{
    check_output_dir, write_atomically, write_levels, write_material, written_maps, OutputFormat,
    OutputSet, PngCompression, PngDepth, StreamedLevels, WriteOptions, WrittenFile,
};

/// Height of the material plane above its mean at height-map value `h`,
/// in level-0 plane units (the renderers' geometry and MIPNet's h' input).
pub fn displacement(h: f32) -> f32 {
    crate::shader_ids::HEIGHT_SCALE * (h - 0.5)
}

/// Serialises a path as text, with U+FFFD for bytes that are not UTF-8
/// (serde refuses such paths, and a report must never fail on a file name).
pub fn serialize_path<S: serde::Serializer>(
    path: &std::path::Path,
    serializer: S,
) -> Result<S::Ok, S::Error> {
    serializer.serialize_str(&path.to_string_lossy())
}

/// [`serialize_path`] for a list of paths.
pub fn serialize_paths<S: serde::Serializer>(
    paths: &[std::path::PathBuf],
    serializer: S,
) -> Result<S::Ok, S::Error> {
    serializer.collect_seq(paths.iter().map(|p| p.to_string_lossy()))
}

/// Smallest perceptual roughness: alpha >= EPS = 0.045^2 (docs/mipnet.md).
pub const MIN_ROUGHNESS: f32 = 0.045;
/// Smallest linear roughness alpha.
pub const ALPHA_EPS: f32 = MIN_ROUGHNESS * MIN_ROUGHNESS;
/// Largest width or height accepted.
pub const MAX_SIZE: u32 = 16384;

/// Defaults for maps a folder lacks (each reported as a notice when used).
pub mod defaults {
    /// Base color: sRGB 0.5 grey, stored linear.
    pub const BASE_COLOR_SRGB: f32 = 0.5;
    /// Perceptual roughness.
    pub const ROUGHNESS: f32 = 0.5;
    /// Metallic: dielectric.
    pub const METALLIC: f32 = 0.0;
    /// Height: mid-level, i.e. flat.
    pub const HEIGHT: f32 = 0.5;
    /// Normal: flat, straight up.
    pub const NORMAL: [f32; 3] = [0.0, 0.0, 1.0];
}

/// The roughness of a texel as the symmetric 2x2 tensor S = [[a, c], [c, b]]
/// in the tangent frame, in linear-roughness (alpha) units. Isotropic alpha is
/// a = b = alpha, c = 0. Averaging S is how mips and filtering blend roughness.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct RoughnessTensor {
    pub a: f32,
    pub b: f32,
    pub c: f32,
}

impl RoughnessTensor {
    /// Isotropic tensor of linear roughness `alpha`.
    pub fn isotropic(alpha: f32) -> Self {
        RoughnessTensor {
            a: alpha,
            b: alpha,
            c: 0.0,
        }
    }

    /// Isotropic tensor from perceptual roughness r (alpha = r^2, r clamped to [0.045, 1]).
    pub fn from_perceptual(r: f32) -> Self {
        let r = r.clamp(MIN_ROUGHNESS, 1.0);
        Self::isotropic(r * r)
    }

    /// The isotropic perceptual roughness engines without anisotropy take:
    /// r_iso = det(S)^(1/4), the geometric mean of the two eigen-roughnesses.
    /// For an isotropic S it is exactly sqrt(alpha).
    pub fn perceptual_isotropic(&self) -> f32 {
        let det = (self.a * self.b - self.c * self.c).max(ALPHA_EPS * ALPHA_EPS);
        det.sqrt().sqrt()
    }
}

/// One PBR material (or one mip level of it). Planes are row-major, `width *
/// height` texels; color is linear; normals are unit vectors in tangent
/// space in the GL convention (+Y towards the top of the image).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub width: u32,
    pub height: u32,
    /// Linear RGB base color.
    pub base_color: Vec<[f32; 3]>,
    /// Unit tangent-space normals (GL convention).
    pub normal: Vec<[f32; 3]>,
    /// Roughness tensor per texel.
    pub roughness: Vec<RoughnessTensor>,
    /// Metalness in [0, 1].
    pub metallic: Vec<f32>,
    /// Height in [0, 1].
    pub height_map: Vec<f32>,
    /// Ambient occlusion in [0, 1] (1: unoccluded), or empty when the
    /// material has no occlusion map. The filters never see it: every chain
    /// box filters it beside the other maps ([`crate::mip::box_occlusion`]).
    pub occlusion: Vec<f32>,
}

impl Material {
    /// A material of one constant texel everywhere.
    pub fn constant(
        width: u32,
        height: u32,
        base_color: [f32; 3],
        normal: [f32; 3],
        roughness: RoughnessTensor,
        metallic: f32,
        h: f32,
    ) -> Self {
        let n = width as usize * height as usize;
        Material {
            width,
            height,
            base_color: vec![base_color; n],
            normal: vec![normal; n],
            roughness: vec![roughness; n],
            metallic: vec![metallic; n],
            height_map: vec![h; n],
            occlusion: vec![],
        }
    }

    /// A flat mid-grey dielectric: linear 0.5 grey, normal (0, 0, 1), the
    /// default roughness, metallic 0, height 0.5; a start to paint texels on.
    pub fn flat(width: u32, height: u32) -> Self {
        Material::constant(
            width,
            height,
            [0.5; 3],
            [0.0, 0.0, 1.0],
            RoughnessTensor::default(),
            0.0,
            0.5,
        )
    }

    /// Number of texels.
    pub fn texels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Puts the rows of `below` (of the same width) under this material's.
    pub fn append_rows(&mut self, below: Material) {
        debug_assert_eq!(self.width, below.width);
        self.height += below.height;
        self.base_color.extend(below.base_color);
        self.normal.extend(below.normal);
        self.roughness.extend(below.roughness);
        self.metallic.extend(below.metallic);
        self.height_map.extend(below.height_map);
        self.occlusion.extend(below.occlusion);
    }

    /// The `w x h` texels from `(x0, y0)`; the rectangle must lie inside the map.
    pub fn crop(&self, x0: u32, y0: u32, w: u32, h: u32) -> Material {
        assert!(
            x0 + w <= self.width && y0 + h <= self.height,
            "crop {w}x{h} at ({x0}, {y0}) outside a {}x{} map",
            self.width,
            self.height
        );
        let index = |i: usize| {
            (y0 as usize + i / w as usize) * self.width as usize + x0 as usize + i % w as usize
        };
        let n = w as usize * h as usize;
        Material {
            width: w,
            height: h,
            base_color: (0..n).map(|i| self.base_color[index(i)]).collect(),
            normal: (0..n).map(|i| self.normal[index(i)]).collect(),
            roughness: (0..n).map(|i| self.roughness[index(i)]).collect(),
            metallic: (0..n).map(|i| self.metallic[index(i)]).collect(),
            height_map: (0..n).map(|i| self.height_map[index(i)]).collect(),
            occlusion: if self.occlusion.is_empty() {
                vec![]
            } else {
                (0..n).map(|i| self.occlusion[index(i)]).collect()
            },
        }
    }
}

/// How operators that read neighbouring texels treat the border.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub enum EdgeMode {
    /// Wrap around: the map tiles (the default: material textures tile).
    #[default]
    Repeat,
    /// Repeat the border texel: the map does not tile.
    Clamp,
}

impl EdgeMode {
    /// Index of `i + offset` along an axis of `n` texels.
    pub fn neighbour(self, i: usize, offset: isize, n: usize) -> usize {
        let j = i as isize + offset;
        match self {
            EdgeMode::Repeat => j.rem_euclid(n as isize) as usize,
            EdgeMode::Clamp => j.clamp(0, n as isize - 1) as usize,
        }
    }
}

/// Size of the level after `(width, height)`: Vulkan's max(1, floor(x / 2)).
pub fn next_level_size(width: u32, height: u32) -> (u32, u32) {
    ((width / 2).max(1), (height / 2).max(1))
}

/// Whether a `(width, height)` level is a chain's last (1x1).
pub fn is_last_level(width: u32, height: u32) -> bool {
    width == 1 && height == 1
}

/// Sizes of the whole chain from `(width, height)` down to 1x1, level 0 first.
pub fn level_sizes(width: u32, height: u32) -> Vec<(u32, u32)> {
    let mut sizes = vec![(width, height)];
    while sizes.last().is_some_and(|&(w, h)| !is_last_level(w, h)) {
        let &(w, h) = sizes.last().unwrap_or(&(1, 1));
        sizes.push(next_level_size(w, h));
    }
    sizes
}
