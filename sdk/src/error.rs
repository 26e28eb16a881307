//! The one error type of matmip, and its kinds: what callers (the CLI's exit
//! codes, the C ABI's statuses) tell apart.

use std::path::PathBuf;

use ash::vk;

/// Everything that can go wrong in matmip. Each variant names the file or the
/// Vulkan call involved; [`Error::kind`] says which kind it is.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An input path does not exist.
    #[error("{path}: no such file or folder")]
    NotFound { path: PathBuf },
    /// A folder was expected.
    #[error("{path}: not a folder")]
    NotAFolder { path: PathBuf },
    /// A file was expected: `what` the path is instead (a folder, a dangling
    /// symbolic link, a FIFO).
    #[error("{path}: {what}, not a file")]
    NotAFile { path: PathBuf, what: &'static str },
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
    /// A map has more texels than the caller's budget (`LoadOptions::max_texels`).
    #[error("{path}: {width}x{height} is {} texels, more than the {max_texels} allowed (raise or drop the texel limit)", *width as u64 * *height as u64)]
    TooManyTexels {
        path: PathBuf,
        width: u32,
        height: u32,
        max_texels: u64,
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
    /// GPU memory could not be allocated.
    #[error("out of GPU memory allocating {what} ({bytes} bytes): {source}")]
    OutOfMemory {
        what: String,
        bytes: u64,
        source: gpu_allocator::AllocationError,
    },
    /// The input needs more than a limit of the device allows.
    #[error("device limit: {0}")]
    DeviceLimit(String),
    /// A broken invariant inside matmip (a bug; please report it).
    #[error("internal error (a bug in matmip): {0}")]
    Internal(String),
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

/// The kinds of [`Error`], one per variant, without their details.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    NotFound,
    NotAFolder,
    NotAFile,
    NoMaps,
    Decode,
    InvalidData,
    SizeMismatch,
    BadSize,
    Output,
    NoDevice,
    Vulkan,
    OutOfMemory,
    DeviceLimit,
    Internal,
    Model,
    InvalidArgument,
    NoContours,
    Grid,
}

impl ErrorKind {
    /// Every kind.
    pub const ALL: [ErrorKind; 18] = [
        ErrorKind::NotFound,
        ErrorKind::NotAFolder,
        ErrorKind::NotAFile,
        ErrorKind::NoMaps,
        ErrorKind::Decode,
        ErrorKind::InvalidData,
        ErrorKind::SizeMismatch,
        ErrorKind::BadSize,
        ErrorKind::Output,
        ErrorKind::NoDevice,
        ErrorKind::Vulkan,
        ErrorKind::OutOfMemory,
        ErrorKind::DeviceLimit,
        ErrorKind::Internal,
        ErrorKind::Model,
        ErrorKind::InvalidArgument,
        ErrorKind::NoContours,
        ErrorKind::Grid,
    ];
}

/// Result with matmip's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// The kind of this error.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::NotFound { .. } => ErrorKind::NotFound,
            Error::NotAFolder { .. } => ErrorKind::NotAFolder,
            Error::NotAFile { .. } => ErrorKind::NotAFile,
            Error::NoMaps { .. } => ErrorKind::NoMaps,
            Error::Decode { .. } => ErrorKind::Decode,
            Error::InvalidData { .. } => ErrorKind::InvalidData,
            Error::SizeMismatch { .. } => ErrorKind::SizeMismatch,
            Error::BadSize { .. } | Error::TooManyTexels { .. } => ErrorKind::BadSize,
            Error::Output { .. } => ErrorKind::Output,
            Error::NoDevice(_) => ErrorKind::NoDevice,
            Error::Vulkan { .. } => ErrorKind::Vulkan,
            Error::OutOfMemory { .. } => ErrorKind::OutOfMemory,
            Error::DeviceLimit(_) => ErrorKind::DeviceLimit,
            Error::Internal(_) => ErrorKind::Internal,
            Error::Model { .. } => ErrorKind::Model,
            Error::InvalidArgument(_) => ErrorKind::InvalidArgument,
            Error::NoContours { .. } => ErrorKind::NoContours,
            Error::Grid { .. } => ErrorKind::Grid,
        }
    }

    /// [`Error::Output`] at `path` for `reason`.
    pub fn output(path: impl Into<PathBuf>, reason: impl std::fmt::Display) -> Self {
        Error::Output {
            path: path.into(),
            reason: reason.to_string(),
        }
    }

    /// [`Error::Decode`] of `path` for `reason`.
    pub fn decode(path: impl Into<PathBuf>, reason: impl std::fmt::Display) -> Self {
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
