//! Decodes one map file (PNG 8/16-bit, JPEG, EXR half/float) into interleaved
//! f32 samples, with size and finiteness checks that name the file.

use std::path::{Path, PathBuf};

use image::DynamicImage;

use super::MAX_SIZE;
use crate::error::{Error, Result};

/// A decoded image: `channels` interleaved samples per texel. Integer formats
/// are normalised to [0, 1]; EXR samples are kept as stored.
#[derive(Clone, Debug)]
pub struct Raster {
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    pub channels: usize,
    /// Bits per sample in the file: 8, 16 (integer), 16 (half) or 32 (float).
    pub bits: u8,
    /// True for EXR (linear floating point), false for integer formats.
    pub float: bool,
    pub data: Vec<f32>,
}

impl Raster {
    /// Sample `channel` of texel `i`; channels past the last repeat the last
    /// colour channel (grey maps read the same in R, G and B).
    pub fn sample(&self, i: usize, channel: usize) -> f32 {
        let c = channel.min(self.colour_channels() - 1);
        self.data[i * self.channels + c]
    }

    fn colour_channels(&self) -> usize {
        if self.channels == 2 || self.channels == 4 {
            self.channels - 1
        } else {
            self.channels
        }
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

/// Decodes `path`, choosing the decoder from the file's content.
pub fn read(path: &Path) -> Result<Raster> {
    let is_exr = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    let raster = if is_exr {
        read_exr(path)?
    } else {
        read_image(path)?
    };
    if let Some(i) = raster.data.iter().position(|v| !v.is_finite()) {
        let texel = i / raster.channels;
        let (x, y) = (texel as u32 % raster.width, texel as u32 / raster.width);
        return Err(Error::InvalidData {
            path: path.into(),
            reason: format!(
                "non-finite value {} at texel ({x}, {y}), channel {}",
                raster.data[i],
                i % raster.channels
            ),
        });
    }
    Ok(raster)
}

fn read_image(path: &Path) -> Result<Raster> {
    let open = || {
        image::ImageReader::open(path)
            .map_err(|e| Error::decode(path, e))?
            .with_guessed_format()
            .map_err(|e| Error::decode(path, e))
    };
    let (width, height) = open()?
        .into_dimensions()
        .map_err(|e| Error::decode(path, e))?;
    check_size(path, width, height)?;
    let mut reader = open()?;
    reader.no_limits();
    let image = reader.decode().map_err(|e| Error::decode(path, e))?;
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
        path: path.into(),
        width,
        height,
        channels,
        bits,
        float: bits == 32,
        data,
    })
}

fn unorm8(v: &[u8]) -> Vec<f32> {
    v.iter().map(|&x| x as f32 / 255.0).collect()
}

fn unorm16(v: &[u16]) -> Vec<f32> {
    v.iter().map(|&x| x as f32 / 65535.0).collect()
}

fn read_exr(path: &Path) -> Result<Raster> {
    use exr::prelude::{read_first_flat_layer_from_file, FlatSamples, MetaData};
    let meta = MetaData::read_from_file(path, false).map_err(|e| Error::decode(path, e))?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| Error::decode(path, "no layer"))?;
    let (w, h) = (header.layer_size.0, header.layer_size.1);
    check_size(
        path,
        w.min(u32::MAX as usize) as u32,
        h.min(u32::MAX as usize) as u32,
    )?;
    let image = read_first_flat_layer_from_file(path).map_err(|e| Error::decode(path, e))?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.0 as u32, layer.size.1 as u32);
    // Pick R, G, B, A (or Y, or the first channels) in that order.
    let list = &layer.channel_data.list;
    let find = |name: &str| list.iter().position(|c| c.name.eq_case_insensitive(name));
    let mut order: Vec<usize> = ["R", "G", "B"].iter().filter_map(|n| find(n)).collect();
    if order.is_empty() {
        order = find("Y").into_iter().collect();
    }
    if order.is_empty() {
        order = (0..list.len().min(3)).collect();
    }
    if let Some(a) = find("A") {
        if order.len() == 3 {
            order.push(a);
        }
    }
    if order.is_empty() {
        return Err(Error::decode(path, "no channels"));
    }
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
        path: path.into(),
        width,
        height,
        channels,
        bits,
        float: true,
        data,
    })
}
