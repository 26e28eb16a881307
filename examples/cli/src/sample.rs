//! `matmip sample`: writes the procedural sample material.

use std::path::PathBuf;

use clap::Args;
use matmip::material::{
    procedural, write_material, NormalConvention, OutputFormat, OutputSet, PngCompression,
    PngDepth, WriteOptions,
};
use matmip::{Error, Result};

#[derive(Args)]
pub struct SampleArgs {
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Size as WIDTHxHEIGHT or one number for a square.
    #[arg(long, default_value = "512")]
    size: String,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u32,
    /// Pattern: bricks, tiles, grooves, brushed-metal, scratched-metal, weave, cellular, noise,
    /// or the scan-like rock, gravel, pebbles.
    #[arg(long, default_value = "bricks", value_parser = parse_pattern)]
    pattern: procedural::Pattern,
}

fn parse_pattern(name: &str) -> std::result::Result<procedural::Pattern, String> {
    procedural::Pattern::from_name(name).ok_or_else(|| {
        format!(
            "unknown pattern {name:?}; patterns: {}",
            procedural::Pattern::ALL.map(|p| p.name()).join(", ")
        )
    })
}

pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| (1..=matmip::material::MAX_SIZE).contains(&n))
    };
    let (w, h) = match s.split_once(['x', 'X']) {
        Some((w, h)) => (parse(w), parse(h)),
        None => (parse(s), parse(s)),
    };
    w.zip(h).ok_or_else(|| {
        Error::InvalidArgument(format!(
            "--size {s}: expected WIDTHxHEIGHT, each 1..={}",
            matmip::material::MAX_SIZE
        ))
    })
}

pub fn run(args: &SampleArgs) -> Result<()> {
    let (w, h) = parse_size(&args.size)?;
    let material = procedural::generate(args.pattern, w, h, args.seed);
    let options = WriteOptions {
        format: OutputFormat::Png,
        png_depth: PngDepth::Auto,
        png_compression: PngCompression::Fast,
        normal_convention: NormalConvention::Gl,
        pack_orm: false,
    };
    let mut out = OutputSet::begin(&args.out)?;
    let files = write_material(&material, &mut out, args.pattern.name(), &options)?;
    out.commit()?;
    for f in files {
        println!("{}", f.path.display());
    }
    Ok(())
}
