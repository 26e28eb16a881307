//! The MIPNet trainer: the network and its cascade in burn (ndarray backend,
//! autodiff), the differentiable renderer of the loss, training batches,
//! and the data side: aligned training tiles and their augmentation.

pub mod augment;
pub mod cascade;
pub mod data;
pub mod dataset;
pub mod distill;
pub mod export;
pub mod flip;
pub mod infer;
pub mod loss;
pub mod model;
pub mod oracle;
pub mod perceptual;
pub mod procedural;
pub mod render;
pub mod tiles;
pub mod train;

use burn::prelude::Device;

/// The CPU device of the ndarray backend, the project's chosen backend
/// (burn 0.22 marks it deprecated in favour of `flex`; we keep ndarray).
#[allow(deprecated)]
pub fn cpu_device() -> Device {
    Device::ndarray()
}
