//! Material morphing (MatMorpher, Gauthier, Thiery & Boubekeur, EGSR 2021;
//! docs/morph.md): structures move from one material's place to
//! the other's instead of cross-fading.
//!
//! Precompute, once per pair: [`contours`] of both materials, the
//! [`transport`] grid f: A -> B (both directions solved, the less distorted
//! kept), the [`color`] LUTs and the height factor and [`detail`] maps of
//! each. The pass, per ratio: invert f_S at every output texel, fetch both
//! materials, blend each channel with its operator, rebuild the normal from
//! the blended height and put the blended details back. It runs as Vulkan
//! compute ([`morph_gpu`]) with a CPU reference ([`morph_cpu`]).

pub mod color;
pub mod contours;
pub mod detail;
pub mod grid;
mod pass_cpu;
mod pass_gpu;
pub mod transport;

use glam::{Vec2, Vec3};

pub use color::{ChannelLuts, ColorSpace};
pub use contours::{Channel, ContourOptions, Grey};
pub use grid::Grid;
pub use pass_cpu::{linear_blend_cpu, morph_cpu};
pub use pass_gpu::{linear_blend_gpu, morph_gpu, MORPH_BLEND, MORPH_LINEAR, MORPH_NORMAL};
pub use transport::{TransportOptions, TransportReport};

use crate::error::{Error, Result};
use crate::material::{luminance, Material};

/// Most Newton iterations that invert f_S per texel (CPU and GPU alike).
pub const INVERSE_ITERATIONS: usize = 12;
/// The inversion stops once a step is shorter than this (in uv).
pub const INVERSE_STEP: f32 = 1e-6;

/// The morph ratio: one value, or a per-texel map over the source domain
/// (sampled bilinearly, wrapping).
#[derive(Clone, Debug, PartialEq)]
pub enum Alpha {
    Uniform(f32),
    Map(Grey),
}

impl Alpha {
    /// The ratio seen from the other material (1 - alpha).
    pub fn complement(&self) -> Alpha {
        match self {
            Alpha::Uniform(a) => Alpha::Uniform(1.0 - a),
            Alpha::Map(g) => Alpha::Map(Grey {
                values: g.values.iter().map(|v| 1.0 - v).collect(),
                ..g.clone()
            }),
        }
    }
}

/// A material ready to be morphed: its maps, its color LUTs, its height
/// factor and its detail map.
#[derive(Clone, Debug)]
pub struct Prepared {
    pub material: Material,
    /// One per histogram channel of the color space (R, G, B or Y).
    pub luts: Vec<ChannelLuts>,
    pub height_factor: f32,
    pub detail: Vec<Vec3>,
}

impl Prepared {
    pub fn new(material: Material, space: ColorSpace) -> Prepared {
        let luts = (0..space.histogram_channels())
            .map(|c| match space {
                ColorSpace::Rgb => ChannelLuts::of(material.base_color.iter().map(|v| v[c])),
                ColorSpace::YCbCr => {
                    ChannelLuts::of(material.base_color.iter().map(|v| luminance(*v)))
                }
            })
            .collect();
        let height_factor = detail::fit_height_factor(&material);
        let detail = detail::detail_map(&material, height_factor);
        Prepared {
            material,
            luts,
            height_factor,
            detail,
        }
    }
}

/// What the pass needs: the two prepared materials and the grid f from the
/// first to the second.
#[derive(Clone, Debug)]
pub struct Pair {
    pub a: Prepared,
    pub b: Prepared,
    pub grid: Grid,
    pub space: ColorSpace,
    /// `a` and `b` are the user's B and A (the grid went B -> A): ratios
    /// are complemented and the output lies on B's texel grid.
    pub reversed: bool,
}

impl Pair {
    /// Prepares `a` and `b` with the grid `grid`: a -> b.
    pub fn new(a: Material, b: Material, grid: Grid, space: ColorSpace) -> Pair {
        let (a, b) = rayon::join(|| Prepared::new(a, space), || Prepared::new(b, space));
        Pair {
            a,
            b,
            grid,
            space,
            reversed: false,
        }
    }

    /// The pair that morphs `a` into `b` with `grid`, whichever way it goes.
    pub fn with_grid(a: Material, b: Material, grid: Grid, space: ColorSpace) -> Pair {
        if grid.reversed {
            Pair {
                reversed: true,
                ..Pair::new(b, a, grid, space)
            }
        } else {
            Pair::new(a, b, grid, space)
        }
    }

    /// The user's ratio (0 = A, 1 = B) as the pass sees it.
    pub fn ratio(&self, alpha: &Alpha) -> Alpha {
        if self.reversed {
            alpha.complement()
        } else {
            alpha.clone()
        }
    }
}

/// The result of [`warp_grid`].
#[derive(Clone, Debug, serde::Serialize)]
pub struct WarpGrid {
    /// The kept grid ([`Grid::reversed`]: it maps B onto A).
    #[serde(skip)]
    pub grid: Grid,
    /// Contour points of A and of B.
    pub points: (usize, usize),
    /// A -> B and B -> A.
    pub forward: TransportReport,
    pub backward: TransportReport,
}

/// Contours of `m`, or an error naming `name` and suggesting other channels.
pub fn contours_of(m: &Material, name: &str, options: &ContourOptions) -> Result<Vec<Vec2>> {
    let points = contours::contour_points(m, options);
    if points.is_empty() {
        let tried: Vec<&str> = options.channels.iter().map(|c| c.name()).collect();
        let others: Vec<&str> = Channel::ALL
            .iter()
            .filter(|c| !options.channels.contains(c))
            .map(|c| c.name())
            .collect();
        return Err(Error::NoContours {
            material: name.to_string(),
            channels: tried.join(","),
            suggestion: others.join(","),
        });
    }
    Ok(points)
}

/// The transport grid between `a` and `b` (named `names` in errors): both
/// directions, the less distorted kept.
pub fn warp_grid(
    a: &Material,
    b: &Material,
    names: (&str, &str),
    contour: &ContourOptions,
    transport: &TransportOptions,
) -> Result<WarpGrid> {
    let pa = contours_of(a, names.0, contour)?;
    let pb = contours_of(b, names.1, contour)?;
    let (forward, backward) = rayon::join(
        || transport::solve(&pa, &pb, transport),
        || transport::solve(&pb, &pa, transport),
    );
    let ((fg, fr), (bg, br)) = (forward?, backward?);
    let grid = if br.distortion < fr.distortion {
        Grid {
            reversed: true,
            ..bg
        }
    } else {
        fg
    };
    Ok(WarpGrid {
        grid,
        points: (pa.len(), pb.len()),
        forward: fr,
        backward: br,
    })
}

/// Checks a ratio: uniform in [0, 1], a map with values in [0, 1].
pub fn check_alpha(alpha: &Alpha) -> Result<()> {
    let ok = match alpha {
        Alpha::Uniform(a) => (0.0..=1.0).contains(a),
        Alpha::Map(g) => {
            g.width > 0
                && g.height > 0
                && g.values.len() == g.width * g.height
                && g.values.iter().all(|v| (0.0..=1.0).contains(v))
        }
    };
    if ok {
        Ok(())
    } else {
        Err(Error::InvalidArgument("alpha must lie in [0, 1]".into()))
    }
}

#[cfg(test)]
mod tests;
