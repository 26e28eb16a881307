//! matmip: appearance-preserving mipmaps and morphing of PBR materials, run as
//! Vulkan compute shaders.
//!
//! The crate is organised by concern:
//! - [`material`]: the texel model, loading folders of maps, writing levels;
//! - [`gpu`]: the Vulkan compute core (the only place `ash` is used);
//! - [`mip`]: mip filters, each a GPU kernel with a CPU reference beside it.

pub mod brdf;
pub mod error;
pub mod eval;
pub mod gpu;
pub mod material;
pub mod mip;

pub use error::{Error, Result};
pub use gpu::{Context, ContextOptions, Validation};
pub use material::{Material, RoughnessTensor};
