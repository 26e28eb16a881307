//! The one error type of matmip, with a distinct exit code per kind of failure.

use std::path::PathBuf;

use ash::vk;

/// Everything that can go wrong in matmip. Each variant names the file or the
/// Vulkan call involved; [`Error::exit_code`] maps it to the CLI's exit code.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An input path does not exist.
    #[error("{path}: no such file or folder")]
    NotFound { path: PathBuf },
    /// A folder was expected.
    #[error("{path}: not a folder")]
    NotAFolder { path: PathBuf },
    /// The folder holds no file whose name matches a material map.
    #[error("{path}: no recognisable material maps (expected names such as *_basecolor, *_Color, *_diff, *_normal, *_NormalGL, *_nor_gl, *_roughness, *_rough, *_metallic, *_height, *_disp, *_orm, *_arm with .png, .jpg or .exr)")]
    NoMaps { path: PathBuf },
    /// A file could not be decoded (corrupt, truncated or unsupported).
    #[error("{path}: cannot decode: {reason}")]
    Decode { path: PathBuf, reason: String },
    /// A file decoded but holds values matmip cannot use (NaN, Inf).
    #[error("{path}: {reason}")]
    InvalidData { path: PathBuf, reason: String },
    /// Two maps of one material have different sizes.
    #[error("{path}: size {width}x{height} differs from {reference} ({ref_width}x{ref_height}); all maps of a material must share one size")]
    SizeMismatch {
        path: PathBuf,
        width: u32,
        height: u32,
        reference: PathBuf,
        ref_width: u32,
        ref_height: u32,
    },
    /// A map is empty or larger than matmip accepts.
    #[error("{path}: size {width}x{height} is outside the supported range 1..={max} per side")]
    BadSize {
        path: PathBuf,
        width: u32,
        height: u32,
        max: u32,
    },
    /// An output file or folder cannot be created or written.
    #[error("{path}: cannot write: {reason}")]
    Output { path: PathBuf, reason: String },
    /// No usable Vulkan implementation or device.
    #[error("no usable Vulkan device: {0}")]
    NoDevice(String),
    /// A Vulkan call failed.
    #[error("Vulkan error in {call}: {result}")]
    Vulkan {
        call: &'static str,
        result: vk::Result,
    },
    /// GPU memory could not be allocated or the input exceeds a device limit.
    #[error("GPU memory: {0}")]
    GpuMemory(String),
    /// A MIPNet model file is corrupt or does not match this library.
    #[error("{path}: not a usable MIPNet model: {reason}")]
    Model { path: PathBuf, reason: String },
    /// An argument is out of its documented range.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// The contour detector found nothing to match in a material.
    #[error("{material}: no contour found in channel(s) {channels}; the morph would be a plain cross-fade. Try --channels with one of {suggestion}")]
    NoContours {
        material: String,
        channels: String,
        suggestion: String,
    },
    /// A transport grid file is corrupt.
    #[error("{path}: not a usable transport grid: {reason}")]
    Grid { path: PathBuf, reason: String },
}

/// Result with matmip's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// The CLI exit code of this error (documented in the README; 2 is clap's usage error).
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::NotFound { .. } | Error::NotAFolder { .. } => 3,
            Error::NoMaps { .. } => 4,
            Error::Decode { .. } => 5,
            Error::InvalidData { .. } => 6,
            Error::SizeMismatch { .. } => 7,
            Error::BadSize { .. } => 8,
            Error::Output { .. } => 9,
            Error::NoDevice(_) => 10,
            Error::Vulkan { .. } | Error::GpuMemory(_) => 11,
            Error::InvalidArgument(_) => 12,
            Error::Model { .. } => 13,
            Error::NoContours { .. } => 14,
            Error::Grid { .. } => 15,
        }
    }

    pub(crate) fn output(path: impl Into<PathBuf>, reason: impl std::fmt::Display) -> Self {
        Error::Output {
            path: path.into(),
            reason: reason.to_string(),
        }
    }

    pub(crate) fn decode(path: impl Into<PathBuf>, reason: impl std::fmt::Display) -> Self {
        Error::Decode {
            path: path.into(),
            reason: reason.to_string(),
        }
    }
}

/// Attaches the name of the Vulkan call to a raw `vk::Result`.
pub(crate) trait VkContext<T> {
    fn vk(self, call: &'static str) -> Result<T>;
}

impl<T> VkContext<T> for std::result::Result<T, vk::Result> {
    fn vk(self, call: &'static str) -> Result<T> {
        self.map_err(|result| Error::Vulkan { call, result })
    }
}
