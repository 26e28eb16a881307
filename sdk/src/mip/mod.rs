//! Mip filters. Each filter has a GPU kernel and a CPU reference beside it;
//! tests compare the two.
//!
//! Level sizes follow Vulkan: max(1, floor(x / 2)) per axis, down to 1x1.
//! Odd sizes: output column i averages source columns [2i, 2i + 2), and the
//! last output column also takes the odd last source column (a 3-wide
//! footprint); rows likewise. Every source texel lands in exactly one output
//! texel and footprints stay aligned to the 2^k grid everywhere else.

mod chain_cpu;
mod chain_gpu;
pub mod encoding;
mod method;
mod occlusion;
pub(crate) mod planes;

pub use chain_cpu::{chain_cpu, downsample_cpu, pyramid_cpu, to_planes, EncodedLevel, Planes};
pub(crate) use chain_gpu::{kernel_requests, record_level};
pub use chain_gpu::{pyramid_gpu, DOWNSAMPLE, FILTER_DECODE, FILTER_ENCODE};
pub use method::Method;
pub use occlusion::{box_next, box_occlusion};

use crate::gpu::GpuSpan;
use crate::material::Material;

/// The mip filters matmip implements (docs/baselines.md). All but
/// box average a linear encoding of each texel (see [`encoding`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Filter {
    /// The baseline: color averaged in linear space, normals averaged then
    /// renormalised, roughness averaged as alpha = r^2 (the tensor S
    /// averaged linearly), metallic and height averaged.
    Box,
    /// Toksvig / vMF widening of the box roughness by the shortening of the
    /// mean normal.
    Toksvig(ToksvigVariant),
    /// LEAN/LEADR: first and second slope moments averaged, anisotropic.
    Lean,
    /// SGGX matrices averaged linearly (Patry 2020).
    SggxLinear,
    /// SGGX-linear with the normal's outer product weighted twice in the
    /// matrix, so that the normal stays its top eigenvector at any roughness
    /// (at alpha = 1 SGGX-linear's matrix is the identity, whatever the
    /// normal).
    SggxWeighted,
    /// Box filtering with each normal weighted by what its texel reflects
    /// (diffuse albedo plus F0, in luminance), so that the mean normal
    /// shades the mean color as the texels do where color and relief are
    /// correlated (dark crevices, bright ridges).
    AlbedoWeighted,
}

/// The widening formula of [`Filter::Toksvig`], with kappa = (3r - r^3) / (1 - r^2)
/// for the mean-normal length r.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ToksvigVariant {
    /// Filament roughness-prefilter: alpha' = sqrt(alpha^2 + 2 / kappa).
    Filament,
    /// Godot: r' = sqrt(r^2 + min(0.75 / kappa, 0.16)).
    Godot,
    /// EA texturesets: r' = (r^4 + 1 / kappa)^(1/4).
    Ea,
}

impl Filter {
    /// Every filter, in the order reports list them.
    pub const ALL: [Filter; 8] = [
        Filter::Box,
        Filter::Toksvig(ToksvigVariant::Filament),
        Filter::Toksvig(ToksvigVariant::Godot),
        Filter::Toksvig(ToksvigVariant::Ea),
        Filter::Lean,
        Filter::SggxLinear,
        Filter::SggxWeighted,
        Filter::AlbedoWeighted,
    ];

    /// The name the CLI takes.
    pub fn name(self) -> &'static str {
        match self {
            Filter::Box => "box",
            Filter::Toksvig(ToksvigVariant::Filament) => "toksvig",
            Filter::Toksvig(ToksvigVariant::Godot) => "toksvig-godot",
            Filter::Toksvig(ToksvigVariant::Ea) => "toksvig-ea",
            Filter::Lean => "lean",
            Filter::SggxLinear => "sggx-linear",
            Filter::SggxWeighted => "sggx-weighted",
            Filter::AlbedoWeighted => "albedo-weighted",
        }
    }

    /// The filter called `name`.
    pub fn from_name(name: &str) -> Option<Filter> {
        Filter::ALL.into_iter().find(|f| f.name() == name)
    }

    /// (filter id, variant) as the shaders number them.
    pub(crate) fn shader_ids(self) -> (u32, u32) {
        use crate::shader_ids::*;
        match self {
            Filter::Box => (FILTER_BOX, 0),
            Filter::Toksvig(v) => (
                FILTER_TOKSVIG,
                match v {
                    ToksvigVariant::Filament => TOKSVIG_FILAMENT,
                    ToksvigVariant::Godot => TOKSVIG_GODOT,
                    ToksvigVariant::Ea => TOKSVIG_EA,
                },
            ),
            Filter::Lean => (FILTER_LEAN, 0),
            Filter::SggxLinear => (FILTER_SGGX, SGGX_LINEAR),
            Filter::SggxWeighted => (FILTER_SGGX, SGGX_WEIGHTED),
            Filter::AlbedoWeighted => (FILTER_ALBEDO, 0),
        }
    }
}

/// A whole mip chain, level 0 (the input) first, with GPU timings.
#[derive(Clone, Debug)]
pub struct Pyramid {
    /// The filter's name, or "mipnet (<model>)".
    pub method: String,
    pub levels: Vec<Material>,
    /// GPU time of each level's dispatches (timestamps), if the device has timestamps.
    pub gpu_spans: Vec<GpuSpan>,
    /// Host wall-clock time of each phase.
    pub wall: WallTimes,
}

/// Wall-clock milliseconds of the phases of a GPU pyramid.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct WallTimes {
    /// Packing texels and uploading level 0.
    pub upload_ms: f64,
    /// Recording, submitting and waiting for the kernels.
    pub execute_ms: f64,
    /// Downloading and unpacking levels 1.. .
    pub download_ms: f64,
}

impl Pyramid {
    /// Sum of the GPU spans in milliseconds.
    pub fn gpu_milliseconds(&self) -> f64 {
        self.gpu_spans.iter().map(|s| s.milliseconds).sum()
    }
}

/// Source index range `[first, end)` of output index `i` along one axis of
/// `src` texels whose next level has `dst` texels. Matches `footprint` in
/// shaders/texel.glsl.
pub fn footprint(i: u32, src: u32, dst: u32) -> (u32, u32) {
    let first = 2 * i;
    let end = if i + 1 == dst { src } else { first + 2 };
    (first.min(src - 1), end)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::level_sizes;

    #[test]
    fn footprints_cover_every_source_texel_once() {
        for src in 1..40u32 {
            let dst = (src / 2).max(1);
            let mut covered = vec![0; src as usize];
            for i in 0..dst {
                let (a, b) = footprint(i, src, dst);
                assert!(b > a && b - a <= 3, "src {src} i {i}: [{a}, {b})");
                for s in a..b {
                    covered[s as usize] += 1;
                }
            }
            assert!(covered.iter().all(|&c| c == 1), "src {src}: {covered:?}");
        }
    }

    #[test]
    fn chain_sizes_follow_vulkan() {
        assert_eq!(level_sizes(5, 3), vec![(5, 3), (2, 1), (1, 1)]);
        assert_eq!(level_sizes(1, 1), vec![(1, 1)]);
        assert_eq!(level_sizes(1024, 256).len(), 11);
        assert_eq!(level_sizes(1000, 600).last(), Some(&(1, 1)));
    }
}
