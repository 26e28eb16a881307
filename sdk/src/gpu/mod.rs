//! The Vulkan compute core. `ash` is used only inside this module: the
//! operators above it work with [`Context`], [`Buffer`], [`Batch`] and kernels.

mod buffer;
mod context;
mod device;
mod image_upload;
mod kernel;
mod peak;
mod pipeline_cache;
mod recorder;
mod validation;

pub use buffer::{Buffer, BufferRange, Plain};
pub use context::{CompileProgress, Context, ContextOptions, ExternalDevice, KernelRequest};
pub use device::{DeviceInfo, DeviceKind};
pub use image_upload::ImageUpload;
pub use kernel::{Kernel, KernelSpec};
pub use peak::{fma_peak_cpu, fma_peak_gpu, measure_fma_peak, FMA_PEAK};
pub use recorder::{push_words, Batch, GpuSpan};
pub use validation::{Validation, ValidationLog};

/// SPIR-V of every kernel in `shaders/`, compiled at build time.
pub mod spirv {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}
