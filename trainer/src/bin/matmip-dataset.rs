//! `matmip-dataset`: turns extracted cube2-data / redeclipse-data packages
//! into material folders and an index.json with the train/validation split
//! by pack (see `matmip_trainer::dataset`). `scripts/fetch-training-data`
//! downloads and extracts the packages and runs this.

use std::path::PathBuf;

use clap::Parser;
use matmip_trainer::dataset::{build, scan};

#[derive(Parser)]
#[command(
    name = "matmip-dataset",
    about = "Material folders and a split from Cube 2 / Red Eclipse texture packs"
)]
struct Args {
    /// Data roots of extracted packages (the folders the cfg paths start from),
    /// e.g. usr/share/games/redeclipse/data.
    #[arg(long, required = true)]
    root: Vec<PathBuf>,
    /// Output folder: one folder per texture set and index.json.
    #[arg(long)]
    out: PathBuf,
    /// Every N-th pack (by name) goes to validation.
    #[arg(long, default_value_t = 4)]
    validation_every: usize,
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    let mut sets = vec![];
    for root in &args.root {
        if !root.is_dir() {
            eprintln!("matmip-dataset: {}: not a folder", root.display());
            return std::process::ExitCode::from(3);
        }
        let found = scan(root);
        eprintln!(
            "{}: {} texture sets with normal maps",
            root.display(),
            found.len()
        );
        sets.extend(found);
    }
    match build(&sets, &args.out, args.validation_every) {
        Ok(index) => {
            let val = index
                .materials
                .iter()
                .filter(|m| m.split == "validation")
                .count();
            println!(
                "{} materials ({} train, {val} validation; validation packs {}) in {}",
                index.materials.len(),
                index.materials.len() - val,
                index.validation_packs.join(", "),
                args.out.display()
            );
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("matmip-dataset: {}: {e}", args.out.display());
            std::process::ExitCode::from(9)
        }
    }
}
