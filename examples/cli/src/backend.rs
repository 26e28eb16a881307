//! `--backend`, shared by the commands that build chains or morphs.

use clap::ValueEnum;
use matmip::BackendKind;

#[derive(Clone, Copy, ValueEnum)]
pub enum BackendArg {
    /// Vulkan on a physical GPU; the CPU backend where the only Vulkan device is a CPU, or there is none.
    Auto,
    /// Vulkan on the device MATMIP_DEVICE or the ranking picks, lavapipe included.
    Vulkan,
    /// The CPU backend on every core, no Vulkan.
    Cpu,
}

impl BackendArg {
    pub fn kind(self) -> BackendKind {
        match self {
            BackendArg::Auto => BackendKind::Auto,
            BackendArg::Vulkan => BackendKind::Vulkan,
            BackendArg::Cpu => BackendKind::Cpu,
        }
    }
}
