//! glTF 2.0 out of matmip's chains: every texture a UASTC KTX2 image under
//! `KHR_texture_basisu` holding all of matmip's levels, so viewers never
//! make their own mips, and the roughness tensor as
//! `KHR_materials_anisotropy`.
//!
//! - [`plane`]: a material folder on a plane, a file to drop into any viewer;
//! - [`rebuild`]: an existing glTF whose materials are rebuilt this way;
//! - [`textures`]: the textures both write, [`container`]: GLB and `.gltf`.

mod container;
mod plane;
pub mod rebuild;
mod textures;

pub use container::{Document, GltfFile};
pub use plane::{material_planes, PlaneImages, PlaneOptions};
