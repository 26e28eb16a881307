//! The transport grid f: an N x N grid of nodes over [0, 1]^2 (node (k, l)
//! starts at (k / (N - 1), l / (N - 1)), stored at index k + l N), evaluated
//! by bilinear interpolation, with its file formats.
//!
//! matmip's format: the 8 bytes `MMGRID01`, N as a little-endian u32, the
//! direction as a u32 (0: the first material onto the second, 1: the second
//! onto the first), then N^2 (x, y) pairs as little-endian f32 in node order.
//! The reference viewer's text format (first line N^2, then N^2 lines "x y"
//! in the same order, first onto second) is read too.

use std::path::Path;

use glam::Vec2;

use crate::error::{Error, Result};

const MAGIC: &[u8; 8] = b"MMGRID01";

/// Largest grid side accepted from a file.
pub const MAX_N: usize = 4096;

/// Where node `i` of an `n x n` grid sits under the identity map.
fn identity_node(n: usize, i: usize) -> Vec2 {
    Vec2::new((i % n) as f32, (i / n) as f32) / (n - 1) as f32
}

/// The transport grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    pub n: usize,
    /// Node positions in the target's [0, 1]^2, index k + l n.
    pub nodes: Vec<Vec2>,
    /// The grid maps the second material of a pair onto the first (that
    /// direction was the less distorted one).
    pub reversed: bool,
}

impl Grid {
    /// The identity map on an `n x n` grid (n >= 2).
    pub fn identity(n: usize) -> Grid {
        let n = n.max(2);
        Grid {
            n,
            nodes: (0..n * n).map(|i| identity_node(n, i)).collect(),
            reversed: false,
        }
    }

    /// The cell of `p` and the position inside it.
    fn cell(&self, p: Vec2) -> (usize, usize, Vec2) {
        let u = p.clamp(Vec2::ZERO, Vec2::ONE) * (self.n - 1) as f32;
        let (k, l) = (
            (u.x as usize).min(self.n - 2),
            (u.y as usize).min(self.n - 2),
        );
        (k, l, u - Vec2::new(k as f32, l as f32))
    }

    /// f(p), bilinear in the cell of p (p clamped to [0, 1]^2).
    pub fn eval(&self, p: Vec2) -> Vec2 {
        let (k, l, t) = self.cell(p);
        let at = |dk: usize, dl: usize| self.nodes[k + dk + (l + dl) * self.n];
        let top = at(0, 0).lerp(at(1, 0), t.x);
        let bottom = at(0, 1).lerp(at(1, 1), t.x);
        top.lerp(bottom, t.y)
    }

    /// f(p) and its Jacobian columns (df/dx, df/dy) in p's cell (zero
    /// outside [0, 1]^2, where f is clamped).
    pub fn eval_with_jacobian(&self, p: Vec2) -> (Vec2, Vec2, Vec2) {
        let (k, l, t) = self.cell(p);
        let at = |dk: usize, dl: usize| self.nodes[k + dk + (l + dl) * self.n];
        let (n00, n10, n01, n11) = (at(0, 0), at(1, 0), at(0, 1), at(1, 1));
        let top = n00.lerp(n10, t.x);
        let bottom = n01.lerp(n11, t.x);
        let scale = (self.n - 1) as f32;
        let inside = |v: f32| if (0.0..=1.0).contains(&v) { scale } else { 0.0 };
        let dx = ((n10 - n00) * (1.0 - t.y) + (n11 - n01) * t.y) * inside(p.x);
        let dy = ((n01 - n00) * (1.0 - t.x) + (n11 - n10) * t.x) * inside(p.y);
        (top.lerp(bottom, t.y), dx, dy)
    }

    /// Each node's distance from its identity position.
    fn displacements(&self) -> impl Iterator<Item = f32> + '_ {
        self.nodes
            .iter()
            .enumerate()
            .map(|(i, p)| p.distance(identity_node(self.n, i)))
    }

    /// The largest distance of a node from its identity position.
    pub fn max_displacement(&self) -> f32 {
        self.displacements().fold(0.0, f32::max)
    }

    /// Mean distance of the nodes from their identity positions.
    pub fn distortion(&self) -> f32 {
        self.displacements().sum::<f32>() / self.nodes.len() as f32
    }

    /// The grid in matmip's binary format.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend((self.n as u32).to_le_bytes());
        out.extend((self.reversed as u32).to_le_bytes());
        for p in &self.nodes {
            out.extend(p.x.to_le_bytes());
            out.extend(p.y.to_le_bytes());
        }
        out
    }

    /// Parses matmip's format or the reference viewer's text format.
    pub fn from_bytes(bytes: &[u8]) -> std::result::Result<Grid, String> {
        let grid = if bytes.starts_with(MAGIC) {
            Self::parse_binary(&bytes[8..])?
        } else {
            Self::parse_text(bytes)?
        };
        if grid.nodes.iter().any(|p| !p.is_finite()) {
            return Err("a node is NaN or infinite".into());
        }
        Ok(grid)
    }

    fn parse_binary(body: &[u8]) -> std::result::Result<Grid, String> {
        let word = |i: usize| {
            body.get(4 * i..4 * i + 4)
                .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .ok_or("truncated header")
        };
        let (n, direction) = (word(0)? as usize, word(1)?);
        if !(2..=MAX_N).contains(&n) {
            return Err(format!("grid side {n} outside 2..={MAX_N}"));
        }
        if direction > 1 {
            return Err(format!("direction {direction} is neither 0 nor 1"));
        }
        let data = &body[8..];
        if data.len() != n * n * 8 {
            return Err(format!(
                "{} bytes of nodes, expected {} for a {n}x{n} grid",
                data.len(),
                n * n * 8
            ));
        }
        let f = |i: usize| f32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
        Ok(Grid {
            n,
            nodes: (0..n * n)
                .map(|j| Vec2::new(f(8 * j), f(8 * j + 4)))
                .collect(),
            reversed: direction == 1,
        })
    }

    fn parse_text(bytes: &[u8]) -> std::result::Result<Grid, String> {
        let text = std::str::from_utf8(bytes).map_err(|_| "neither a matmip grid nor text")?;
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let count: usize = lines
            .next()
            .ok_or("empty file")?
            .trim()
            .parse()
            .map_err(|_| "first line is not the node count N^2")?;
        let n = (count as f64).sqrt().round() as usize;
        if n * n != count || !(2..=MAX_N).contains(&n) {
            return Err(format!(
                "node count {count} is not N^2 with N in 2..={MAX_N}"
            ));
        }
        let nodes = lines
            .take(count)
            .enumerate()
            .map(|(i, line)| {
                let v: Vec<f32> = line
                    .split_whitespace()
                    .map(str::parse)
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|_| format!("line {}: not two numbers", i + 2))?;
                match v[..] {
                    [x, y] => Ok(Vec2::new(x, y)),
                    _ => Err(format!("line {}: expected \"x y\"", i + 2)),
                }
            })
            .collect::<std::result::Result<Vec<_>, String>>()?;
        if nodes.len() != count {
            return Err(format!(
                "{} nodes, the first line says {count}",
                nodes.len()
            ));
        }
        Ok(Grid {
            n,
            nodes,
            reversed: false,
        })
    }

    /// Reads a grid file (either format).
    pub fn load(path: &Path) -> Result<Grid> {
        let bytes = crate::material::read_input(path)?;
        Self::from_bytes(&bytes).map_err(|reason| Error::Grid {
            path: path.to_path_buf(),
            reason,
        })
    }

    /// Writes the grid in matmip's format (atomically).
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::material::write_atomically(path, &self.to_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wavy(n: usize) -> Grid {
        let mut g = Grid::identity(n);
        g.nodes
            .iter_mut()
            .for_each(|p| *p += 0.01 * Vec2::new((6.0 * p.y).sin(), (5.0 * p.x).cos()));
        g
    }

    #[test]
    fn identity_evaluates_to_the_point() {
        let g = Grid::identity(17);
        for p in [
            Vec2::ZERO,
            Vec2::ONE,
            Vec2::new(0.3, 0.71),
            Vec2::new(0.999, 0.02),
        ] {
            assert!(g.eval(p).distance(p) < 1e-6);
        }
        assert_eq!(g.distortion(), 0.0);
    }

    #[test]
    fn both_file_formats_round_trip() {
        let g = Grid {
            reversed: true,
            ..wavy(9)
        };
        assert_eq!(Grid::from_bytes(&g.to_bytes()).expect("binary"), g);
        let text = format!(
            "{}\n{}",
            81,
            g.nodes
                .iter()
                .map(|p| format!("{} {}\n", p.x, p.y))
                .collect::<String>()
        );
        let t = Grid::from_bytes(text.as_bytes()).expect("text");
        assert!(t
            .nodes
            .iter()
            .zip(&g.nodes)
            .all(|(a, b)| a.distance(*b) < 1e-6));
    }

    #[test]
    fn corrupt_grids_are_rejected_with_a_reason() {
        let mut bytes = wavy(5).to_bytes();
        bytes.pop();
        assert!(Grid::from_bytes(&bytes)
            .unwrap_err()
            .contains("bytes of nodes"));
        assert!(Grid::from_bytes(b"10\n0 0\n").unwrap_err().contains("N^2"));
        assert!(Grid::from_bytes(b"4\n0 0\n1 0\n0 x\n1 1\n")
            .unwrap_err()
            .contains("line 4"));
        assert!(Grid::from_bytes(b"4\n0 0\n1 0\n")
            .unwrap_err()
            .contains("2 nodes"));
    }
}
