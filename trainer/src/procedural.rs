//! The procedural materials of training (seeds 1..=N of every pattern) and
//! of the two procedural validation groups (seeds from 1001 on).

use matmip::material::procedural::{generate, Pattern};
use matmip::Material;

/// Seeds of the classic patterns' validation materials.
const CLASSIC_VALIDATION_SEEDS: std::ops::RangeInclusive<u32> = 1001..=1001;
/// Seeds of the scan-like validation materials (four of each pattern).
const SCAN_LIKE_VALIDATION_SEEDS: std::ops::RangeInclusive<u32> = 1001..=1004;

fn generated(
    patterns: &[Pattern],
    size: u32,
    seeds: std::ops::RangeInclusive<u32>,
) -> Vec<Material> {
    patterns
        .iter()
        .flat_map(|&p| seeds.clone().map(move |s| generate(p, size, size, s)))
        .collect()
}

/// `per_pattern` materials of every pattern, `size` texels square.
pub fn training_materials(size: u32, per_pattern: u32) -> Vec<Material> {
    generated(&Pattern::ALL, size, 1..=per_pattern)
}

/// The validation groups by name: "procedural" (the classic patterns) and
/// "scan-like procedural".
pub fn validation_groups(size: u32) -> Vec<(String, Vec<Material>)> {
    vec![
        (
            "procedural".to_string(),
            generated(&family(false), size, CLASSIC_VALIDATION_SEEDS),
        ),
        (
            "scan-like procedural".to_string(),
            scan_like_validation(size),
        ),
    ]
}

/// The scan-like validation materials at `size` texels square (the
/// generator samples the same surface at any side, so a larger side has
/// less normal variation within each texel).
pub fn scan_like_validation(size: u32) -> Vec<Material> {
    generated(&family(true), size, SCAN_LIKE_VALIDATION_SEEDS)
}

/// The scan-like patterns, or the classic ones, in [`Pattern::ALL`]'s order.
fn family(scan_like: bool) -> Vec<Pattern> {
    Pattern::ALL
        .into_iter()
        .filter(|p| Pattern::SCAN_LIKE.contains(p) == scan_like)
        .collect()
}
