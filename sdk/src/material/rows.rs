//! One map file read a band of rows at a time: non-interlaced PNG is
//! decoded from disk as the rows are asked for, in bounded memory; every
//! other file (JPEG, EXR, interlaced PNG) is decoded whole
//! ([`super::raster`]) and its rows are served from memory.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use super::raster::{self, Raster};
use crate::error::{Error, Result};

/// What a map file's header says.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MapHeader {
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    /// Interleaved samples per texel.
    pub channels: usize,
    /// Bits per sample in the file: 8, 16 (integer), 16 (half) or 32 (float).
    pub bits: u8,
    /// True for EXR (linear floating point), false for integer formats.
    pub float: bool,
}

/// Consecutive rows of one map: `channels` interleaved samples per texel,
/// integer formats normalised to [0, 1], EXR as stored.
#[derive(Clone, Copy)]
pub(crate) struct Samples<'a> {
    pub data: &'a [f32],
    pub channels: usize,
}

impl Samples<'_> {
    /// Sample `channel` of texel `i`; channels past the last repeat the last
    /// color channel (grey maps read the same in R, G and B).
    pub fn sample(&self, i: usize, channel: usize) -> f32 {
        let color = if self.channels == 2 || self.channels == 4 {
            self.channels - 1
        } else {
            self.channels
        };
        self.data[i * self.channels + channel.min(color - 1)]
    }

    /// Texels held.
    pub fn texels(&self) -> usize {
        self.data.len() / self.channels
    }
}

/// A map file read band by band, top row first ([`MapRows::rewind`] starts
/// over).
pub(crate) struct MapRows {
    pub header: MapHeader,
    source: Source,
    /// The next row to read.
    row: u32,
}

enum Source {
    /// Decoded whole.
    Memory(Raster),
    /// A PNG decoded as it is read, and the current band's samples.
    Png {
        reader: Box<png::Reader<BufReader<File>>>,
        band: Vec<f32>,
    },
}

impl MapRows {
    /// Opens `path`, whose header [`raster::dimensions`] has checked.
    /// `stream`: PNGs that allow it are decoded as their rows are read,
    /// instead of whole now.
    pub fn open(path: &Path, stream: bool) -> Result<MapRows> {
        if stream {
            if let Some(reader) = png_rows(path)? {
                let header = png_header(path, &reader)?;
                return Ok(MapRows {
                    header,
                    source: Source::Png {
                        reader: Box::new(reader),
                        band: vec![],
                    },
                    row: 0,
                });
            }
        }
        let r = raster::decode(path)?;
        Ok(MapRows {
            header: r.header.clone(),
            source: Source::Memory(r),
            row: 0,
        })
    }

    /// Goes back to the first row (a streamed PNG is opened again).
    pub fn rewind(&mut self) -> Result<()> {
        if let Source::Png { reader, .. } = &mut self.source {
            let again = png_rows(&self.header.path)?
                .ok_or_else(|| Error::decode(&self.header.path, "the file changed while read"))?;
            **reader = again;
        }
        self.row = 0;
        Ok(())
    }

    /// The next `rows` rows (fewer at the bottom of the map).
    pub fn next(&mut self, rows: u32) -> Result<Samples<'_>> {
        let rows = rows.min(self.header.height - self.row);
        let width = self.header.width as usize * self.header.channels;
        let first = self.row as usize * width;
        self.row += rows;
        let channels = self.header.channels;
        let data = match &mut self.source {
            Source::Memory(r) => &r.data[first..first + rows as usize * width],
            Source::Png { reader, band } => {
                band.clear();
                let path = &self.header.path;
                let depth = reader.output_color_type().1;
                for _ in 0..rows {
                    let row = reader
                        .next_row()
                        .map_err(|e| Error::decode(path, e))?
                        .ok_or_else(|| Error::decode(path, "the file ends before its last row"))?;
                    unorm(row.data(), depth, band);
                }
                if band.len() != rows as usize * width {
                    return Err(Error::decode(
                        path,
                        "a row is not as long as the header says",
                    ));
                }
                band.as_slice()
            }
        };
        Ok(Samples { data, channels })
    }
}

/// A reader of `path`'s rows if it is a non-interlaced PNG, with the
/// expansions the whole-file decoder applies (palettes and low bit depths
/// to 8 bits, transparency to alpha).
fn png_rows(path: &Path) -> Result<Option<png::Reader<BufReader<File>>>> {
    let file = File::open(path).map_err(|e| Error::decode(path, e))?;
    let mut decoder = png::Decoder::new(BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND);
    let Ok(reader) = decoder.read_info() else {
        // Not a PNG (or a broken one): the whole-file decoder says why.
        return Ok(None);
    };
    Ok((!reader.info().interlaced).then_some(reader))
}

fn png_header(path: &Path, reader: &png::Reader<BufReader<File>>) -> Result<MapHeader> {
    let (color, depth) = reader.output_color_type();
    let bits = match depth {
        png::BitDepth::Eight => 8,
        png::BitDepth::Sixteen => 16,
        other => {
            return Err(Error::decode(
                path,
                format!("unsupported bit depth {other:?}"),
            ))
        }
    };
    let info = reader.info();
    Ok(MapHeader {
        path: path.into(),
        width: info.width,
        height: info.height,
        channels: color.samples(),
        bits,
        float: false,
    })
}

/// Appends the samples of one decoded PNG row, normalised as the
/// whole-file decoder normalises them.
fn unorm(row: &[u8], depth: png::BitDepth, out: &mut Vec<f32>) {
    if depth == png::BitDepth::Sixteen {
        out.extend(
            row.chunks_exact(2)
                .map(|b| raster::unorm(u16::from_be_bytes([b[0], b[1]]) as f32, 16)),
        );
    } else {
        out.extend(row.iter().map(|&v| raster::unorm(v as f32, 8)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writes a `w x h` PNG of `color`/`depth` whose bytes are `data`.
    fn png_file(
        path: &Path,
        (w, h): (u32, u32),
        color: png::ColorType,
        depth: png::BitDepth,
        palette: bool,
        data: &[u8],
    ) {
        let mut encoder = png::Encoder::new(File::create(path).unwrap(), w, h);
        encoder.set_color(color);
        encoder.set_depth(depth);
        if palette {
            encoder.set_palette(
                (0..16u8)
                    .flat_map(|i| [i * 16, 255 - i * 16, i])
                    .collect::<Vec<_>>(),
            );
            encoder.set_trns(vec![255u8, 128, 0]);
        }
        encoder
            .write_header()
            .unwrap()
            .write_image_data(data)
            .unwrap();
    }

    #[test]
    fn streamed_png_rows_are_the_whole_decode() {
        let dir = tempfile::tempdir().unwrap();
        let (w, h) = (13u32, 7u32);
        let bytes = |per_row: usize| -> Vec<u8> {
            (0..per_row * h as usize)
                .map(|i| (i * 37 % 251) as u8)
                .collect()
        };
        let cases = [
            (
                png::ColorType::Rgb,
                png::BitDepth::Eight,
                false,
                3 * w as usize,
            ),
            (
                png::ColorType::GrayscaleAlpha,
                png::BitDepth::Sixteen,
                false,
                4 * w as usize,
            ),
            (
                png::ColorType::Indexed,
                png::BitDepth::Four,
                true,
                (w as usize).div_ceil(2),
            ),
            (
                png::ColorType::Grayscale,
                png::BitDepth::Two,
                false,
                (w as usize).div_ceil(4),
            ),
        ];
        for (i, (color, depth, palette, per_row)) in cases.into_iter().enumerate() {
            let path = dir.path().join(format!("case{i}.png"));
            png_file(&path, (w, h), color, depth, palette, &bytes(per_row));
            let whole = raster::decode(&path).unwrap();
            let mut rows = MapRows::open(&path, true).unwrap();
            assert!(matches!(rows.source, Source::Png { .. }), "case {i}");
            assert_eq!(rows.header, whole.header, "case {i}");
            for pass in 0..2 {
                let mut streamed = vec![];
                for _ in 0..h.div_ceil(3) {
                    streamed.extend_from_slice(rows.next(3).unwrap().data);
                }
                assert_eq!(streamed, whole.data, "case {i}, pass {pass}");
                rows.rewind().unwrap();
            }
        }
    }
}
