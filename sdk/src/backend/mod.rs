//! Where mip chains and morphs are built: a Vulkan device or the CPU backend.
//!
//! The CPU backend runs the filters' rayon chains ([`crate::mip::pyramid_cpu`]),
//! MIPNet's batched GEMMs ([`crate::mipnet::pyramid_batched`]) and the
//! morph pass's rayon loops ([`crate::morph::morph_cpu`]). It is
//! what [`BackendKind::Auto`] picks when the only Vulkan device is itself a
//! CPU (lavapipe, SwiftShader) or there is none: there, the GEMMs are several
//! times faster than the same maths as compute shaders.

mod peak;

use std::time::Instant;

use crate::error::Result;
use crate::gpu::{Context, ContextOptions, DeviceInfo, DeviceKind};
use crate::material::Material;
use crate::mip::{self, Method, Pyramid, WallTimes};
use crate::mipnet;
use crate::morph::{self, Alpha, Pair};

pub use peak::measure_cpu_peak;

/// The backend a user asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendKind {
    /// Vulkan on a physical GPU, else the CPU backend.
    Auto,
    /// Vulkan, on whatever device [`ContextOptions`] picks (lavapipe included).
    Vulkan,
    /// The CPU backend, with no Vulkan at all.
    Cpu,
}

impl BackendKind {
    /// Every kind, numbered as the C ABI's `options.backend`.
    pub const ALL: [BackendKind; 3] = [BackendKind::Auto, BackendKind::Vulkan, BackendKind::Cpu];

    /// The name the CLI takes.
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Auto => "auto",
            BackendKind::Vulkan => "vulkan",
            BackendKind::Cpu => "cpu",
        }
    }

    /// What `Auto` picks when the best Vulkan device is `device`.
    pub fn auto_on(device: &DeviceInfo) -> BackendKind {
        if device.kind == DeviceKind::Cpu {
            BackendKind::Cpu
        } else {
            BackendKind::Vulkan
        }
    }
}

/// An opened backend.
pub enum Backend {
    Vulkan(Context),
    Cpu,
}

impl Backend {
    /// Opens `kind`. `Auto` opens the Vulkan device `options` picks and keeps
    /// it if it is not a CPU; a device named in `options` (or
    /// `MATMIP_DEVICE`) is always kept, and its errors are reported.
    pub fn open(kind: BackendKind, options: &ContextOptions) -> Result<Backend> {
        let named = options.device_selector().is_some();
        match kind {
            BackendKind::Cpu => Ok(Backend::Cpu),
            BackendKind::Auto if !named => Ok(match Context::new(options) {
                Ok(ctx) if BackendKind::auto_on(ctx.device_info()) == BackendKind::Vulkan => {
                    Backend::Vulkan(ctx)
                }
                _ => Backend::Cpu,
            }),
            BackendKind::Vulkan | BackendKind::Auto => Ok(Backend::Vulkan(Context::new(options)?)),
        }
    }

    /// The Vulkan context, if this backend has one.
    pub fn context(&self) -> Option<&Context> {
        match self {
            Backend::Vulkan(ctx) => Some(ctx),
            Backend::Cpu => None,
        }
    }

    /// What reports name: the Vulkan device, or the CPU backend and its threads.
    pub fn description(&self) -> String {
        match self {
            Backend::Vulkan(ctx) => ctx.device_info().name.clone(),
            Backend::Cpu => format!("CPU backend ({} threads)", rayon::current_num_threads()),
        }
    }

    /// The chain of `level0` by `method` down to 1x1, `level0` its level 0
    /// (the CPU backend keeps it without a copy); `progress(done, total)`
    /// reports tiles (Vulkan) or levels (CPU) of long runs.
    pub fn pyramid(
        &self,
        method: &Method,
        level0: Material,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Pyramid> {
        if let Backend::Vulkan(ctx) = self {
            return method.pyramid(ctx, &level0, progress);
        }
        let clock = Instant::now();
        let mut levels = match method {
            Method::Filter(f) => mip::chain_cpu(*f, level0),
            Method::MipNet(model) => mipnet::pyramid_batched(model, level0, progress),
        };
        mip::box_occlusion(&mut levels);
        Ok(Pyramid {
            method: method.label(),
            levels,
            gpu_spans: vec![],
            wall: WallTimes {
                execute_ms: clock.elapsed().as_secs_f64() * 1e3,
                ..WallTimes::default()
            },
        })
    }

    /// `pair` morphed at `alpha` (the MatMorpher pass).
    pub fn morph(&self, pair: &Pair, alpha: &Alpha) -> Result<Material> {
        match self {
            Backend::Vulkan(ctx) => Ok(morph::morph_gpu(ctx, pair, alpha)?.0),
            Backend::Cpu => morph::morph_cpu(pair, alpha),
        }
    }

    /// The linear blend (1 - t) a + t b, the pass morphing is compared with.
    pub fn linear_blend(&self, a: &Material, b: &Material, t: f32) -> Result<Material> {
        match self {
            Backend::Vulkan(ctx) => Ok(morph::linear_blend_gpu(ctx, a, b, t)?.0),
            Backend::Cpu => Ok(morph::linear_blend_cpu(a, b, t)),
        }
    }
}
