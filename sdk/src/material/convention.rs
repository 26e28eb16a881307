//! Normal-map conventions and their detection from a height map.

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
    let (w, h) = (width as usize, height as usize);
    let n = w * h;
    let stride = n.div_ceil(MAX_SAMPLES).max(1);
    let mut xs = Vec::with_capacity(n / stride + 1);
    let mut ys = Vec::with_capacity(n / stride + 1);
    if w >= 3 && h >= 3 {
        for i in (0..n).step_by(stride) {
            let (x, y) = (i % w, i / w);
            let hx = height_map[y * w + edge.neighbour(x, 1, w)]
                - height_map[y * w + edge.neighbour(x, -1, w)];
            let hy = height_map[edge.neighbour(y, 1, h) * w + x]
                - height_map[edge.neighbour(y, -1, h) * w + x];
            xs.push((normal_xy[i][0], hx));
            ys.push((normal_xy[i][1], hy));
        }
    }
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
