//! PNG encoding of one level's map, a band of rows at a time: how every
//! PNG level is written, whole or as a banded build produces its rows.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use super::level_map::LevelMap;
use super::raster::quantise;
use super::write::{PngDepth, WriteOptions};
use crate::error::{Error, Result};

/// Bytes of compressed data buffered before each write to the file.
const CHUNK_BYTES: usize = 1 << 20;

/// A PNG being written row by row to a file.
pub(crate) struct PngStream {
    path: PathBuf,
    /// Kept to flush the file to disk once the stream is finished.
    file: File,
    stream: png::StreamWriter<'static, File>,
    channels: usize,
    sixteen: bool,
}

impl PngStream {
    /// Creates `path` for a `width x height` image of `map` (`channels`
    /// values a texel), at the depth and compression of `options`.
    pub fn create(
        path: &Path,
        (width, height): (u32, u32),
        channels: usize,
        map: LevelMap,
        options: &WriteOptions,
    ) -> Result<PngStream> {
        let fail = |e: &dyn std::fmt::Display| Error::output(path, e.to_string());
        let file = File::create(path).map_err(|e| fail(&e))?;
        let sixteen = match options.png_depth {
            PngDepth::Sixteen => true,
            PngDepth::Eight => false,
            PngDepth::Auto => !map.eight_bits_suffice(),
        };
        let mut encoder = png::Encoder::new(file.try_clone().map_err(|e| fail(&e))?, width, height);
        encoder.set_color(if channels == 3 {
            png::ColorType::Rgb
        } else {
            png::ColorType::Grayscale
        });
        encoder.set_depth(if sixteen {
            png::BitDepth::Sixteen
        } else {
            png::BitDepth::Eight
        });
        encoder.set_compression(options.png_compression.encoder_setting());
        encoder.set_filter(png::Filter::Adaptive);
        let stream = encoder
            .write_header()
            .and_then(|w| w.into_stream_writer_with_size(CHUNK_BYTES))
            .map_err(|e| fail(&e))?;
        Ok(PngStream {
            path: path.into(),
            file,
            stream,
            channels,
            sixteen,
        })
    }

    /// Appends whole rows of `values` (`channels` a texel, in [0, 1]).
    pub fn write_rows(&mut self, values: &[f32]) -> Result<()> {
        debug_assert_eq!(values.len() % self.channels, 0);
        let bytes: Vec<u8> = if self.sixteen {
            values
                .iter()
                .flat_map(|&v| quantise(v, 16).to_be_bytes())
                .collect()
        } else {
            values.iter().map(|&v| quantise(v, 8) as u8).collect()
        };
        self.stream
            .write_all(&bytes)
            .map_err(|e| Error::output(&self.path, e))
    }

    /// Ends the image (an error if rows are missing) and flushes it to disk.
    pub fn finish(self) -> Result<()> {
        let path = self.path;
        self.stream
            .finish()
            .map_err(|e| Error::output(&path, e.to_string()))?;
        self.file.sync_all().map_err(|e| Error::output(&path, e))
    }
}
