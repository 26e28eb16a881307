//! Banded builds: a material of any size (16K scans) in bounded memory.
//!
//! A level-k texel depends only on its aligned 2^k block of level 0 (plus
//! the odd remainder at the last row), for every filter and for MIPNet
//! (see [`crate::mipnet`]; a model that sees its neighbours, on its
//! aligned 32-row tile, so its bands are 32 rows or more). So bands of 2^B
//! full rows, read from the folder one after the other ([`FolderReader`]), give exactly the rows of levels
//! 0..=B that the whole map gives; each band's rows go to the sink (the
//! PNG streams of [`StreamedLevels`]) and are dropped. What the coarser
//! levels need is kept: level B of the chain's planes ([`EncodedLevel`],
//! the filter's or MIPNet's base filters') and, for MIPNet, its levels B-1
//! and B. Those are small (1/4^B of the texels), and the levels after B
//! are built from them whole, on the CPU backend's code.

use crate::backend::Backend;
use crate::error::{Error, Result};
use crate::material::{
    level_sizes, FolderReader, Material, OutputSet, StreamedLevels, WriteOptions, WrittenFile,
};
use crate::mip::{box_occlusion, EncodedLevel, Filter, Method};
use crate::mipnet::{coarser_levels_batched, NEIGHBOUR_TILE};

/// Peak bytes a texel of a whole-material build takes ([filter, MIPNet]),
/// measured on the CPU backend at 2048^2 (`matmip-bench banded`): the
/// decoded maps, the material, every level and the chain's planes.
const WHOLE_BYTES_PER_TEXEL: [u64; 2] = [200, 300];
/// Peak bytes a band texel may take ([filter, MIPNet]): the band, its
/// levels, the planes, the network's activations and the PNG streams. The
/// 16K runs of `matmip-bench banded` peaked at about 270 (box, 128-row
/// bands) and 440 (MIPNet, 64-row bands), the process's base included;
/// these are bounds above that.
const BAND_BYTES_PER_TEXEL: [u64; 2] = [400, 800];

/// How a banded build cuts a material.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct BandPlan {
    /// Levels each band builds (B): bands are 2^B rows, the last taking the remainder.
    pub band_levels: usize,
    /// 2^B.
    pub band_rows: u32,
    /// Number of bands.
    pub bands: u32,
}

impl BandPlan {
    /// Bands of 2^`band_levels` rows of a `height`-row material (at least one level,
    /// at most what the height allows).
    pub fn new(height: u32, band_levels: usize) -> BandPlan {
        let most = height.max(1).ilog2() as usize;
        let band_levels = band_levels.clamp(1, most.max(1));
        let band_rows = 1u32 << band_levels;
        BandPlan {
            band_levels,
            band_rows,
            bands: (height / band_rows).max(1),
        }
    }

    /// The plan that keeps a build of `method` on a `width x height`
    /// material within about `budget` bytes, or `None` when the whole
    /// material fits: the tallest bands whose texels (twice as many for the
    /// last band) take at most half the budget, and never thinner than a
    /// model that sees its neighbours needs ([`NEIGHBOUR_TILE`] rows).
    pub fn for_budget(width: u32, height: u32, method: &Method, budget: u64) -> Option<BandPlan> {
        let kind = matches!(method, Method::MipNet(_)) as usize;
        let texels = width as u64 * height as u64;
        if texels * WHOLE_BYTES_PER_TEXEL[kind] <= budget {
            return None;
        }
        let band_texel = 2 * width as u64 * BAND_BYTES_PER_TEXEL[kind];
        let thinnest = match method {
            Method::MipNet(model) if model.neighbours.any() => NEIGHBOUR_TILE as u64,
            _ => 2,
        };
        let rows = (budget / 2 / band_texel.max(1)).max(thinnest);
        Some(BandPlan::new(height, rows.ilog2() as usize))
    }

    /// Rows of band `i`.
    pub(crate) fn rows(&self, i: u32, height: u32) -> u32 {
        if i + 1 == self.bands {
            height - i * self.band_rows
        } else {
            self.band_rows
        }
    }
}

/// What a banded build wrote.
pub struct BandedBuild {
    /// The size of every level, level 0 first.
    pub sizes: Vec<(u32, u32)>,
    /// The staged files, level by level.
    pub files: Vec<WrittenFile>,
}

/// The chain of the material `reader` reads, by `method` on `backend`, in
/// the bands of `plan`, staged in `out` as PNG levels: levels 0..=B band by
/// band, the coarser ones whole at the end. `progress(done, total)` counts
/// bands.
pub fn build_banded(
    reader: &mut FolderReader,
    backend: &Backend,
    method: &Method,
    plan: &BandPlan,
    out: &mut OutputSet,
    options: &WriteOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<BandedBuild> {
    let (width, height) = reader.size();
    let sizes = level_sizes(width, height);
    let b = plan.band_levels;
    if sizes.len() <= b {
        return Err(Error::InvalidArgument(format!(
            "a {width}x{height} material has no level {b} to cut into bands at"
        )));
    }
    if let Method::MipNet(model) = method {
        if model.neighbours.any() && plan.bands > 1 && plan.band_rows < NEIGHBOUR_TILE {
            return Err(Error::InvalidArgument(format!(
                "{} sees its neighbours within {NEIGHBOUR_TILE}-row tiles: bands of {} rows would cut them",
                model.label(),
                plan.band_rows
            )));
        }
    }
    let has_occlusion = reader.has_occlusion();
    let mut streams = StreamedLevels::begin(out, options, &sizes[..=b], has_occlusion)?;
    let filters: Vec<Filter> = match method {
        Method::Filter(f) => vec![*f],
        Method::MipNet(model) => model.bases.clone(),
    };
    // Per filter, level B of each band; MIPNet's levels B-1 and B.
    let mut encoded: Vec<Vec<EncodedLevel>> = vec![vec![]; filters.len()];
    let mut kept: [Option<Material>; 2] = [None, None];
    for i in 0..plan.bands {
        let band = reader.read_rows(plan.rows(i, height))?;
        let pyramid = backend.pyramid(method, band, &mut |_, _| {})?;
        for (k, rows) in pyramid.levels.iter().enumerate().take(b + 1) {
            streams.write_rows(k, rows)?;
        }
        for (j, level) in [b - 1, b].into_iter().enumerate() {
            let rows = pyramid.levels[level].clone();
            match &mut kept[j] {
                Some(whole) => whole.append_rows(rows),
                none => *none = Some(rows),
            }
        }
        for (f, bands) in filters.iter().zip(&mut encoded) {
            bands.push(EncodedLevel::at_level(*f, &pyramid.levels[0], b));
        }
        progress(i as usize + 1, plan.bands as usize);
    }
    let stacked: Vec<EncodedLevel> = encoded
        .into_iter()
        .filter_map(EncodedLevel::stack)
        .collect();
    let level_b = kept[1].clone();
    let mut coarse = match (method, kept) {
        (Method::Filter(_), _) => stacked
            .first()
            .map(EncodedLevel::coarser_levels)
            .unwrap_or_default(),
        (Method::MipNet(model), [previous, Some(level)]) => {
            coarser_levels_batched(model, previous.as_ref(), &level, b, stacked)
        }
        (Method::MipNet(_), _) => vec![],
    };
    if let Some(level_b) = level_b.filter(|_| has_occlusion) {
        let mut chain = vec![level_b];
        chain.append(&mut coarse);
        box_occlusion(&mut chain);
        coarse = chain.split_off(1);
    }
    Ok(BandedBuild {
        sizes,
        files: streams.finish(&coarse)?,
    })
}
