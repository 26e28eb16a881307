//! Decodes one map file (PNG 8/16-bit, JPEG, EXR half/float) into interleaved
//! f32 samples, with size and finiteness checks that name the file.

use std::path::Path;

use image::DynamicImage;

use super::rows::{MapHeader, Samples};
use super::MAX_SIZE;
use crate::error::{Error, Result};

/// A decoded image: its header and `channels` interleaved samples per
/// texel. Integer formats are normalised to [0, 1]; EXR samples are kept
/// as stored.
#[derive(Clone, Debug)]
pub struct Raster {
    pub header: MapHeader,
    pub data: Vec<f32>,
}

impl Raster {
    /// Sample `channel` of texel `i`; channels past the last repeat the last
    /// color channel (grey maps read the same in R, G and B).
    pub fn sample(&self, i: usize, channel: usize) -> f32 {
        let samples = Samples {
            data: &self.data,
            channels: self.header.channels,
        };
        samples.sample(i, channel)
    }
}

fn check_size(path: &Path, width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 || width > MAX_SIZE || height > MAX_SIZE {
        return Err(Error::BadSize {
            path: path.into(),
            width,
            height,
            max: MAX_SIZE,
        });
    }
    Ok(())
}

fn is_exr(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"))
}

/// Fails unless `path` is a readable regular file (following symlinks):
/// a missing file, a dangling symlink, a folder or a FIFO under a map's name
/// is an error, never a silently skipped map.
fn check_file(path: &Path) -> Result<()> {
    let what = match std::fs::metadata(path) {
        Ok(m) if m.is_file() => return Ok(()),
        Ok(m) if m.is_dir() => "a folder",
        Ok(_) => "a FIFO, socket or device",
        Err(_) if path.symlink_metadata().is_ok() => "a symbolic link to nothing (or a loop)",
        Err(_) => return Err(Error::NotFound { path: path.into() }),
    };
    Err(Error::NotAFile {
        path: path.into(),
        what,
    })
}

/// The bytes of the input file `path`, with the errors of [`check_file`]
/// (missing, a folder, a FIFO, a dangling link) or a decode error.
pub(crate) fn read_input(path: &Path) -> Result<Vec<u8>> {
    check_file(path)?;
    std::fs::read(path).map_err(|e| Error::decode(path, e))
}

/// The width and height in `path`'s header, without decoding the pixels.
pub fn dimensions(path: &Path) -> Result<(u32, u32)> {
    check_file(path)?;
    let (width, height) = if is_exr(path) {
        let meta = exr::prelude::MetaData::read_from_file(path, false)
            .map_err(|e| Error::decode(path, e))?;
        let header = meta
            .headers
            .first()
            .ok_or_else(|| Error::decode(path, "no layer"))?;
        let side = |v: usize| v.min(u32::MAX as usize) as u32;
        (side(header.layer_size.0), side(header.layer_size.1))
    } else {
        image::ImageReader::open(path)
            .map_err(|e| Error::decode(path, e))?
            .with_guessed_format()
            .map_err(|e| Error::decode(path, e))?
            .into_dimensions()
            .map_err(|e| Error::decode(path, e))?
    };
    check_size(path, width, height)?;
    Ok((width, height))
}

/// Decodes `path`, choosing the decoder from the file's content, after
/// checking it as [`dimensions`] does.
pub fn read(path: &Path) -> Result<Raster> {
    dimensions(path)?;
    decode(path)
}

/// Decodes `path` whose header [`dimensions`] has already checked.
pub(crate) fn decode(path: &Path) -> Result<Raster> {
    let raster = if is_exr(path) {
        read_exr(path)?
    } else {
        read_image(path)?
    };
    if let Some(i) = raster.data.iter().position(|v| !v.is_finite()) {
        let (channels, width) = (raster.header.channels, raster.header.width);
        let texel = i / channels;
        let (x, y) = (texel as u32 % width, texel as u32 / width);
        return Err(Error::InvalidData {
            path: path.into(),
            reason: format!(
                "non-finite value {} at texel ({x}, {y}), channel {}",
                raster.data[i],
                i % channels
            ),
        });
    }
    Ok(raster)
}

fn read_image(path: &Path) -> Result<Raster> {
    let mut reader = image::ImageReader::open(path)
        .map_err(|e| Error::decode(path, e))?
        .with_guessed_format()
        .map_err(|e| Error::decode(path, e))?;
    reader.no_limits();
    let image = reader.decode().map_err(|e| Error::decode(path, e))?;
    let (width, height) = (image.width(), image.height());
    let channels = image.color().channel_count() as usize;
    let (bits, data): (u8, Vec<f32>) = match image {
        DynamicImage::ImageLuma8(b) => (8, unorm8(b.as_raw())),
        DynamicImage::ImageLumaA8(b) => (8, unorm8(b.as_raw())),
        DynamicImage::ImageRgb8(b) => (8, unorm8(b.as_raw())),
        DynamicImage::ImageRgba8(b) => (8, unorm8(b.as_raw())),
        DynamicImage::ImageLuma16(b) => (16, unorm16(b.as_raw())),
        DynamicImage::ImageLumaA16(b) => (16, unorm16(b.as_raw())),
        DynamicImage::ImageRgb16(b) => (16, unorm16(b.as_raw())),
        DynamicImage::ImageRgba16(b) => (16, unorm16(b.as_raw())),
        DynamicImage::ImageRgb32F(b) => (32, b.into_raw()),
        DynamicImage::ImageRgba32F(b) => (32, b.into_raw()),
        other => {
            return Err(Error::decode(
                path,
                format!("unsupported pixel format {:?}", other.color()),
            ))
        }
    };
    Ok(Raster {
        header: MapHeader {
            path: path.into(),
            width,
            height,
            channels,
            bits,
            float: bits == 32,
        },
        data,
    })
}

fn unorm8(v: &[u8]) -> Vec<f32> {
    v.iter().map(|&x| unorm(x as f32, 8)).collect()
}

fn unorm16(v: &[u16]) -> Vec<f32> {
    v.iter().map(|&x| unorm(x as f32, 16)).collect()
}

/// An integer sample of `bits` bits as a value in [0, 1].
pub(crate) fn unorm(v: f32, bits: u8) -> f32 {
    v / ((1u32 << bits) - 1) as f32
}

/// The nearest `bits`-bit integer sample (8 or 16) of `v`, clamped to [0, 1]:
/// how files store values.
pub(crate) fn quantise(v: f32, bits: u8) -> u16 {
    (v.clamp(0.0, 1.0) * ((1u32 << bits) - 1) as f32).round() as u16
}

/// Which EXR channels to read, in order: R, G, B (and A), X, Y, Z (a
/// vector), or Y (grey), matched by
/// the last part of the name, so that a layer's `diffuse.R` counts as R; of
/// several layers, the first (in the file's sorted order) that has R or Y.
/// A file with a single channel of any name is read as that channel.
fn channel_order(names: &[String]) -> Option<Vec<usize>> {
    let split = |n: &str| match n.rsplit_once('.') {
        Some((layer, channel)) => (layer.to_string(), channel.to_string()),
        None => (String::new(), n.to_string()),
    };
    let parts: Vec<(String, String)> = names.iter().map(|n| split(n)).collect();
    let find = |layer: &str, channel: &str| {
        parts
            .iter()
            .position(|(l, c)| l == layer && c.eq_ignore_ascii_case(channel))
    };
    for (layer, _) in &parts {
        for names in [["R", "G", "B"], ["X", "Y", "Z"]] {
            let rgb: Vec<usize> = names.iter().filter_map(|c| find(layer, c)).collect();
            if rgb.len() == 3 {
                return Some(rgb.into_iter().chain(find(layer, "A")).collect());
            }
        }
        if let Some(y) = find(layer, "Y").or_else(|| find(layer, "R")) {
            return Some(vec![y]);
        }
    }
    (names.len() == 1).then(|| vec![0])
}

fn read_exr(path: &Path) -> Result<Raster> {
    use exr::prelude::{read_first_flat_layer_from_file, FlatSamples};
    let image = read_first_flat_layer_from_file(path).map_err(|e| Error::decode(path, e))?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.0 as u32, layer.size.1 as u32);
    let list = &layer.channel_data.list;
    let names: Vec<String> = list.iter().map(|c| c.name.to_string()).collect();
    let order = channel_order(&names).ok_or_else(|| {
        Error::decode(
            path,
            format!(
                "channels {}: no R, G, B or Y channel to read (matmip reads R/G/B[/A], Y, or a single channel, optionally in a layer such as diffuse.R)",
                names.join(", ")
            ),
        )
    })?;
    let bits = match list[order[0]].sample_data {
        FlatSamples::F16(_) => 16,
        _ => 32,
    };
    let planes: Vec<Vec<f32>> = order
        .iter()
        .map(|&i| list[i].sample_data.values_as_f32().collect())
        .collect();
    let channels = planes.len();
    let n = width as usize * height as usize;
    let mut data = vec![0.0; n * channels];
    for (c, plane) in planes.iter().enumerate() {
        if plane.len() != n {
            return Err(Error::decode(
                path,
                "channel size does not match the layer size",
            ));
        }
        for (i, &v) in plane.iter().enumerate() {
            data[i * channels + c] = v;
        }
    }
    Ok(Raster {
        header: MapHeader {
            path: path.into(),
            width,
            height,
            channels,
            bits,
            float: true,
        },
        data,
    })
}
