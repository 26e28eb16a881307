//! Normal-map conventions and their detection from a height map.

use std::collections::BTreeMap;

use super::EdgeMode;

/// Which way the green channel of a normal map points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum NormalConvention {
    /// OpenGL (glTF, Blender, Unity): +Y towards the top of the image.
    Gl,
    /// DirectX (Unreal, Substance default): +Y towards the bottom.
    Dx,
}

impl NormalConvention {
    /// "gl" or "dx".
    pub fn name(self) -> &'static str {
        match self {
            NormalConvention::Gl => "gl",
            NormalConvention::Dx => "dx",
        }
    }
}

/// The evidence a height map gives about a normal map's convention.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ConventionEvidence {
    /// Correlation of n.x with the height's x slope (negative when consistent).
    pub corr_x: f32,
    /// Correlation of n.y (as stored) with the height's slope down the rows.
    pub corr_y: f32,
    /// The convention the signs imply, if both correlations are strong enough.
    pub convention: Option<NormalConvention>,
    /// True when the height map looks inverted (dark = high).
    pub height_inverted: bool,
}

/// Correlations below this are too weak to decide.
const MIN_CORRELATION: f32 = 0.1;
/// At most this many texels are sampled.
const MAX_SAMPLES: usize = 1 << 20;

fn correlation(pairs: &[(f32, f32)]) -> f32 {
    let n = pairs.len() as f64;
    if n < 2.0 {
        return 0.0;
    }
    let (mut sa, mut sb) = (0.0f64, 0.0f64);
    for &(a, b) in pairs {
        sa += a as f64;
        sb += b as f64;
    }
    let (ma, mb) = (sa / n, sb / n);
    let (mut cab, mut caa, mut cbb) = (0.0f64, 0.0f64, 0.0f64);
    for &(a, b) in pairs {
        let (da, db) = (a as f64 - ma, b as f64 - mb);
        cab += da * db;
        caa += da * da;
        cbb += db * db;
    }
    if caa <= 0.0 || cbb <= 0.0 {
        return 0.0;
    }
    (cab / (caa * cbb).sqrt()) as f32
}

/// Compares a normal map (as stored, decoded to [-1, 1]) with the slopes of
/// its height map (central differences; `edge` says how the border is read).
///
/// A surface z = h(x, y) has normal (-dh/dx, -dh/dY, 1) with Y pointing up
/// the image. Rows grow downwards, so in the GL convention n.y correlates
/// positively with dh/drow and in DX negatively, while n.x always correlates
/// negatively with dh/dx. If n.x correlates positively instead, the height
/// map is inverted, and the y test flips with it: the convention is GL when
/// the two correlations have opposite signs, DX when they share one.
pub fn detect_convention(
    width: u32,
    height: u32,
    normal_xy: &[[f32; 2]],
    height_map: &[f32],
    edge: EdgeMode,
) -> ConventionEvidence {
    let mut sampler = SlopeSampler::new(width, height, edge);
    let w = width as usize;
    for (normals, heights) in normal_xy.chunks(w).zip(height_map.chunks(w)) {
        let xy: Vec<f32> = normals.iter().flatten().copied().collect();
        sampler.push_row(&xy, 2, heights);
    }
    sampler.evidence(|v| v)
}

/// [`detect_convention`] fed one row at a time, so that a map need not be
/// held whole: it keeps the few rows the central differences read and the
/// samples (at most [`MAX_SAMPLES`], the same texels whatever the band size).
pub(crate) struct SlopeSampler {
    width: usize,
    height: usize,
    stride: usize,
    edge: EdgeMode,
    /// Per sample: the stored (x, y) as given, and the x and row slopes.
    samples: Vec<Option<[f32; 4]>>,
    /// Rows received so far, and the height and (x, y) rows still needed.
    rows: usize,
    heights: BTreeMap<usize, Vec<f32>>,
    normals: BTreeMap<usize, Vec<[f32; 2]>>,
}

impl SlopeSampler {
    pub fn new(width: u32, height: u32, edge: EdgeMode) -> Self {
        let (width, height) = (width as usize, height as usize);
        let n = width * height;
        let stride = n.div_ceil(MAX_SAMPLES).max(1);
        let count = if width >= 3 && height >= 3 {
            n.div_ceil(stride)
        } else {
            0
        };
        SlopeSampler {
            width,
            height,
            stride,
            edge,
            samples: vec![None; count],
            rows: 0,
            heights: BTreeMap::new(),
            normals: BTreeMap::new(),
        }
    }

    /// The next row: its normal map samples (`channels` per texel, x and y
    /// first, as stored) and its heights.
    pub fn push_row(&mut self, normal: &[f32], channels: usize, heights: &[f32]) {
        if self.samples.is_empty() {
            return;
        }
        let y = self.rows;
        self.rows += 1;
        self.heights.insert(y, heights.to_vec());
        let xy = normal
            .chunks_exact(channels)
            .map(|v| [v[0], v[1]])
            .collect();
        self.normals.insert(y, xy);
        if y >= 1 {
            self.sample_row(y - 1);
        }
        if self.rows == self.height {
            self.sample_row(y);
            // Rows whose neighbours wrapped round to rows not yet read.
            for r in self.normals.keys().copied().collect::<Vec<_>>() {
                self.sample_row(r);
            }
        }
        // Keep row 0 (the last row's neighbour under Repeat), the last two
        // rows, and the rows that rows not yet sampled read.
        let (h, edge) = (self.height, self.edge);
        let pending: Vec<usize> = self
            .normals
            .keys()
            .flat_map(|&r| [edge.neighbour(r, -1, h), r, edge.neighbour(r, 1, h)])
            .collect();
        self.heights
            .retain(|&r, _| r == 0 || r + 2 >= y || pending.contains(&r));
    }

    /// Takes the samples of row `y` if the rows above and below it are in.
    fn sample_row(&mut self, y: usize) {
        let (w, h, edge) = (self.width, self.height, self.edge);
        let (up, down) = (edge.neighbour(y, -1, h), edge.neighbour(y, 1, h));
        let (Some(above), Some(below), Some(row)) = (
            self.heights.get(&up),
            self.heights.get(&down),
            self.heights.get(&y),
        ) else {
            return;
        };
        let Some(xy) = self.normals.remove(&y) else {
            return;
        };
        let first = (y * w).div_ceil(self.stride) * self.stride;
        for i in (first..(y + 1) * w).step_by(self.stride) {
            let x = i - y * w;
            let hx = row[edge.neighbour(x, 1, w)] - row[edge.neighbour(x, -1, w)];
            let hy = below[x] - above[x];
            self.samples[i / self.stride] = Some([xy[x][0], xy[x][1], hx, hy]);
        }
    }

    /// The evidence, once every row is in; `stored` maps the (x, y) samples
    /// as given to the stored normal's (x, y).
    pub fn evidence(&self, stored: impl Fn(f32) -> f32) -> ConventionEvidence {
        let taken = || self.samples.iter().flatten();
        let xs: Vec<(f32, f32)> = taken().map(|s| (stored(s[0]), s[2])).collect();
        let ys: Vec<(f32, f32)> = taken().map(|s| (stored(s[1]), s[3])).collect();
        let (corr_x, corr_y) = (correlation(&xs), correlation(&ys));
        let decided = corr_x.abs() >= MIN_CORRELATION && corr_y.abs() >= MIN_CORRELATION;
        let convention = decided.then_some(if (corr_x < 0.0) != (corr_y < 0.0) {
            NormalConvention::Gl
        } else {
            NormalConvention::Dx
        });
        ConventionEvidence {
            corr_x,
            corr_y,
            convention,
            height_inverted: decided && corr_x > 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tileable bumpy height field and its exact GL normals.
    fn bumps(w: usize, h: usize) -> (Vec<f32>, Vec<[f32; 2]>) {
        use std::f32::consts::TAU;
        let mut height = vec![0.0; w * h];
        let mut normal = vec![[0.0; 2]; w * h];
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
                height[y * w + x] = 0.5 + 0.2 * (TAU * 3.0 * u).sin() * (TAU * 2.0 * v).cos();
                let dhdx =
                    0.2 * TAU * 3.0 * (TAU * 3.0 * u).cos() * (TAU * 2.0 * v).cos() / w as f32;
                let dhdrow =
                    -0.2 * TAU * 2.0 * (TAU * 3.0 * u).sin() * (TAU * 2.0 * v).sin() / h as f32;
                // GL: Y up the image, so dh/dY = -dh/drow.
                let (nx, ny) = (-dhdx * 40.0, dhdrow * 40.0);
                let len = (nx * nx + ny * ny + 1.0).sqrt();
                normal[y * w + x] = [nx / len, ny / len];
            }
        }
        (height, normal)
    }

    #[test]
    fn tells_gl_from_dx_and_sees_inverted_height() {
        let (w, h) = (96, 64);
        let (height, gl) = bumps(w, h);
        let dx: Vec<[f32; 2]> = gl.iter().map(|n| [n[0], -n[1]]).collect();
        let inverted: Vec<f32> = height.iter().map(|v| 1.0 - v).collect();
        let e = detect_convention(w as u32, h as u32, &gl, &height, EdgeMode::Repeat);
        assert_eq!(e.convention, Some(NormalConvention::Gl), "{e:?}");
        assert!(e.corr_x < -0.9 && e.corr_y > 0.9, "{e:?}");
        assert_eq!(
            detect_convention(w as u32, h as u32, &dx, &height, EdgeMode::Clamp).convention,
            Some(NormalConvention::Dx)
        );
        let e = detect_convention(w as u32, h as u32, &dx, &inverted, EdgeMode::Repeat);
        assert_eq!(e.convention, Some(NormalConvention::Dx));
        assert!(e.height_inverted);
    }

    #[test]
    fn undecided_without_correlation() {
        let (w, h) = (32, 32);
        let flat = vec![[0.0f32; 2]; w * h];
        let (height, _) = bumps(w, h);
        assert_eq!(
            detect_convention(w as u32, h as u32, &flat, &height, EdgeMode::Repeat).convention,
            None
        );
    }
}
