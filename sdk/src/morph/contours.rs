//! Contour points of a material: sub-pixel Canny edges (Devernay 1995, in the
//! form of Grompone von Gioi & Randall's "A Sub-Pixel Edge Detector: an
//! Implementation of the Canny/Devernay Algorithm", IPOL 2017) of greyscale
//! sources taken from the material's maps.
//!
//! Detector: Gaussian smoothing (sigma 1 texel, wrapping), central-difference
//! gradients, non-maximum suppression along the dominant gradient axis with
//! Devernay's parabolic sub-pixel offset, and hysteresis with thresholds set
//! from the gradient maxima themselves (strong: the 75th percentile, weak:
//! half of it), above a floor below which a map counts as flat. Points are in
//! [0, 1]^2 with texel centre i at (i + 0.5) / size.

use glam::Vec2;

use crate::material::{luminance, Material};

/// Where contour points are taken from (docs/morph.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Channel {
    /// Luminance of the linear base color.
    Color,
    Height,
    Metallic,
    /// The normal's z component.
    Normal,
    /// Isotropic perceptual roughness.
    Roughness,
}

impl Channel {
    pub const ALL: [Channel; 5] = [
        Channel::Color,
        Channel::Height,
        Channel::Metallic,
        Channel::Normal,
        Channel::Roughness,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Channel::Color => "color",
            Channel::Height => "height",
            Channel::Metallic => "metallic",
            Channel::Normal => "normal",
            Channel::Roughness => "roughness",
        }
    }

    /// The channel called `name` ("colour" is accepted for color).
    pub fn from_name(name: &str) -> Option<Channel> {
        match name {
            "colour" => Some(Channel::Color),
            _ => Channel::ALL.into_iter().find(|c| c.name() == name),
        }
    }

    /// The greyscale source of this channel, one value per texel.
    pub fn greyscale(self, m: &Material) -> Vec<f32> {
        match self {
            Channel::Color => m.base_color.iter().map(|c| luminance(*c)).collect(),
            Channel::Height => m.height_map.clone(),
            Channel::Metallic => m.metallic.clone(),
            Channel::Normal => m.normal.iter().map(|n| n[2]).collect(),
            Channel::Roughness => m
                .roughness
                .iter()
                .map(|t| t.perceptual_isotropic())
                .collect(),
        }
    }
}

/// How contours are detected.
#[derive(Clone, Debug, PartialEq)]
pub struct ContourOptions {
    pub channels: Vec<Channel>,
    /// Detection runs on a copy box-resampled to at most this side.
    pub max_side: u32,
    /// At most this many points are kept (evenly thinned).
    pub cap: usize,
}

impl Default for ContourOptions {
    fn default() -> Self {
        ContourOptions {
            channels: vec![Channel::Height],
            max_side: 1024,
            cap: 20_000,
        }
    }
}

/// A greyscale image.
#[derive(Clone, Debug, PartialEq)]
pub struct Grey {
    pub width: usize,
    pub height: usize,
    pub values: Vec<f32>,
}

impl Grey {
    fn at(&self, x: isize, y: isize) -> f32 {
        let (w, h) = (self.width as isize, self.height as isize);
        self.values[(y.rem_euclid(h) * w + x.rem_euclid(w)) as usize]
    }

    /// Box-averages by the smallest integer factor that brings both sides to
    /// at most `max_side`.
    pub fn resampled(self, max_side: u32) -> Grey {
        let factor = self
            .width
            .max(self.height)
            .div_ceil(max_side.max(1) as usize)
            .max(1);
        if factor == 1 {
            return self;
        }
        let (w, h) = ((self.width / factor).max(1), (self.height / factor).max(1));
        let mut values = vec![0.0; w * h];
        for (i, v) in values.iter_mut().enumerate() {
            let (x0, y0) = ((i % w) * factor, (i / w) * factor);
            let (x1, y1) = (
                (x0 + factor).min(self.width),
                (y0 + factor).min(self.height),
            );
            let sum: f32 = (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .map(|(x, y)| self.values[y * self.width + x])
                .sum();
            *v = sum / ((x1 - x0) * (y1 - y0)) as f32;
        }
        Grey {
            width: w,
            height: h,
            values,
        }
    }

    /// Separable Gaussian blur with wrapping borders.
    fn blurred(&self, sigma: f32) -> Grey {
        let radius = (3.0 * sigma).ceil() as isize;
        let kernel: Vec<f32> = (-radius..=radius)
            .map(|d| (-(d * d) as f32 / (2.0 * sigma * sigma)).exp())
            .collect();
        let total: f32 = kernel.iter().sum();
        let kernel: Vec<f32> = kernel.iter().map(|k| k / total).collect();
        let pass = |src: &Grey, dx: isize, dy: isize| -> Grey {
            let values = (0..src.width * src.height)
                .map(|i| {
                    let (x, y) = ((i % src.width) as isize, (i / src.width) as isize);
                    kernel
                        .iter()
                        .enumerate()
                        .map(|(j, k)| {
                            k * src.at(
                                x + dx * (j as isize - radius),
                                y + dy * (j as isize - radius),
                            )
                        })
                        .sum()
                })
                .collect();
            Grey { values, ..*src }
        };
        pass(&pass(self, 1, 0), 0, 1)
    }
}

/// Gradient magnitude below which a map counts as flat (per texel, on
/// values in [0, 1]).
pub const FLAT_GRADIENT: f32 = 2e-3;

/// Sub-pixel edge points of `image` in [0, 1]^2.
pub fn edge_points(image: &Grey) -> Vec<Vec2> {
    let g = image.blurred(1.0);
    let (w, h) = (g.width, g.height);
    let gradient: Vec<(f32, f32)> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as isize, (i / w) as isize);
            (
                0.5 * (g.at(x + 1, y) - g.at(x - 1, y)),
                0.5 * (g.at(x, y + 1) - g.at(x, y - 1)),
            )
        })
        .collect();
    let modulus: Vec<f32> = gradient.iter().map(|(gx, gy)| gx.hypot(*gy)).collect();
    let m = |x: isize, y: isize| {
        modulus[(y.rem_euclid(h as isize) * w as isize + x.rem_euclid(w as isize)) as usize]
    };
    // Non-maximum suppression along the dominant axis, with the parabola's offset.
    let mut offset = vec![None::<Vec2>; w * h];
    for (i, o) in offset.iter_mut().enumerate() {
        let (x, y) = ((i % w) as isize, (i / w) as isize);
        let (gx, gy) = gradient[i];
        let (c, horizontal) = (modulus[i], gx.abs() >= gy.abs());
        let (a, b) = if horizontal {
            (m(x - 1, y), m(x + 1, y))
        } else {
            (m(x, y - 1), m(x, y + 1))
        };
        if c < FLAT_GRADIENT || !(a < c && c >= b) {
            continue;
        }
        let t = 0.5 * (a - b) / (a - 2.0 * c + b);
        *o = Some(if horizontal {
            Vec2::new(t, 0.0)
        } else {
            Vec2::new(0.0, t)
        });
    }
    let mut maxima: Vec<f32> = offset
        .iter()
        .zip(&modulus)
        .filter(|(o, _)| o.is_some())
        .map(|(_, &v)| v)
        .collect();
    if maxima.is_empty() {
        return vec![];
    }
    maxima.sort_by(f32::total_cmp);
    let strong = maxima[maxima.len() * 3 / 4];
    let weak = 0.5 * strong;
    // Hysteresis: grow from strong maxima through 8-connected weak ones.
    let mut kept = vec![false; w * h];
    let mut stack: Vec<usize> = (0..w * h)
        .filter(|&i| offset[i].is_some() && modulus[i] >= strong)
        .collect();
    stack.iter().for_each(|&i| kept[i] = true);
    while let Some(i) = stack.pop() {
        let (x, y) = ((i % w) as isize, (i / w) as isize);
        for (dx, dy) in [
            (-1, -1),
            (0, -1),
            (1, -1),
            (-1, 0),
            (1, 0),
            (-1, 1),
            (0, 1),
            (1, 1),
        ] {
            let j = ((y + dy).rem_euclid(h as isize) * w as isize + (x + dx).rem_euclid(w as isize))
                as usize;
            if !kept[j] && offset[j].is_some() && modulus[j] >= weak {
                kept[j] = true;
                stack.push(j);
            }
        }
    }
    (0..w * h)
        .filter(|&i| kept[i])
        .map(|i| {
            let o = offset[i].unwrap_or_default();
            let p = Vec2::new((i % w) as f32 + 0.5 + o.x, (i / w) as f32 + 0.5 + o.y);
            (p / Vec2::new(w as f32, h as f32)).rem_euclid(Vec2::ONE)
        })
        .collect()
}

/// Every `ceil(n / cap)`-th point, so at most `cap` remain.
pub fn thin(points: Vec<Vec2>, cap: usize) -> Vec<Vec2> {
    let step = points.len().div_ceil(cap.max(1)).max(1);
    points.into_iter().step_by(step).collect()
}

/// The contour points of `m` over `options.channels`, thinned to the cap.
pub fn contour_points(m: &Material, options: &ContourOptions) -> Vec<Vec2> {
    let all: Vec<Vec2> = options
        .channels
        .iter()
        .flat_map(|c| {
            let grey = Grey {
                width: m.width as usize,
                height: m.height as usize,
                values: c.greyscale(m),
            }
            .resampled(options.max_side);
            edge_points(&grey)
        })
        .collect();
    thin(all, options.cap)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(size: usize, centre: Vec2, radius: f32) -> Grey {
        let values = (0..size * size)
            .map(|i| {
                let p = Vec2::new((i % size) as f32 + 0.5, (i / size) as f32 + 0.5);
                // Anti-aliased disc: coverage by distance to the edge.
                (radius - p.distance(centre) + 0.5).clamp(0.0, 1.0)
            })
            .collect();
        Grey {
            width: size,
            height: size,
            values,
        }
    }

    #[test]
    fn points_of_a_disc_lie_on_its_circle_to_a_tenth_of_a_texel() {
        let (size, centre, radius) = (128, Vec2::new(61.3, 66.8), 30.0);
        let points = edge_points(&disc(size, centre, radius));
        assert!(points.len() > 150, "{} points", points.len());
        let errors: Vec<f32> = points
            .iter()
            .map(|p| ((*p * size as f32).distance(centre) - radius).abs())
            .collect();
        let mean = errors.iter().sum::<f32>() / errors.len() as f32;
        let worst = errors.iter().fold(0.0f32, |a, &b| a.max(b));
        assert!(
            mean < 0.1 && worst < 0.35,
            "mean {mean} worst {worst} texels"
        );
    }

    #[test]
    fn a_flat_map_has_no_contour() {
        let flat = Grey {
            width: 64,
            height: 64,
            values: vec![0.5; 64 * 64],
        };
        assert!(edge_points(&flat).is_empty());
        let gentle = Grey {
            width: 64,
            height: 64,
            values: (0..64 * 64).map(|i| 0.5 + 1e-4 * (i % 64) as f32).collect(),
        };
        assert!(edge_points(&gentle).is_empty());
    }

    #[test]
    fn resampling_and_thinning_respect_their_limits() {
        let big = Grey {
            width: 3000,
            height: 1000,
            values: vec![0.0; 3_000_000],
        };
        let small = big.resampled(1024);
        assert_eq!((small.width, small.height), (1000, 333));
        let pts: Vec<Vec2> = (0..10_001)
            .map(|i| Vec2::splat(i as f32 / 10_001.0))
            .collect();
        assert!(thin(pts, 3000).len() <= 3000);
    }
}
