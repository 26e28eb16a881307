//! Writes mip levels as per-level PNG or EXR files, `<map>_mip<k>.<ext>`, or
//! as one KTX2 file per map holding the whole chain, `<map>.ktx2`.
//! The files of one output folder form a set ([`OutputSet`]): written under
//! temporary names and renamed into place together once all are written, so
//! a failed or killed run never damages the previous output.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::color::linear_to_srgb;
use super::convention::NormalConvention;
use super::ktx2::UastcLevel;
use super::level_map::LevelMap;
use super::png_out::PngStream;
use super::Material;
use crate::brdf::tensor::to_khr_anisotropy;
use crate::error::{Error, Result};

/// File format of the written levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum OutputFormat {
    Png,
    /// 32-bit float, linear color, normals as vectors in [-1, 1].
    Exr,
    /// KTX 2.0, one file per map with every level ([`super::ktx2`]);
    /// `zstd`: Zstandard supercompression; `uastc`: UASTC blocks by Basis
    /// Universal (`KHR_texture_basisu`), at that encoder level, instead of
    /// plain texels.
    Ktx2 {
        zstd: bool,
        uastc: Option<UastcLevel>,
    },
}

/// Bit depth of PNG output.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum PngDepth {
    /// 8-bit base color and metallic, 16-bit normal, roughness and height.
    Auto,
    Eight,
    Sixteen,
}

/// Deflate effort of PNG output; the texels are the same at every level.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum PngCompression {
    /// The png crate's PNG-tuned deflate (fdeflate): an order of magnitude
    /// faster to encode than `Balanced`, files about 40 % larger (measured
    /// in the README's `matmip mips` section).
    Fast,
    /// zlib-style deflate at its default level.
    Balanced,
    /// The smallest files, slower than `Balanced`.
    High,
}

impl PngCompression {
    pub(crate) fn encoder_setting(self) -> png::Compression {
        match self {
            PngCompression::Fast => png::Compression::Fast,
            PngCompression::Balanced => png::Compression::Balanced,
            PngCompression::High => png::Compression::High,
        }
    }
}

/// How to write levels.
#[derive(Clone, Debug)]
pub struct WriteOptions {
    pub format: OutputFormat,
    pub png_depth: PngDepth,
    pub png_compression: PngCompression,
    /// Convention of the written normal maps.
    pub normal_convention: NormalConvention,
    /// Also the packed occlusion-roughness-metallic map of glTF per level.
    pub pack_orm: bool,
}

/// The maps an output writes per level: every one of [`LevelMap::ALL`],
/// occlusion when the material has it, the packed ORM map when asked for.
pub fn written_maps(has_occlusion: bool, options: &WriteOptions) -> Vec<LevelMap> {
    let mut maps = LevelMap::ALL.to_vec();
    maps.extend(has_occlusion.then_some(LevelMap::Occlusion));
    maps.extend(
        options
            .pack_orm
            .then_some(LevelMap::OcclusionRoughnessMetallic),
    );
    maps
}

/// One written file.
#[derive(Clone, Debug, serde::Serialize)]
pub struct WrittenFile {
    pub map: LevelMap,
    pub level: usize,
    pub width: u32,
    pub height: u32,
    #[serde(serialize_with = "super::serialize_path")]
    pub path: PathBuf,
}

/// A temporary name for a file `name`, unique to this writer: the process
/// and a count of the names it has handed out, so that threads writing the
/// same file side by side never share one (`.<name>.matmip-<pid>.<n>.tmp`).
fn temp_name(name: &str) -> String {
    static NAMES: AtomicU64 = AtomicU64::new(0);
    let n = NAMES.fetch_add(1, Ordering::Relaxed);
    format!(".{name}.matmip-{}.{n}.tmp", std::process::id())
}

/// The process that staged `file_name`, if it is one of matmip's temporaries
/// (also the `.<name>.matmip-<pid>.tmp` and `.<name>.tmp<pid>` names of
/// earlier versions).
fn temp_owner(file_name: &str) -> Option<u32> {
    let rest = file_name.strip_prefix('.')?;
    if let Some(stem) = rest.strip_suffix(".tmp") {
        let (_, writer) = stem.rsplit_once(".matmip-")?;
        return writer.split('.').next()?.parse().ok();
    }
    let (_, pid) = rest.rsplit_once(".tmp")?;
    pid.parse().ok()
}

/// Whether process `pid` is still running (where the platform can tell;
/// elsewhere only this process counts as running).
fn running(pid: u32) -> bool {
    pid == std::process::id()
        || (cfg!(target_os = "linux") && Path::new("/proc").join(pid.to_string()).exists())
}

/// Removes the temporaries that dead matmip processes left in `dir`.
fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let stale = name
            .to_str()
            .and_then(temp_owner)
            .is_some_and(|pid| !running(pid));
        if stale && entry.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// An output folder whose files are replaced as one set: each file is first
/// written under a temporary name (`.<name>.matmip-<pid>.<n>.tmp`) and only
/// [`OutputSet::commit`] renames them into place, in the order they were
/// staged. The last file staged is the set's record (the manifest): its old
/// version is removed before the first rename and the new one goes in last,
/// so a folder that has a manifest always holds the whole set it lists.
///
/// Until the commit the previous output is untouched: a failed write (a full
/// disk, a bad argument found late) or a killed process leaves it as it was.
/// Dropping an uncommitted set removes its temporaries (and the folders it
/// made); temporaries of a killed run are removed by the next
/// [`OutputSet::begin`] on that folder. Two processes must not write one
/// folder at the same time.
pub struct OutputSet {
    dir: PathBuf,
    /// Folders this set made, deepest last (removed again if it is dropped).
    created: Vec<PathBuf>,
    /// (temporary, final) paths, in staging order.
    staged: Vec<(PathBuf, PathBuf)>,
    committed: bool,
}

impl OutputSet {
    /// Opens `dir` (made if needed) for a new set, after checking that it is
    /// writable and removing stale temporaries. Call it before any long work,
    /// so that an unwritable output is found first.
    pub fn begin(dir: &Path) -> Result<OutputSet> {
        check_output_dir(dir)?;
        let mut set = OutputSet {
            dir: dir.to_path_buf(),
            created: vec![],
            staged: vec![],
            committed: false,
        };
        set.make_dir(dir)?;
        remove_stale_temporaries(dir);
        let probe = dir.join(temp_name("write-probe"));
        File::create(&probe).map_err(|e| Error::output(dir, e))?;
        let _ = std::fs::remove_file(&probe);
        Ok(set)
    }

    /// The output folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Makes `dir` and its missing parents, remembering which it made.
    fn make_dir(&mut self, dir: &Path) -> Result<()> {
        let mut missing = vec![];
        let mut probe = Some(dir);
        while let Some(p) = probe.filter(|p| !p.as_os_str().is_empty() && !p.exists()) {
            missing.push(p.to_path_buf());
            probe = p.parent();
        }
        for d in missing.into_iter().rev() {
            match std::fs::create_dir(&d) {
                Ok(()) => self.created.push(d),
                // Made meanwhile by another writer: theirs, not this set's.
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(Error::output(&d, e)),
            }
        }
        Ok(())
    }

    /// Stages the file `name` (relative to the folder; it may name a
    /// subfolder): `write` writes it at the temporary path it is given.
    /// Returns the path the file will have once committed.
    pub fn stage(
        &mut self,
        name: &str,
        write: impl FnOnce(&Path) -> Result<()>,
    ) -> Result<PathBuf> {
        let target = self.reserve(name)?;
        target.write(write)?;
        Ok(target.path)
    }

    /// Registers `name` as staged and returns where to write it, for
    /// callers that write several files in parallel ([`Staged::write`]).
    fn reserve(&mut self, name: &str) -> Result<Staged> {
        let path = self.dir.join(name);
        let (Some(parent), Some(file)) = (path.parent(), path.file_name()) else {
            return Err(Error::output(&path, "not a file name"));
        };
        let parent = parent.to_path_buf();
        self.make_dir(&parent)?;
        let tmp = parent.join(temp_name(&file.to_string_lossy()));
        self.staged.push((tmp.clone(), path.clone()));
        Ok(Staged { tmp, path })
    }

    /// Stages a file holding `bytes`.
    pub fn stage_bytes(&mut self, name: &str, bytes: &[u8]) -> Result<PathBuf> {
        self.stage(name, |tmp| {
            std::fs::write(tmp, bytes).map_err(|e| Error::output(tmp, e))
        })
    }

    /// Renames every staged file into place, the last one (the record) last.
    pub fn commit(mut self) -> Result<()> {
        if let Some((_, record)) = self.staged.last() {
            match std::fs::remove_file(record) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(Error::output(record, e))
                }
                _ => {}
            }
        }
        for (tmp, path) in &self.staged {
            std::fs::rename(tmp, path).map_err(|e| Error::output(path, e))?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if self.committed {
            return;
        }
        for (tmp, _) in &self.staged {
            let _ = std::fs::remove_file(tmp);
        }
        for dir in self.created.iter().rev() {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(temp_name(&name));
    let result = std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, path));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::output(path, e));
    }
    Ok(())
}

/// Fails early, before any work, when `dir` cannot become an output folder:
/// it (or its nearest existing ancestor) must be a folder.
pub fn check_output_dir(dir: &Path) -> Result<()> {
    let mut probe = Some(dir);
    while let Some(p) = probe {
        if p.exists() {
            return if p.is_dir() {
                Ok(())
            } else {
                Err(Error::output(
                    dir,
                    format!("{} is not a folder", p.display()),
                ))
            };
        }
        probe = p.parent().filter(|q| !q.as_os_str().is_empty());
    }
    Ok(())
}

fn extension(format: OutputFormat) -> &'static str {
    match format {
        OutputFormat::Png => "png",
        OutputFormat::Exr => "exr",
        OutputFormat::Ktx2 { .. } => "ktx2",
    }
}

/// Stages every level of `levels` in `out` as `<map>_mip<k>.<ext>` (one
/// `<map>.ktx2` per map for KTX2); they appear when `out` is committed.
/// `on_file` is called after each file with the count so far and the total.
pub fn write_levels(
    levels: &[Material],
    out: &mut OutputSet,
    options: &WriteOptions,
    on_file: &mut dyn FnMut(usize, usize),
) -> Result<Vec<WrittenFile>> {
    let ext = extension(options.format);
    let has_occlusion = levels.first().is_some_and(|l| !l.occlusion.is_empty());
    let maps = written_maps(has_occlusion, options);
    let files = if matches!(options.format, OutputFormat::Ktx2 { .. }) {
        maps.iter()
            .map(|&map| (levels, map, 0, format!("{map}.{ext}")))
            .collect()
    } else {
        level_files(0, levels, &maps, ext)
    };
    write_set(out, files, options, on_file)
}

/// One file per map of `maps` of each of `levels`, the first being level `first`.
fn level_files<'a>(
    first: usize,
    levels: &'a [Material],
    maps: &[LevelMap],
    ext: &str,
) -> FileSet<'a> {
    (0..levels.len())
        .flat_map(|i| {
            let k = first + i;
            maps.iter()
                .map(move |&map| (&levels[i..=i], map, k, level_file_name(map, k, ext)))
        })
        .collect()
}

fn level_file_name(map: LevelMap, level: usize, ext: &str) -> String {
    format!("{map}_mip{level}.{ext}")
}

/// PNG levels written as a banded build makes them
/// ([`crate::banded`]): the finest levels band by band of rows, as open
/// streams, the coarse ones whole; all staged in one [`OutputSet`], so the
/// set appears whole or not at all as [`write_levels`]'s does.
pub struct StreamedLevels<'a> {
    out: &'a mut OutputSet,
    options: WriteOptions,
    /// The maps of every level ([`written_maps`]).
    maps: Vec<LevelMap>,
    /// Per streamed level, one stream per map of `maps`, and the files.
    streams: Vec<Vec<(PngStream, Staged)>>,
    files: Vec<WrittenFile>,
}

impl<'a> StreamedLevels<'a> {
    /// Stages levels `0..sizes.len()` (of those sizes) in `out`, to be
    /// written band by band, for a material with or without an occlusion
    /// map. PNG only: the other formats need whole levels.
    pub fn begin(
        out: &'a mut OutputSet,
        options: &WriteOptions,
        sizes: &[(u32, u32)],
        has_occlusion: bool,
    ) -> Result<Self> {
        if options.format != OutputFormat::Png {
            return Err(Error::InvalidArgument(
                "a banded build (a memory budget smaller than the whole material) writes PNG only"
                    .into(),
            ));
        }
        let maps = written_maps(has_occlusion, options);
        let mut streams = vec![];
        let mut files = vec![];
        for (k, &size) in sizes.iter().enumerate() {
            let mut level = vec![];
            for &map in &maps {
                let target = out.reserve(&level_file_name(map, k, extension(options.format)))?;
                let png = PngStream::create(&target.tmp, size, map.channels(), map, options)
                    .map_err(|e| target.name_errors(e))?;
                files.push(WrittenFile {
                    map,
                    level: k,
                    width: size.0,
                    height: size.1,
                    path: target.path.clone(),
                });
                level.push((png, target));
            }
            streams.push(level);
        }
        Ok(StreamedLevels {
            out,
            options: options.clone(),
            maps,
            streams,
            files,
        })
    }

    /// Appends `rows` (full-width rows of level `level`, in order) to that level's files.
    pub fn write_rows(&mut self, level: usize, rows: &Material) -> Result<()> {
        let Some(streams) = self.streams.get_mut(level) else {
            return Err(Error::Internal(format!("level {level} is not streamed")));
        };
        let options = &self.options;
        streams
            .par_iter_mut()
            .zip(self.maps.par_iter())
            .map(|((png, target), &map)| {
                let (_, values) = channels(rows, map, options);
                png.write_rows(&values).map_err(|e| target.name_errors(e))
            })
            .collect::<Result<Vec<()>>>()?;
        Ok(())
    }

    /// Ends the streamed levels and writes `coarse`, whole, as the levels after them.
    pub fn finish(self, coarse: &[Material]) -> Result<Vec<WrittenFile>> {
        let first = self.streams.len();
        let mut files = self.files;
        self.streams
            .into_iter()
            .flatten()
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|(png, target)| png.finish().map_err(|e| target.name_errors(e)))
            .collect::<Result<Vec<()>>>()?;
        let ext = extension(self.options.format);
        files.extend(write_set(
            self.out,
            level_files(first, coarse, &self.maps, ext),
            &self.options,
            &mut |_, _| {},
        )?);
        Ok(files)
    }
}

/// Stages one material's maps in `out` as `<prefix>_<map>.<ext>` (the
/// Substance-style names matmip reads back); `prefix` may start with a
/// subfolder (`alpha-0.50/morph`).
pub fn write_material(
    material: &Material,
    out: &mut OutputSet,
    prefix: &str,
    options: &WriteOptions,
) -> Result<Vec<WrittenFile>> {
    let ext = extension(options.format);
    let levels = std::slice::from_ref(material);
    let occlusion = (!material.occlusion.is_empty()).then_some(LevelMap::Occlusion);
    let files = LevelMap::MATERIAL
        .into_iter()
        .chain(occlusion)
        .map(|map| (levels, map, 0, format!("{prefix}_{map}.{ext}")))
        .collect();
    write_set(out, files, options, &mut |_, _| {})
}

/// A file registered in an [`OutputSet`]: its temporary and final paths.
struct Staged {
    tmp: PathBuf,
    path: PathBuf,
}

impl Staged {
    /// Runs `write` on the temporary; errors name the file the user asked
    /// for, not its temporary.
    fn write(&self, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
        write(&self.tmp).map_err(|e| self.name_errors(e))
    }

    /// `e`, naming the file the user asked for where it names the temporary.
    fn name_errors(&self, e: Error) -> Error {
        match e {
            Error::Output { path: p, reason } if p == self.tmp => Error::output(&self.path, reason),
            e => e,
        }
    }
}

/// Files to write: the levels each holds (one, or the chain for KTX2), the
/// map, the first level's index and the file name.
type FileSet<'a> = Vec<(&'a [Material], LevelMap, usize, String)>;

fn write_set(
    out: &mut OutputSet,
    files: FileSet<'_>,
    options: &WriteOptions,
    on_file: &mut dyn FnMut(usize, usize),
) -> Result<Vec<WrittenFile>> {
    let total = files.len();
    let targets = files
        .iter()
        .map(|(.., name)| out.reserve(name))
        .collect::<Result<Vec<_>>>()?;
    // Encoding is the cost (PNG deflate, EXR compression): files are written
    // in parallel, a few per thread between progress reports.
    let jobs: Vec<_> = files.iter().zip(&targets).collect();
    let mut done = 0;
    for batch in jobs.chunks(2 * rayon::current_num_threads().max(1)) {
        batch
            .par_iter()
            .map(|((levels, map, ..), target)| {
                target.write(|tmp| write_one(levels, *map, tmp, options))
            })
            .collect::<Result<Vec<()>>>()?;
        done += batch.len();
        on_file(done, total);
    }
    Ok(files
        .iter()
        .zip(targets)
        .map(|((levels, map, k, _), target)| WrittenFile {
            map: *map,
            level: *k,
            width: levels[0].width,
            height: levels[0].height,
            path: target.path,
        })
        .collect())
}

/// Per-texel values of `map`: 3 channels (color, normal) or 1 (grey), as written.
fn channels(level: &Material, map: LevelMap, options: &WriteOptions) -> (usize, Vec<f32>) {
    map_values(
        level,
        map,
        options.format == OutputFormat::Png,
        options.normal_convention,
    )
}

/// Per-texel values of `map`: 3 channels or 1.
/// `encoded`: as 8/16-bit images store them (sRGB color, 0.5 v + 0.5
/// vectors, c + 0.5), else linear values as EXR stores them.
pub(crate) fn map_values(
    level: &Material,
    map: LevelMap,
    encoded: bool,
    convention: NormalConvention,
) -> (usize, Vec<f32>) {
    let srgb = encoded;
    let flip = convention == NormalConvention::Dx;
    let values = match map {
        LevelMap::BaseColor => level
            .base_color
            .iter()
            .flat_map(|c| c.map(|v| if srgb { linear_to_srgb(v) } else { v }))
            .collect(),
        LevelMap::Normal => level
            .normal
            .iter()
            .flat_map(|n| {
                let n = [n[0], if flip { -n[1] } else { n[1] }, n[2]];
                n.map(|v| if srgb { 0.5 * v + 0.5 } else { v })
            })
            .collect(),
        LevelMap::Roughness => level
            .roughness
            .iter()
            .map(|t| t.perceptual_isotropic())
            .collect(),
        LevelMap::Tensor => level
            .roughness
            .iter()
            .flat_map(|t| [t.a, t.b, if srgb { t.c + 0.5 } else { t.c }])
            .collect(),
        LevelMap::Anisotropy => level
            .roughness
            .iter()
            .flat_map(|t| {
                let k = to_khr_anisotropy(*t);
                let (x, y) = (k.rotation.cos(), k.rotation.sin());
                let d = if srgb {
                    [0.5 * x + 0.5, 0.5 * y + 0.5]
                } else {
                    [x, y]
                };
                [d[0], d[1], k.strength]
            })
            .collect(),
        LevelMap::AnisotropyRoughness => level
            .roughness
            .iter()
            .map(|t| to_khr_anisotropy(*t).roughness)
            .collect(),
        LevelMap::Metallic => level.metallic.clone(),
        LevelMap::Height => level.height_map.clone(),
        LevelMap::Occlusion => occlusion_or_none(level),
        LevelMap::OcclusionRoughnessMetallic => occlusion_or_none(level)
            .into_iter()
            .zip(&level.roughness)
            .zip(&level.metallic)
            .flat_map(|((o, t), &m)| [o, t.perceptual_isotropic(), m])
            .collect(),
    };
    (map.channels(), values)
}

/// The level's ambient occlusion, 1 (none) where it has no occlusion map.
pub(crate) fn occlusion_or_none(level: &Material) -> Vec<f32> {
    if level.occlusion.is_empty() {
        vec![1.0; level.texels()]
    } else {
        level.occlusion.clone()
    }
}

fn write_one(levels: &[Material], map: LevelMap, tmp: &Path, options: &WriteOptions) -> Result<()> {
    let level = &levels[0];
    let (w, h) = (level.width, level.height);
    let bytes_to = |write: &dyn Fn(&mut BufWriter<File>) -> std::result::Result<(), String>| {
        let file = File::create(tmp).map_err(|e| Error::output(tmp, e))?;
        let mut out = BufWriter::new(file);
        write(&mut out).map_err(|e| Error::output(tmp, e))?;
        out.flush().map_err(|e| Error::output(tmp, e))?;
        out.get_ref().sync_all().map_err(|e| Error::output(tmp, e))
    };
    match options.format {
        OutputFormat::Png => {
            let (nc, values) = channels(level, map, options);
            let mut png = PngStream::create(tmp, (w, h), nc, map, options)?;
            png.write_rows(&values)?;
            png.finish()
        }
        OutputFormat::Exr => {
            let (nc, values) = channels(level, map, options);
            bytes_to(&|out| write_exr(out, w, h, nc, &values).map_err(|e| e.to_string()))
        }
        OutputFormat::Ktx2 { zstd, uastc } => {
            let bytes = ktx2_file(levels, map, options.normal_convention, zstd, uastc)?;
            bytes_to(&|out| out.write_all(&bytes).map_err(|e| e.to_string()))
        }
    }
}

/// The KTX2 file of `map` over `levels`: plain texels, or UASTC blocks.
pub(crate) fn ktx2_file(
    levels: &[Material],
    map: LevelMap,
    convention: NormalConvention,
    zstd: bool,
    uastc: Option<UastcLevel>,
) -> Result<Vec<u8>> {
    match uastc {
        #[cfg(feature = "basisu")]
        Some(level) => super::basisu::encode_uastc_ktx2(levels, map, convention, zstd, level),
        #[cfg(not(feature = "basisu"))]
        Some(_) => Err(Error::InvalidArgument(
            "UASTC KTX2 needs matmip built with its basisu feature".into(),
        )),
        None => Ok(super::ktx2::encode_ktx2(levels, map, convention, zstd)),
    }
}

fn write_exr(
    out: &mut BufWriter<File>,
    w: u32,
    h: u32,
    nc: usize,
    values: &[f32],
) -> exr::error::Result<()> {
    use exr::prelude::*;
    let names: &[&str] = if nc == 3 { &["R", "G", "B"] } else { &["Y"] };
    let list: SmallVec<[AnyChannel<FlatSamples>; 4]> = names
        .iter()
        .enumerate()
        .map(|(c, name)| {
            AnyChannel::new(
                *name,
                FlatSamples::F32(values.iter().skip(c).step_by(nc).copied().collect()),
            )
        })
        .collect();
    let layer = Layer::new(
        (w as usize, h as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    Image::from_layer(layer).write().to_buffered(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporaries_are_unique_to_each_writer_and_name_their_process() {
        let (a, b) = (temp_name("x.png"), temp_name("x.png"));
        assert_ne!(a, b);
        assert_eq!(temp_owner(&a), Some(std::process::id()));
        // The names of earlier versions still name their process.
        assert_eq!(temp_owner(".x.png.matmip-42.tmp"), Some(42));
        assert_eq!(temp_owner(".x.png.tmp42"), Some(42));
        assert_eq!(temp_owner("x.png"), None);
    }
}
