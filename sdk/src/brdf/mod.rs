//! The BRDFs and roughness-tensor maths, in one Rust implementation that
//! every CPU reference uses (shaders/brdf.glsl is the GPU twin).

mod models;
mod shading;
pub mod tensor;

pub use models::{
    beckmann_d, beckmann_lambda, diffuse_albedo, eval, frame, ggx_d, ggx_lambda, schlick,
    specular_f0, to_local, BrdfModel, Surface, BECKMANN_MIN_H2,
};
pub use shading::{radiance, tone_map, PointLight};

#[cfg(test)]
mod tests;
