//! Loads a material from a folder of maps and reports what was found.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::convention::{detect_convention, ConventionEvidence, NormalConvention};
use super::naming::{classify, MapKind};
use super::raster::{self, Raster};
use super::{color::srgb_to_linear, defaults, EdgeMode, Material, RoughnessTensor};
use crate::error::{Error, Result};

/// How to read a folder.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Normal convention of the input; `None` reads it from the file name,
    /// then from the height map, else assumes GL and says so.
    pub normal_convention: Option<NormalConvention>,
    /// Border handling where loading reads neighbours (convention detection).
    pub edge: EdgeMode,
    /// Refuses maps of more texels than this, from their headers, before
    /// anything is decoded; bounds memory on untrusted or unknown inputs (a
    /// loaded material takes 44 bytes per texel, plus its decoded files).
    pub max_texels: Option<u64>,
}

/// One map file that was used.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FoundMap {
    pub kind: MapKind,
    #[serde(serialize_with = "super::serialize_path")]
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    pub channels: usize,
    pub bits: u8,
}

/// What loading found, assumed and ignored.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LoadReport {
    /// The folder's name.
    pub name: String,
    pub maps: Vec<FoundMap>,
    /// Files that matched a map kind but were not used (a better candidate won).
    #[serde(serialize_with = "super::serialize_paths")]
    pub ignored: Vec<PathBuf>,
    /// The input normal convention and where it came from: "flag", "file name",
    /// "height map", "assumed" or "no normal map".
    pub normal_convention: NormalConvention,
    pub convention_source: &'static str,
    pub convention_evidence: Option<ConventionEvidence>,
    /// Defaults used, derived maps, assumptions: one sentence each.
    pub notices: Vec<String>,
}

/// Preference among candidate files of one kind: EXR, then PNG, then JPEG;
/// for normals GL-named before DX-named (no flip needed).
fn preference(path: &Path, convention: Option<NormalConvention>) -> (u8, u8) {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let format = match ext.as_str() {
        "exr" => 0,
        "png" => 1,
        _ => 2,
    };
    let conv = match convention {
        Some(NormalConvention::Gl) | None => 0,
        Some(NormalConvention::Dx) => 1,
    };
    (conv, format)
}

/// The map files a material folder's load uses, chosen as [`load_folder`]
/// chooses them (one per kind, by [`classify`] and preference), and the
/// files that matched a kind but lost to a better candidate.
#[derive(Clone, Debug)]
pub struct FolderMaps {
    /// (kind, file, normal convention its name gives), in kind order.
    pub chosen: Vec<(MapKind, PathBuf, Option<NormalConvention>)>,
    pub ignored: Vec<PathBuf>,
}

/// Which files of `dir` make its material, without decoding any: what
/// [`load_folder`] will read. A folder with no map gives [`Error::NoMaps`].
pub fn find_maps(dir: &Path) -> Result<FolderMaps> {
    if !dir.exists() {
        return Err(Error::NotFound { path: dir.into() });
    }
    if !dir.is_dir() {
        return Err(Error::NotAFolder { path: dir.into() });
    }
    let entries = std::fs::read_dir(dir).map_err(|e| Error::decode(dir, e))?;
    let mut candidates: BTreeMap<MapKind, Vec<(PathBuf, Option<NormalConvention>)>> =
        BTreeMap::new();
    // Every entry, files or not: one named like a map that is not a readable
    // file (a folder, a dangling link, a FIFO) is an error when it is chosen.
    let mut names: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    names.sort();
    for path in names {
        let Some(file_name) = path.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        if let Some((kind, convention)) = classify(file_name) {
            candidates.entry(kind).or_default().push((path, convention));
        }
    }
    let mut ignored = vec![];
    let mut chosen = vec![];
    for (kind, mut list) in candidates {
        list.sort_by_key(|(p, c)| preference(p, *c));
        let mut it = list.into_iter();
        if let Some((path, conv)) = it.next() {
            if kind == MapKind::Occlusion {
                ignored.push(path);
            } else {
                chosen.push((kind, path, conv));
            }
        }
        ignored.extend(it.map(|(p, _)| p));
    }
    if chosen.is_empty() {
        return Err(Error::NoMaps { path: dir.into() });
    }
    Ok(FolderMaps { chosen, ignored })
}

/// Loads the material in `dir`.
pub fn load_folder(dir: &Path, options: &LoadOptions) -> Result<(Material, LoadReport)> {
    let FolderMaps { chosen, ignored } = find_maps(dir)?;
    // Headers first: a size mismatch or a bad size is found before any decoding.
    let sizes: Vec<(PathBuf, (u32, u32))> = chosen
        .iter()
        .map(|(_, path, _)| Ok((path.clone(), raster::dimensions(path)?)))
        .collect::<Result<_>>()?;
    check_sizes(&sizes)?;
    if let Some(max_texels) = options.max_texels {
        let too_large = sizes
            .iter()
            .find(|(_, (w, h))| *w as u64 * *h as u64 > max_texels);
        if let Some((path, (width, height))) = too_large {
            return Err(Error::TooManyTexels {
                path: path.clone(),
                width: *width,
                height: *height,
                max_texels,
            });
        }
    }
    let decoded: Vec<Result<Raster>> = chosen
        .par_iter()
        .map(|(_, path, _)| raster::decode(path))
        .collect();
    let rasters: Vec<(MapKind, Raster)> = chosen
        .iter()
        .map(|(k, _, _)| *k)
        .zip(decoded)
        .map(|(k, r)| r.map(|r| (k, r)))
        .collect::<Result<_>>()?;
    let maps = rasters
        .iter()
        .map(|(kind, r)| FoundMap {
            kind: *kind,
            path: r.path.clone(),
            width: r.width,
            height: r.height,
            channels: r.channels,
            bits: r.bits,
        })
        .collect();
    let rasters: BTreeMap<MapKind, Raster> = rasters.into_iter().collect();
    let name_convention = chosen
        .iter()
        .find(|(k, _, _)| *k == MapKind::Normal)
        .and_then(|(_, _, c)| *c);
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string());
    let mut report = LoadReport {
        name,
        maps,
        ignored,
        normal_convention: NormalConvention::Gl,
        convention_source: "no normal map",
        convention_evidence: None,
        notices: vec![],
    };
    let material = assemble(&rasters, options, name_convention, &mut report)?;
    Ok((material, report))
}

/// All maps must share one size; the odd one out (against the most common
/// size) is the one named.
fn check_sizes(maps: &[(PathBuf, (u32, u32))]) -> Result<()> {
    let count = |s: (u32, u32)| maps.iter().filter(|(_, t)| *t == s).count();
    let Some((reference, common)) = maps.iter().max_by_key(|(_, s)| count(*s)) else {
        return Ok(());
    };
    match maps.iter().find(|(_, s)| s != common) {
        Some((path, (width, height))) => Err(Error::SizeMismatch {
            path: path.clone(),
            width: *width,
            height: *height,
            reference: reference.clone(),
            ref_width: common.0,
            ref_height: common.1,
        }),
        None => Ok(()),
    }
}

fn assemble(
    rasters: &BTreeMap<MapKind, Raster>,
    options: &LoadOptions,
    name_convention: Option<NormalConvention>,
    report: &mut LoadReport,
) -> Result<Material> {
    let first = rasters
        .values()
        .next()
        .ok_or_else(|| Error::InvalidArgument("no maps".into()))?;
    let (width, height) = (first.width, first.height);
    let n = width as usize * height as usize;
    let base_color = base_color(rasters.get(&MapKind::BaseColor), n, &mut report.notices);
    let height_map = match rasters.get(&MapKind::Height) {
        Some(r) => normalised_height(r, &mut report.notices),
        None => {
            report
                .notices
                .push(format!("no height map: using a flat {}", defaults::HEIGHT));
            vec![defaults::HEIGHT; n]
        }
    };
    let normal = match rasters.get(&MapKind::Normal) {
        Some(r) => {
            let found = NormalSources {
                name_convention,
                has_height: rasters.contains_key(&MapKind::Height),
                height_map: &height_map,
            };
            normals(r, options, found, report)?
        }
        None => {
            report
                .notices
                .push("no normal map: using flat normals (0, 0, 1)".into());
            vec![defaults::NORMAL; n]
        }
    };
    let orm = rasters
        .get(&MapKind::OcclusionRoughnessMetallic)
        .filter(|p| p.channels >= 3);
    Ok(Material {
        width,
        height,
        base_color,
        normal,
        roughness: roughness(rasters, orm, n, &mut report.notices),
        metallic: metallic(rasters.get(&MapKind::Metallic), orm, n, &mut report.notices),
        height_map,
    })
}

/// Linear base color: sRGB-decoded from 8/16-bit maps, clamped to [0, 1]
/// from float ones, sRGB grey without a map.
fn base_color(map: Option<&Raster>, n: usize, notices: &mut Vec<String>) -> Vec<[f32; 3]> {
    let grey = defaults::BASE_COLOR_SRGB;
    match map {
        Some(r) if r.float => {
            let outside = r.data.iter().filter(|v| !(0.0..=1.0).contains(*v)).count();
            if outside > 0 {
                notices.push(format!(
                    "{}: {outside} color value(s) outside [0, 1] (an albedo is a reflectance) clamped",
                    r.path.display()
                ));
            }
            (0..n)
                .map(|i| [0, 1, 2].map(|c| r.sample(i, c).clamp(0.0, 1.0)))
                .collect()
        }
        Some(r) => (0..n)
            .map(|i| [0, 1, 2].map(|c| srgb_to_linear(r.sample(i, c))))
            .collect(),
        None => {
            notices.push(format!("no base color map: using sRGB {grey} grey"));
            vec![[srgb_to_linear(grey); 3]; n]
        }
    }
}

/// What the rest of the folder says about a normal map's convention.
struct NormalSources<'a> {
    /// The convention the file name states, if any.
    name_convention: Option<NormalConvention>,
    /// Whether the folder has a height map (`height_map` is then real).
    has_height: bool,
    height_map: &'a [f32],
}

/// Unit GL-convention normals of a normal map, its convention resolved
/// from the options, the file name and the height map.
fn normals(
    r: &Raster,
    options: &LoadOptions,
    found: NormalSources,
    report: &mut LoadReport,
) -> Result<Vec<[f32; 3]>> {
    if r.channels < 3 {
        return Err(Error::InvalidData {
            path: r.path.clone(),
            reason: format!(
                "a normal map needs RGB, this file has {} channel(s)",
                r.channels
            ),
        });
    }
    let stored = stored_normals(r, &mut report.notices)?;
    let convention = resolve_convention(options, &found, &stored, (r.width, r.height), report);
    let flip = convention == NormalConvention::Dx;
    Ok(stored
        .into_iter()
        .map(|v| unit([v[0], if flip { -v[1] } else { v[1] }, v[2]]))
        .collect())
}

/// Isotropic roughness tensors from, in order of preference, a roughness
/// map, a gloss map (1 - gloss), a packed map's G channel or the default.
fn roughness(
    rasters: &BTreeMap<MapKind, Raster>,
    orm: Option<&Raster>,
    n: usize,
    notices: &mut Vec<String>,
) -> Vec<RoughnessTensor> {
    let from = |r: &Raster, channel: usize, to_roughness: fn(f32) -> f32| {
        (0..n)
            .map(|i| RoughnessTensor::from_perceptual(to_roughness(r.sample(i, channel))))
            .collect()
    };
    if let Some(r) = rasters.get(&MapKind::Roughness) {
        from(r, 0, |v| v)
    } else if let Some(g) = rasters.get(&MapKind::Gloss) {
        notices.push(format!(
            "roughness derived from gloss as 1 - gloss ({})",
            g.path.display()
        ));
        from(g, 0, |v| 1.0 - v)
    } else if let Some(p) = orm {
        notices.push(format!(
            "roughness read from the G channel of {}",
            p.path.display()
        ));
        from(p, 1, |v| v)
    } else {
        notices.push(format!(
            "no roughness map: using a constant {}",
            defaults::ROUGHNESS
        ));
        vec![RoughnessTensor::from_perceptual(defaults::ROUGHNESS); n]
    }
}

/// Metallic in [0, 1] from a metallic map, a packed map's B channel or the default.
fn metallic(
    map: Option<&Raster>,
    orm: Option<&Raster>,
    n: usize,
    notices: &mut Vec<String>,
) -> Vec<f32> {
    if let Some(r) = map {
        (0..n).map(|i| r.sample(i, 0).clamp(0.0, 1.0)).collect()
    } else if let Some(p) = orm {
        notices.push(format!(
            "metallic read from the B channel of {}",
            p.path.display()
        ));
        (0..n).map(|i| p.sample(i, 2).clamp(0.0, 1.0)).collect()
    } else {
        notices.push(format!(
            "no metallic map: using {} (dielectric)",
            defaults::METALLIC
        ));
        vec![defaults::METALLIC; n]
    }
}

/// Height in [0, 1]; float maps outside that range are rescaled by their range.
fn normalised_height(r: &Raster, notices: &mut Vec<String>) -> Vec<f32> {
    let n = r.width as usize * r.height as usize;
    let values: Vec<f32> = (0..n).map(|i| r.sample(i, 0)).collect();
    let (lo, hi) = values
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if lo >= 0.0 && hi <= 1.0 {
        return values;
    }
    notices.push(format!(
        "height values span [{lo}, {hi}] in {}: rescaled to [0, 1]",
        r.path.display()
    ));
    let span = (hi - lo).max(f32::MIN_POSITIVE);
    values.into_iter().map(|v| (v - lo) / span).collect()
}

/// The convention of `stored` normals (a `width` x `height` map): the
/// flag's, the file name's, else the one the height map shows.
fn resolve_convention(
    options: &LoadOptions,
    found: &NormalSources,
    stored: &[[f32; 3]],
    (width, height): (u32, u32),
    report: &mut LoadReport,
) -> NormalConvention {
    let (convention, source) = if let Some(c) = options.normal_convention {
        (c, "flag")
    } else if let Some(c) = found.name_convention {
        (c, "file name")
    } else if found.has_height {
        let xy: Vec<[f32; 2]> = stored.iter().map(|v| [v[0], v[1]]).collect();
        let evidence = detect_convention(width, height, &xy, found.height_map, options.edge);
        report.convention_evidence = Some(evidence);
        if evidence.height_inverted {
            report
                .notices
                .push("the height map looks inverted against the normal map (dark = high)".into());
        }
        match evidence.convention {
            Some(c) => (c, "height map"),
            None => {
                report.notices.push(format!(
                    "normal convention could not be told from the height map (correlations x {:.2}, y {:.2}): assumed GL; pass --normal-convention to be sure",
                    evidence.corr_x, evidence.corr_y
                ));
                (NormalConvention::Gl, "assumed")
            }
        }
    } else {
        report.notices.push("normal convention not in the file name and no height map to detect it: assumed GL; pass --normal-convention to be sure".into());
        (NormalConvention::Gl, "assumed")
    };
    report.normal_convention = convention;
    report.convention_source = source;
    convention
}

/// Normalises `v`, exactly also for huge components; a zero vector becomes
/// the flat normal.
pub(crate) fn unit(v: [f32; 3]) -> [f32; 3] {
    let scale = v[0].abs().max(v[1].abs()).max(v[2].abs());
    if !(scale > 0.0 && scale.is_finite()) {
        return defaults::NORMAL;
    }
    let w = v.map(|c| c / scale);
    let len = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    w.map(|c| c / len)
}

/// Length of `v`, without overflow.
fn length(v: [f32; 3]) -> f32 {
    let scale = v[0].abs().max(v[1].abs()).max(v[2].abs());
    if scale == 0.0 {
        return 0.0;
    }
    let w = v.map(|c| c / scale);
    scale * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt()
}

/// Median of `values` (which it reorders).
fn median(values: &mut [f32]) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let mid = values.len() / 2;
    *values.select_nth_unstable_by(mid, f32::total_cmp).1
}

/// The normal map's vectors as stored, before the convention and the
/// normalisation (docs/materials.md gives the rules):
/// - integer files encode n = 2v - 1;
/// - float (EXR) files hold either vectors or that encoding, whichever is
///   nearer unit length (matmip's own EXR output holds vectors);
/// - a map whose blue channel is 0 everywhere holds only X and Y (BC5-style
///   two-channel maps): Z is rebuilt as sqrt(1 - x^2 - y^2), with a notice;
/// - a map that cannot be a tangent-space normal map is an error: most
///   vectors far shorter than unit length (a grey or height map under a normal
///   map's name), or most pointing into the surface (z < 0). Float vectors
///   longer than 1 are only unnormalised and are accepted.
fn stored_normals(r: &Raster, notices: &mut Vec<String>) -> Result<Vec<[f32; 3]>> {
    let n = r.width as usize * r.height as usize;
    let read = |encoded: bool| -> Vec<[f32; 3]> {
        (0..n)
            .map(|i| {
                [0, 1, 2].map(|c| {
                    let v = r.sample(i, c);
                    if encoded {
                        2.0 * v - 1.0
                    } else {
                        v
                    }
                })
            })
            .collect()
    };
    let median_length = |vectors: &[[f32; 3]]| {
        let stride = (vectors.len() / 65536).max(1);
        median(
            &mut vectors
                .iter()
                .step_by(stride)
                .map(|&v| length(v))
                .collect::<Vec<_>>(),
        )
    };
    let mut stored = read(true);
    if r.float {
        let vectors = read(false);
        if (median_length(&vectors) - 1.0).abs() < (median_length(&stored) - 1.0).abs() {
            stored = vectors;
        }
    }
    let invalid = |reason: String| Error::InvalidData {
        path: r.path.clone(),
        reason,
    };
    if stored.iter().all(|v| v[2] <= -1.0 + 1e-6) {
        let outside = stored
            .iter()
            .filter(|v| v[0] * v[0] + v[1] * v[1] > 1.05)
            .count();
        if 2 * outside > n {
            return Err(invalid(
                "not a normal map: blue is 0 everywhere and most (X, Y) lie outside the unit disc"
                    .into(),
            ));
        }
        notices.push(format!(
            "{}: blue is 0 everywhere: a two-channel (X, Y) normal map; Z rebuilt as sqrt(1 - x^2 - y^2)",
            r.path.display()
        ));
        for v in &mut stored {
            v[2] = (1.0 - v[0] * v[0] - v[1] * v[1]).max(0.0).sqrt();
        }
    }
    let typical = median_length(&stored);
    if typical.is_nan() || typical < 0.5 {
        return Err(invalid(format!(
            "not a normal map: its vectors are far shorter than unit length (median length {typical:.3}); a grey or height map under a normal map's name?"
        )));
    }
    let inward = stored.iter().filter(|v| v[2] < 0.0).count();
    if 2 * inward > n {
        return Err(invalid(format!(
            "not a tangent-space normal map: {:.0} % of its normals point into the surface (z < 0)",
            100.0 * inward as f64 / n as f64
        )));
    }
    Ok(stored)
}
