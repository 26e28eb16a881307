//! Ambient occlusion beside a chain: a scalar map no filter reads, box
//! filtered level by level over the footprints every chain uses.

use rayon::prelude::*;

use super::footprint;
use crate::material::{next_level_size, Material};

/// The footprint means of `values` (`width x height`): the next level.
pub fn box_next(values: &[f32], width: u32, height: u32) -> Vec<f32> {
    let (w, h) = next_level_size(width, height);
    let mut out = vec![0.0f32; w as usize * h as usize];
    out.par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(y, row)| {
            let (y0, y1) = footprint(y as u32, height, h);
            for (x, o) in row.iter_mut().enumerate() {
                let (x0, x1) = footprint(x as u32, width, w);
                let sum: f32 = (y0..y1)
                    .flat_map(|sy| (x0..x1).map(move |sx| (sy * width + sx) as usize))
                    .map(|i| values[i])
                    .sum();
                *o = sum / ((x1 - x0) * (y1 - y0)) as f32;
            }
        });
    out
}

/// Gives every coarser level of `levels` the box filtered occlusion of the
/// level above it, when the finest level has an occlusion map.
pub fn box_occlusion(levels: &mut [Material]) {
    for k in 1..levels.len() {
        let above = &levels[k - 1];
        if above.occlusion.is_empty() {
            return;
        }
        let next = box_next(&above.occlusion, above.width, above.height);
        levels[k].occlusion = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::level_sizes;

    #[test]
    fn occlusion_keeps_its_mean_through_odd_sizes() {
        let (w, h) = (13u32, 6u32);
        let mut m = Material::flat(w, h);
        m.occlusion = (0..w * h).map(|i| (i % 7) as f32 / 6.0).collect();
        let mean = m.occlusion.iter().sum::<f32>() / m.occlusion.len() as f32;
        let mut levels: Vec<Material> = level_sizes(w, h)
            .into_iter()
            .map(|(w, h)| Material::flat(w, h))
            .collect();
        levels[0] = m;
        box_occlusion(&mut levels);
        let last = levels
            .last()
            .map(|l| l.occlusion.clone())
            .unwrap_or_default();
        assert_eq!(last.len(), 1);
        assert!((last[0] - mean).abs() < 1e-6, "{} against {mean}", last[0]);
        // Level 1 texel (0, 0) is the mean of the 2x2 block at the origin.
        let o = &levels[0].occlusion;
        let block = (o[0] + o[1] + o[13] + o[14]) / 4.0;
        assert!((levels[1].occlusion[0] - block).abs() < 1e-6);
    }

    #[test]
    fn no_occlusion_map_gives_none_at_any_level() {
        let mut levels = vec![Material::flat(4, 4), Material::flat(2, 2)];
        box_occlusion(&mut levels);
        assert!(levels[1].occlusion.is_empty());
    }
}
