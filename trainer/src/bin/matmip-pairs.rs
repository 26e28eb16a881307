//! `matmip-pairs`: what training on a subset of the 32 x 32 light-view pairs
//! costs. For each pair count it times a training step (batch of 16 tiles,
//! forward and backward, preset fast) and measures how far the step's loss
//! estimate strays from the loss over 1024 pairs, with the shipped model on
//! procedural tiles (relative standard deviation over repeated draws).
//!
//! `cargo run --release -p matmip-trainer --bin matmip-pairs`

use std::time::Instant;

use matmip::brdf::BrdfModel;
use matmip::material::procedural::{generate, Pattern};
use matmip_trainer::data::{batch, draw, material_tiles, Rng, Scaling, Tile};
use matmip_trainer::loss::{mipnet_loss, Objective};
use matmip_trainer::model::MipNet;
use matmip_trainer::scalar;
use matmip_trainer::tiles::TILE;

fn main() {
    let device = matmip_trainer::cpu_device().autodiff();
    let pool: Vec<Tile> = Pattern::ALL
        .iter()
        .flat_map(|&p| material_tiles(&generate(p, 128, 128, 77), TILE))
        .collect();
    let mut rng = Rng(5);
    let tiles = draw(&pool, 16, Scaling::NONE, &mut rng);
    let model = BrdfModel::Ggx;
    let (net, shipped) = match MipNet::builtin(model, &device) {
        Ok(n) => n,
        Err(e) => {
            eprintln!("matmip-pairs: {e}");
            std::process::exit(13);
        }
    };
    let objective = Objective::of_model(model, &shipped.metadata);
    let loss_of = |pairs: usize, rng: &mut Rng| -> (f64, f64) {
        let t = Instant::now();
        let b = batch(model, &shipped.bases, &tiles, pairs, rng, &device);
        let loss = mipnet_loss(objective, &net, &b, pairs);
        let value = scalar(loss.clone()) as f64;
        let _ = loss.backward();
        (value, t.elapsed().as_secs_f64())
    };
    let reference = loss_of(1024, &mut rng).0;
    println!("light-view pairs per tile vs the loss over 1024 pairs ({reference:.5}), batch 16 tiles of 32x32, preset fast");
    println!(
        "{:>6} {:>12} {:>16} {:>14}",
        "pairs", "s / step", "loss rel. std", "mean rel. err"
    );
    for pairs in [4usize, 16, 64, 256, 1024] {
        let draws = if pairs >= 256 { 3 } else { 10 };
        let runs: Vec<(f64, f64)> = (0..draws).map(|_| loss_of(pairs, &mut rng)).collect();
        let mean = runs.iter().map(|r| r.0).sum::<f64>() / draws as f64;
        let std =
            (runs.iter().map(|r| (r.0 - mean).powi(2)).sum::<f64>() / (draws - 1) as f64).sqrt();
        let secs = runs.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
        println!(
            "{pairs:>6} {secs:>12.3} {:>15.1}% {:>13.1}%",
            100.0 * std / reference,
            100.0 * (mean / reference - 1.0)
        );
    }
}
