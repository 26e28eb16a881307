//! Loads a material from a folder of maps and reports what was found.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::convention::{ConventionEvidence, NormalConvention, SlopeSampler};
use super::naming::{classify, MapKind};
use super::raster;
use super::rows::{MapHeader, MapRows, Samples};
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
            chosen.push((kind, path, conv));
        }
        ignored.extend(it.map(|(p, _)| p));
    }
    if chosen.is_empty() {
        return Err(Error::NoMaps { path: dir.into() });
    }
    Ok(FolderMaps { chosen, ignored })
}

/// Loads the material in `dir`, every map decoded whole.
pub fn load_folder(dir: &Path, options: &LoadOptions) -> Result<(Material, LoadReport)> {
    let mut reader = FolderReader::open(dir, options, &mut |_, _| false)?;
    let material = reader.read_rows(reader.height)?;
    Ok((material, reader.report))
}

/// A material folder opened for reading in bands of rows: the headers are
/// checked, every map the rules need is read once to decide them (the
/// normal map's encoding and convention, the height range, the notices),
/// then [`FolderReader::read_rows`] gives the material a band at a time,
/// top first. Bands give exactly the texels of the whole load.
pub struct FolderReader {
    report: LoadReport,
    width: u32,
    height: u32,
    maps: BTreeMap<MapKind, MapRows>,
    rules: Rules,
}

impl FolderReader {
    /// Opens the material in `dir`. Once the headers are read,
    /// `stream(width, height)` says whether PNG maps are decoded as their
    /// rows are read (twice: once for the rules, once for the texels), so
    /// that memory follows the band size, instead of whole; other formats
    /// are decoded whole either way.
    pub fn open(
        dir: &Path,
        options: &LoadOptions,
        stream: &mut dyn FnMut(u32, u32) -> bool,
    ) -> Result<FolderReader> {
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
        let streamed = sizes.first().is_some_and(|(_, (w, h))| stream(*w, *h));
        let opened: Vec<Result<MapRows>> = chosen
            .par_iter()
            .map(|(_, path, _)| MapRows::open(path, streamed))
            .collect();
        let mut maps = BTreeMap::new();
        for ((kind, ..), map) in chosen.iter().zip(opened) {
            maps.insert(*kind, map?);
        }
        let first = maps
            .values()
            .next()
            .ok_or_else(|| Error::InvalidArgument("no maps".into()))?;
        let (width, height) = (first.header.width, first.header.height);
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
            maps: maps
                .iter()
                .map(|(kind, m)| FoundMap {
                    kind: *kind,
                    path: m.header.path.clone(),
                    width: m.header.width,
                    height: m.header.height,
                    channels: m.header.channels,
                    bits: m.header.bits,
                })
                .collect(),
            ignored,
            normal_convention: NormalConvention::Gl,
            convention_source: "no normal map",
            convention_evidence: None,
            notices: vec![],
        };
        let rules = Rules::decide(&mut maps, options, name_convention, &mut report)?;
        Ok(FolderReader {
            report,
            width,
            height,
            maps,
            rules,
        })
    }

    /// What the headers and the rules found.
    pub fn report(&self) -> &LoadReport {
        &self.report
    }

    /// Whether the material has ambient occlusion (its own map, or a packed ORM's R).
    pub fn has_occlusion(&self) -> bool {
        self.rules.occlusion.is_some()
    }

    /// The material's width and height.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The next `rows` rows of the material (fewer at the bottom).
    pub fn read_rows(&mut self, rows: u32) -> Result<Material> {
        let read: Vec<(MapKind, Result<Samples>)> = self
            .maps
            .par_iter_mut()
            .map(|(kind, map)| (*kind, map.next(rows)))
            .collect();
        let mut bands = BTreeMap::new();
        for (kind, samples) in read {
            bands.insert(kind, samples?);
        }
        let n = bands.values().next().map_or(0, |s| s.texels());
        Ok(self.rules.texels(&bands, self.width, n))
    }
}

/// Where a plane's values come from: a map's channel, or a default.
#[derive(Clone, Copy)]
enum Source {
    Map(MapKind, usize),
    Default,
}

/// How the stored normal vectors are read (docs/materials.md gives the rules).
#[derive(Clone, Copy)]
struct NormalRule {
    /// Integer files, and float files nearer unit length so, encode n = 2v - 1.
    encoded: bool,
    /// A two-channel (X, Y) map: Z = sqrt(1 - x^2 - y^2).
    rebuild_z: bool,
    /// DirectX convention: Y is flipped into GL.
    flip: bool,
}

impl NormalRule {
    /// A vector component stored as sample `v` under an encoding.
    fn component(encoded: bool, v: f32) -> f32 {
        if encoded {
            2.0 * v - 1.0
        } else {
            v
        }
    }

    /// The vector stored in samples (v0, v1, v2) under an encoding.
    fn stored(encoded: bool, v: [f32; 3]) -> [f32; 3] {
        v.map(|c| Self::component(encoded, c))
    }

    fn rebuilt(v: [f32; 3]) -> [f32; 3] {
        [
            v[0],
            v[1],
            (1.0 - v[0] * v[0] - v[1] * v[1]).max(0.0).sqrt(),
        ]
    }

    /// The unit GL-convention normal of samples `v`.
    fn normal(&self, v: [f32; 3]) -> [f32; 3] {
        let mut s = Self::stored(self.encoded, v);
        if self.rebuild_z {
            s = Self::rebuilt(s);
        }
        unit([s[0], if self.flip { -s[1] } else { s[1] }, s[2]])
    }
}

/// What a folder's maps decide for every texel.
struct Rules {
    /// Float base color (clamped) rather than sRGB-encoded.
    color_float: bool,
    /// Heights rescaled from [lo, lo + span] to [0, 1], for float maps outside [0, 1].
    height_range: Option<(f32, f32)>,
    normal: Option<NormalRule>,
    roughness: Source,
    /// 1 - value: the roughness source is a gloss map.
    gloss: bool,
    metallic: Source,
    /// Where ambient occlusion comes from; `None`: the material has none.
    occlusion: Option<Source>,
}

/// Rows read at a time while the rules are decided.
const RULE_ROWS: u32 = 64;
/// At most this many normals are sampled for the median lengths.
const LENGTH_SAMPLES: usize = 65536;

/// Per normal encoding (n = 2v - 1, or v as stored): what the rules count.
#[derive(Clone, Copy)]
struct EncodingCounts {
    /// Every z at -1 (blue 0): a two-channel map.
    all_blue_zero: bool,
    /// (x, y) outside the unit disc (x^2 + y^2 > 1.05).
    outside: usize,
    /// z < 0.
    inward: usize,
}

impl EncodingCounts {
    fn new() -> Self {
        EncodingCounts {
            all_blue_zero: true,
            outside: 0,
            inward: 0,
        }
    }

    fn add(&mut self, v: [f32; 3]) {
        self.all_blue_zero &= v[2] <= -1.0 + 1e-6;
        self.outside += (v[0] * v[0] + v[1] * v[1] > 1.05) as usize;
        self.inward += (v[2] < 0.0) as usize;
    }
}

/// One pass's statistics of a normal map.
struct NormalStats {
    stride: usize,
    /// Samples at every `stride`-th texel, for the median lengths.
    samples: Vec<[f32; 3]>,
    /// [encoded, as stored].
    counts: [EncodingCounts; 2],
    texels: usize,
}

impl NormalStats {
    fn new(n: usize) -> Self {
        NormalStats {
            stride: (n / LENGTH_SAMPLES).max(1),
            samples: vec![],
            counts: [EncodingCounts::new(); 2],
            texels: 0,
        }
    }

    fn push(&mut self, band: &Samples) {
        for i in 0..band.texels() {
            let v = [0, 1, 2].map(|c| band.sample(i, c));
            if (self.texels + i).is_multiple_of(self.stride) {
                self.samples.push(v);
            }
            self.counts[0].add(NormalRule::stored(true, v));
            self.counts[1].add(v);
        }
        self.texels += band.texels();
    }

    /// Median length of the samples under `encoded`, rebuilt or not.
    fn median_length(&self, encoded: bool, rebuild_z: bool) -> f32 {
        let mut lengths: Vec<f32> = self
            .samples
            .iter()
            .map(|&v| {
                let s = NormalRule::stored(encoded, v);
                length(if rebuild_z { NormalRule::rebuilt(s) } else { s })
            })
            .collect();
        median(&mut lengths)
    }
}

impl Rules {
    /// Reads the maps the rules need once (then rewinds them) and decides.
    fn decide(
        maps: &mut BTreeMap<MapKind, MapRows>,
        options: &LoadOptions,
        name_convention: Option<NormalConvention>,
        report: &mut LoadReport,
    ) -> Result<Rules> {
        let header = |k: MapKind| maps.get(&k).map(|m| m.header.clone());
        let (color, height, normal) = (
            header(MapKind::BaseColor),
            header(MapKind::Height),
            header(MapKind::Normal),
        );
        if let Some(n) = normal.as_ref().filter(|n| n.channels < 3) {
            return Err(Error::InvalidData {
                path: n.path.clone(),
                reason: format!(
                    "a normal map needs RGB, this file has {} channel(s)",
                    n.channels
                ),
            });
        }
        let detect = normal.is_some()
            && height.is_some()
            && options.normal_convention.is_none()
            && name_convention.is_none();
        let needed = |kind: MapKind, h: &Option<MapHeader>| match kind {
            MapKind::BaseColor => h.as_ref().is_some_and(|h| h.float),
            MapKind::Height => h.as_ref().is_some_and(|h| h.float) || detect,
            MapKind::Normal => h.is_some(),
            _ => false,
        };
        let pass = Pass::read(maps, options.edge, |kind| match kind {
            MapKind::BaseColor => needed(kind, &color),
            MapKind::Height => needed(kind, &height),
            MapKind::Normal => needed(kind, &normal),
            _ => false,
        })?;

        if let Some(c) = color.as_ref().filter(|c| c.float && pass.color_outside > 0) {
            report.notices.push(format!(
                "{}: {} color value(s) outside [0, 1] (an albedo is a reflectance) clamped",
                c.path.display(),
                pass.color_outside
            ));
        }
        if color.is_none() {
            report.notices.push(format!(
                "no base color map: using sRGB {} grey",
                defaults::BASE_COLOR_SRGB
            ));
        }
        let (lo, hi) = pass.height_range;
        let height_range = match &height {
            Some(h) if h.float && !(lo >= 0.0 && hi <= 1.0) => {
                report.notices.push(format!(
                    "height values span [{lo}, {hi}] in {}: rescaled to [0, 1]",
                    h.path.display()
                ));
                Some((lo, (hi - lo).max(f32::MIN_POSITIVE)))
            }
            Some(_) => None,
            None => {
                report
                    .notices
                    .push(format!("no height map: using a flat {}", defaults::HEIGHT));
                None
            }
        };
        let normal = match (&normal, &pass.normal) {
            (Some(header), Some(stats)) => {
                let mut rule = normal_rule(header, stats, report)?;
                let detected = detect.then(|| {
                    pass.slopes
                        .evidence(|v| NormalRule::component(rule.encoded, v))
                });
                let convention = resolve_convention(options, name_convention, detected, report);
                rule.flip = convention == NormalConvention::Dx;
                Some(rule)
            }
            _ => {
                report
                    .notices
                    .push("no normal map: using flat normals (0, 0, 1)".into());
                None
            }
        };
        let orm = maps
            .get(&MapKind::OcclusionRoughnessMetallic)
            .filter(|p| p.header.channels >= 3)
            .map(|p| p.header.path.clone());
        let path_of = |k: MapKind| maps.get(&k).map(|m| m.header.path.display().to_string());
        let (roughness, gloss) = if maps.contains_key(&MapKind::Roughness) {
            (Source::Map(MapKind::Roughness, 0), false)
        } else if let Some(g) = path_of(MapKind::Gloss) {
            report
                .notices
                .push(format!("roughness derived from gloss as 1 - gloss ({g})"));
            (Source::Map(MapKind::Gloss, 0), true)
        } else if let Some(p) = &orm {
            report.notices.push(format!(
                "roughness read from the G channel of {}",
                p.display()
            ));
            (Source::Map(MapKind::OcclusionRoughnessMetallic, 1), false)
        } else {
            report.notices.push(format!(
                "no roughness map: using a constant {}",
                defaults::ROUGHNESS
            ));
            (Source::Default, false)
        };
        let metallic = if maps.contains_key(&MapKind::Metallic) {
            Source::Map(MapKind::Metallic, 0)
        } else if let Some(p) = &orm {
            report.notices.push(format!(
                "metallic read from the B channel of {}",
                p.display()
            ));
            Source::Map(MapKind::OcclusionRoughnessMetallic, 2)
        } else {
            report.notices.push(format!(
                "no metallic map: using {} (dielectric)",
                defaults::METALLIC
            ));
            Source::Default
        };
        let occlusion = if maps.contains_key(&MapKind::Occlusion) {
            Some(Source::Map(MapKind::Occlusion, 0))
        } else if let Some(p) = &orm {
            report.notices.push(format!(
                "ambient occlusion read from the R channel of {}",
                p.display()
            ));
            Some(Source::Map(MapKind::OcclusionRoughnessMetallic, 0))
        } else {
            None
        };
        Ok(Rules {
            color_float: color.is_some_and(|c| c.float),
            height_range,
            normal,
            roughness,
            gloss,
            metallic,
            occlusion,
        })
    }

    /// The material of `bands` (the same rows of every map, `n` texels,
    /// `width` a row) under these rules.
    fn texels(&self, bands: &BTreeMap<MapKind, Samples>, width: u32, n: usize) -> Material {
        let band = |k: MapKind| bands.get(&k);
        let base_color = match band(MapKind::BaseColor) {
            Some(s) if self.color_float => (0..n)
                .map(|i| [0, 1, 2].map(|c| s.sample(i, c).clamp(0.0, 1.0)))
                .collect(),
            Some(s) => (0..n)
                .map(|i| [0, 1, 2].map(|c| srgb_to_linear(s.sample(i, c))))
                .collect(),
            None => vec![[srgb_to_linear(defaults::BASE_COLOR_SRGB); 3]; n],
        };
        let height_map = match band(MapKind::Height) {
            Some(s) => (0..n)
                .map(|i| match self.height_range {
                    Some((lo, span)) => (s.sample(i, 0) - lo) / span,
                    None => s.sample(i, 0),
                })
                .collect(),
            None => vec![defaults::HEIGHT; n],
        };
        let normal = match (band(MapKind::Normal), self.normal) {
            (Some(s), Some(rule)) => (0..n)
                .map(|i| rule.normal([0, 1, 2].map(|c| s.sample(i, c))))
                .collect(),
            _ => vec![defaults::NORMAL; n],
        };
        let channel = |source: Source, fallback: f32, f: &dyn Fn(f32) -> f32| match source {
            Source::Map(kind, c) => match band(kind) {
                Some(s) => (0..n).map(|i| f(s.sample(i, c))).collect(),
                None => vec![fallback; n],
            },
            Source::Default => vec![fallback; n],
        };
        let gloss = self.gloss;
        let perceptual = channel(self.roughness, defaults::ROUGHNESS, &|v| {
            if gloss {
                1.0 - v
            } else {
                v
            }
        });
        Material {
            width,
            height: (n / width.max(1) as usize) as u32,
            base_color,
            normal,
            roughness: perceptual
                .into_iter()
                .map(RoughnessTensor::from_perceptual)
                .collect(),
            metallic: channel(self.metallic, defaults::METALLIC, &|v| v.clamp(0.0, 1.0)),
            height_map,
            occlusion: self
                .occlusion
                .map_or_else(Vec::new, |s| channel(s, 1.0, &|v| v.clamp(0.0, 1.0))),
        }
    }
}

/// The statistics of one pass over the maps the rules read.
struct Pass {
    color_outside: usize,
    height_range: (f32, f32),
    normal: Option<NormalStats>,
    slopes: SlopeSampler,
}

impl Pass {
    /// Reads every map `wanted` names once, band by band, then rewinds them.
    fn read(
        maps: &mut BTreeMap<MapKind, MapRows>,
        edge: EdgeMode,
        wanted: impl Fn(MapKind) -> bool,
    ) -> Result<Pass> {
        let (width, height) = maps
            .values()
            .next()
            .map_or((1, 1), |m| (m.header.width, m.header.height));
        let n = width as usize * height as usize;
        let mut pass = Pass {
            color_outside: 0,
            height_range: (f32::MAX, f32::MIN),
            normal: None,
            slopes: SlopeSampler::new(width, height, edge),
        };
        let (mut color, mut heights, mut normals) = (None, None, None);
        for (kind, map) in maps.iter_mut().filter(|(k, _)| wanted(**k)) {
            match kind {
                MapKind::BaseColor => color = Some(map),
                MapKind::Height => heights = Some(map),
                MapKind::Normal => normals = Some(map),
                _ => {}
            }
        }
        let detect = heights.is_some() && normals.is_some();
        if normals.is_some() {
            pass.normal = Some(NormalStats::new(n));
        }
        let w = width as usize;
        for _ in (0..height).step_by(RULE_ROWS as usize) {
            if let Some(map) = color.as_mut() {
                let band = map.next(RULE_ROWS)?;
                pass.color_outside += band
                    .data
                    .iter()
                    .filter(|v| !(0.0..=1.0).contains(*v))
                    .count();
            }
            let hs: Vec<f32> = match heights.as_mut() {
                Some(map) => {
                    let band = map.next(RULE_ROWS)?;
                    (0..band.texels()).map(|i| band.sample(i, 0)).collect()
                }
                None => vec![],
            };
            let (lo, hi) = &mut pass.height_range;
            for &v in &hs {
                (*lo, *hi) = (lo.min(v), hi.max(v));
            }
            if let (Some(map), Some(stats)) = (normals.as_mut(), pass.normal.as_mut()) {
                let band = map.next(RULE_ROWS)?;
                stats.push(&band);
                if detect {
                    let row = w * band.channels;
                    for (y, normal_row) in band.data.chunks(row).enumerate() {
                        pass.slopes
                            .push_row(normal_row, band.channels, &hs[y * w..(y + 1) * w]);
                    }
                }
            }
        }
        for map in [color, heights, normals].into_iter().flatten() {
            map.rewind()?;
        }
        Ok(pass)
    }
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

/// The convention of the normal map: the flag's, the file name's, else the
/// one the height map shows (`detected`, when the folder has one).
fn resolve_convention(
    options: &LoadOptions,
    name_convention: Option<NormalConvention>,
    detected: Option<ConventionEvidence>,
    report: &mut LoadReport,
) -> NormalConvention {
    let (convention, source) = if let Some(c) = options.normal_convention {
        (c, "flag")
    } else if let Some(c) = name_convention {
        (c, "file name")
    } else if let Some(evidence) = detected {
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

/// How the normal map's vectors are stored, before the convention (docs/materials.md
/// gives the rules):
/// - integer files encode n = 2v - 1;
/// - float (EXR) files hold either vectors or that encoding, whichever is
///   nearer unit length (matmip's own EXR output holds vectors);
/// - a map whose blue channel is 0 everywhere holds only X and Y (BC5-style
///   two-channel maps): Z is rebuilt as sqrt(1 - x^2 - y^2), with a notice;
/// - a map that cannot be a tangent-space normal map is an error: most
///   vectors far shorter than unit length (a grey or height map under a normal
///   map's name), or most pointing into the surface (z < 0). Float vectors
///   longer than 1 are only unnormalised and are accepted.
fn normal_rule(
    header: &MapHeader,
    stats: &NormalStats,
    report: &mut LoadReport,
) -> Result<NormalRule> {
    let n = stats.texels;
    let encoded = !header.float
        || (stats.median_length(false, false) - 1.0).abs()
            >= (stats.median_length(true, false) - 1.0).abs();
    let counts = stats.counts[if encoded { 0 } else { 1 }];
    let invalid = |reason: String| Error::InvalidData {
        path: header.path.clone(),
        reason,
    };
    let rebuild_z = counts.all_blue_zero;
    if rebuild_z {
        if 2 * counts.outside > n {
            return Err(invalid(
                "not a normal map: blue is 0 everywhere and most (X, Y) lie outside the unit disc"
                    .into(),
            ));
        }
        report.notices.push(format!(
            "{}: blue is 0 everywhere: a two-channel (X, Y) normal map; Z rebuilt as sqrt(1 - x^2 - y^2)",
            header.path.display()
        ));
    }
    let typical = stats.median_length(encoded, rebuild_z);
    if typical.is_nan() || typical < 0.5 {
        return Err(invalid(format!(
            "not a normal map: its vectors are far shorter than unit length (median length {typical:.3}); a grey or height map under a normal map's name?"
        )));
    }
    let inward = if rebuild_z { 0 } else { counts.inward };
    if 2 * inward > n {
        return Err(invalid(format!(
            "not a tangent-space normal map: {:.0} % of its normals point into the surface (z < 0)",
            100.0 * inward as f64 / n as f64
        )));
    }
    Ok(NormalRule {
        encoded,
        rebuild_z,
        flip: false,
    })
}
