//! matmip: appearance-preserving mipmaps and morphing of PBR materials, run as
//! Vulkan compute shaders.
//!
//! The crate is organised by concern:
//! - [`material`]: the texel model, loading folders of maps, writing levels;
//! - [`backend`]: where chains are built: Vulkan, or the CPU backend;
//! - [`gpu`]: the Vulkan compute core (the only place `ash` is used);
//! - [`brdf`]: the tensor-form BRDFs and roughness-tensor maths;
//! - [`mip`]: mip filters, each a GPU kernel with a CPU reference beside it;
//! - [`mipnet`]: MIPNet inference, the default filter (GPU + CPU reference);
//! - [`eval`]: the appearance reference: renderers, ground truth, metrics
//!   (cargo feature `eval`, on by default);
//! - [`morph`]: MatMorpher, morphing one material into another (GPU + CPU reference);
//! - [`capi`]: the C ABI (`include/matmip.h`; cargo feature `capi`, on by default).

pub mod backend;
pub mod banded;
pub mod brdf;
#[cfg(feature = "capi")]
pub mod capi;
pub mod error;
#[cfg(feature = "eval")]
pub mod eval;
#[cfg(feature = "basisu")]
pub mod gltf;
pub mod gpu;
pub mod material;
pub mod mip;
pub mod mipnet;
pub mod morph;
/// The numbers the GLSL kernels and Rust agree on (filter, Toksvig variant
/// and BRDF ids), written once: the crate uses these constants, and
/// `build.rs` writes every one into the `ids.glsl` the kernels include.
pub(crate) mod shader_ids;

pub use error::{Error, ErrorKind, Result};

/// Every kernel in `shaders/`: the FMA peak, the mip filters, MIPNet, the
/// morph passes and (with the `eval` feature) the renderers of the
/// appearance reference, for reflection checks and `matmip info`.
pub fn kernels() -> &'static [&'static gpu::KernelSpec] {
    static KERNELS: &[&gpu::KernelSpec] = &[
        &gpu::FMA_PEAK,
        &mip::DOWNSAMPLE,
        &mipnet::MIPNET_INPUTS,
        &mipnet::MIPNET_DENSE,
        &mipnet::MIPNET_FINISH,
        &mipnet::MIPNET_INPUTS_F16,
        &mipnet::MIPNET_DENSE_F16,
        &mipnet::MIPNET_FINISH_F16,
        &mip::FILTER_ENCODE,
        &mip::FILTER_DECODE,
        #[cfg(feature = "eval")]
        &eval::RENDER_PLANE,
        #[cfg(feature = "eval")]
        &eval::GROUND_TRUTH,
        #[cfg(feature = "eval")]
        &eval::RENDER_PERSPECTIVE,
        &morph::MORPH_BLEND,
        &morph::MORPH_NORMAL,
        &morph::MORPH_LINEAR,
    ];
    KERNELS
}
pub use backend::{Backend, BackendKind};
pub use gpu::{Context, ContextOptions, Validation};
pub use material::{Material, RoughnessTensor};
