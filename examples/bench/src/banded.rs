//! `matmip-bench banded`: peak memory and time of `matmip mips` on large
//! materials, whole and in bands. A 1K material folder (the scan-like
//! procedural rock, or `--tile DIR`) is tiled into a SIZE^2 folder of
//! PNGs, written row by row; each configuration runs the `matmip` binary
//! beside this one, which reports its own peak resident memory.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::Command;

use clap::Args;
use matmip::material::procedural::{generate, Pattern};
use matmip::material::{
    write_material, NormalConvention, OutputFormat, OutputSet, PngCompression, PngDepth,
    WriteOptions,
};

#[derive(Args)]
pub struct BandedArgs {
    /// Sides of the square materials.
    #[arg(long, value_delimiter = ',', default_value = "16384")]
    sizes: Vec<u32>,
    /// Filters (box, mipnet, ...).
    #[arg(long, value_delimiter = ',', default_value = "box,mipnet")]
    filters: Vec<String>,
    /// Backends (cpu, vulkan).
    #[arg(long, value_delimiter = ',', default_value = "cpu,vulkan")]
    backends: Vec<String>,
    /// Memory budgets passed to `matmip mips --memory-budget` (e.g. 4G; 1T builds whole).
    #[arg(long, value_delimiter = ',', default_value = "4G")]
    budgets: Vec<String>,
    /// A material folder to tile instead of the procedural rock (every map the same size).
    #[arg(long)]
    tile: Option<PathBuf>,
    /// Where the large folders and outputs go (several GB).
    #[arg(long, default_value = "target/bench-banded")]
    work: PathBuf,
}

type BoxError = Box<dyn std::error::Error>;

pub fn run(args: &BandedArgs) -> Result<(), BoxError> {
    let tile = match &args.tile {
        Some(dir) => dir.clone(),
        None => {
            let dir = args.work.join("rock-1k");
            let mut out = OutputSet::begin(&dir)?;
            let options = WriteOptions {
                format: OutputFormat::Png,
                png_depth: PngDepth::Auto,
                png_compression: PngCompression::Fast,
                normal_convention: NormalConvention::Gl,
                pack_orm: false,
            };
            write_material(
                &generate(Pattern::Rock, 1024, 1024, 1),
                &mut out,
                "rock",
                &options,
            )?;
            out.commit()?;
            dir
        }
    };
    let matmip = std::env::current_exe()?.with_file_name("matmip");
    println!(
        "| size | filter | backend | budget | bands x rows | total s | peak RSS GB |\n|---|---|---|---|---|---|---|"
    );
    for &size in &args.sizes {
        let input = args.work.join(format!("tiled-{size}"));
        tile_folder(&tile, &input, size)?;
        for backend in &args.backends {
            for filter in &args.filters {
                for budget in &args.budgets {
                    let out = args.work.join("out");
                    let output = Command::new(&matmip)
                        .args(["mips", "--json", "--filter", filter, "--backend", backend])
                        .args(["--memory-budget", budget, "--out"])
                        .arg(&out)
                        .arg(&input)
                        .output()?;
                    if !output.status.success() {
                        return Err(format!(
                            "matmip mips failed ({}): {}",
                            output.status,
                            String::from_utf8_lossy(&output.stderr)
                        )
                        .into());
                    }
                    let json: serde_json::Value = serde_json::from_slice(&output.stdout)?;
                    let bands = match &json["bands"] {
                        serde_json::Value::Null => "whole".to_string(),
                        b => format!("{} x {}", b["bands"], b["band_rows"]),
                    };
                    println!(
                        "| {size}^2 | {filter} | {backend} | {budget} | {bands} | {:.1} | {:.2} |",
                        json["seconds"]["total"].as_f64().unwrap_or(f64::NAN),
                        json["peak_memory_bytes"].as_f64().unwrap_or(f64::NAN) / 1e9,
                    );
                }
            }
        }
    }
    Ok(())
}

/// Writes every PNG of `tile` repeated to `size x size` into `out`, row by row.
fn tile_folder(tile: &Path, out: &Path, size: u32) -> Result<(), BoxError> {
    std::fs::create_dir_all(out)?;
    for entry in std::fs::read_dir(tile)? {
        let path = entry?.path();
        if path.extension().and_then(|e| e.to_str()) != Some("png") {
            continue;
        }
        let target = out.join(path.file_name().unwrap_or_default());
        if target.exists() {
            continue;
        }
        let mut decoder = png::Decoder::new(BufReader::new(File::open(&path)?));
        decoder.set_transformations(png::Transformations::EXPAND);
        let mut reader = decoder.read_info()?;
        let mut pixels = vec![0; reader.output_buffer_size().unwrap_or(0)];
        let frame = reader.next_frame(&mut pixels)?;
        let (w, h, line) = (frame.width, frame.height, frame.line_size);
        let mut encoder = png::Encoder::new(File::create(&target)?, size, size);
        encoder.set_color(frame.color_type);
        encoder.set_depth(frame.bit_depth);
        encoder.set_compression(png::Compression::Fast);
        let mut stream = encoder.write_header()?.into_stream_writer()?;
        let texel = line / w as usize;
        let mut row = Vec::with_capacity(size as usize * texel);
        for y in 0..size {
            let source = &pixels[(y % h) as usize * line..][..line];
            row.clear();
            while row.len() < size as usize * texel {
                let take = (size as usize * texel - row.len()).min(line);
                row.extend_from_slice(&source[..take]);
            }
            std::io::Write::write_all(&mut stream, &row)?;
        }
        stream.finish()?;
    }
    Ok(())
}
