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

use burn::prelude::{Device, Tensor};

/// The CPU device of the ndarray backend, the project's chosen backend
/// (burn 0.22 marks it deprecated in favour of `flex`; we keep ndarray).
#[allow(deprecated)]
pub fn cpu_device() -> Device {
    Device::ndarray()
}

/// A tensor's values as f32, whatever its element type.
pub fn floats<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().iter::<f32>().collect()
}

/// The value of a one-element tensor (NaN if it has none).
pub fn scalar(t: Tensor<1>) -> f32 {
    floats(t).first().copied().unwrap_or(f32::NAN)
}
