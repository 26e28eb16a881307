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

    /// The chain of a `w x h` occlusion map whose texels differ.
    fn chain(w: u32, h: u32) -> Vec<Material> {
        let mut levels: Vec<Material> = level_sizes(w, h)
            .into_iter()
            .map(|(w, h)| Material::flat(w, h))
            .collect();
        levels[0].occlusion = (0..w * h).map(|i| (i % 7) as f32 / 6.0).collect();
        box_occlusion(&mut levels);
        levels
    }

    #[test]
    fn occlusion_levels_are_footprint_means() {
        // Equal footprints keep the mean down to 1x1.
        let levels = chain(16, 8);
        let o = &levels[0].occlusion;
        let mean = o.iter().sum::<f32>() / o.len() as f32;
        let last = &levels[levels.len() - 1].occlusion;
        assert_eq!(last.len(), 1);
        assert!((last[0] - mean).abs() < 1e-6, "{} against {mean}", last[0]);
        // An odd width: level 1's last column takes the last three columns.
        let levels = chain(13, 6);
        let o = &levels[0].occlusion;
        let at = |x: usize, y: usize| o[y * 13 + x];
        let block = (10..13).map(|x| at(x, 0) + at(x, 1)).sum::<f32>() / 6.0;
        assert!((levels[1].occlusion[5] - block).abs() < 1e-6);
        let first = (at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1)) / 4.0;
        assert!((levels[1].occlusion[0] - first).abs() < 1e-6);
    }

    #[test]
    fn no_occlusion_map_gives_none_at_any_level() {
        let mut levels = vec![Material::flat(4, 4), Material::flat(2, 2)];
        box_occlusion(&mut levels);
        assert!(levels[1].occlusion.is_empty());
    }
}
