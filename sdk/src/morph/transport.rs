//! The transport grid solve (paper eq. III.1-III.2): an elastic sparse ICP
//! that pulls the contour points of A onto those of B.
//!
//! Unknowns are the displacements d = f - identity of the grid nodes. The
//! grid is periodic: node N-1 of a row or column is node 0 (the paper's
//! periodic harmonicity, off-grid indices wrapping, with the left/right and
//! top/bottom edges coupled), so the unknowns live on an (N-1)^2 torus and the
//! four-point Laplacian wraps around. Border nodes stay on the border in
//! their normal coordinate (d_x = 0 on the left/right edge, d_y = 0 on the
//! top/bottom edge), which fixes the corners.
//!
//! Each of the T iterations matches every advected point to its k nearest
//! contour points of B (kd-tree, periodic), weights them with a Gaussian of
//! the distance (sigma 0.01) times the IRLS factor max(1e-3, r)^(s - 2),
//! solves the two sparse systems (x and y) with a sparse Cholesky (faer), and
//! advects the current grid by t / T toward the solution.

use std::collections::{BTreeMap, HashMap};
use std::num::NonZero;

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, SparseColMatRef, Triplet};
use faer::{Mat, Side};
use glam::Vec2;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

use super::grid::Grid;
use crate::error::{Error, Result};

/// Parameters of the solve (defaults from the paper).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TransportOptions {
    /// Grid side N.
    pub n: usize,
    /// Nearest neighbours per point.
    pub neighbours: usize,
    /// Standard deviation of the localisation kernel, in [0, 1] units.
    pub sigma: f64,
    /// Exponent s of the L^s norm, in (0, 2].
    pub sparsity: f64,
    /// Weight of the squared Laplacian against the (normalised) data term.
    pub lambda: f64,
    /// Iterations T (matching, solve, advection by t / T).
    pub iterations: usize,
}

impl Default for TransportOptions {
    fn default() -> Self {
        TransportOptions {
            n: 128,
            neighbours: 10,
            sigma: 0.01,
            sparsity: 1.0,
            lambda: 1e-3,
            iterations: 10,
        }
    }
}

impl TransportOptions {
    fn check(&self) -> Result<()> {
        let bad = |what: String| Err(Error::InvalidArgument(what));
        if !(3..=super::grid::MAX_N).contains(&self.n) {
            return bad(format!(
                "grid side {} outside 3..={}",
                self.n,
                super::grid::MAX_N
            ));
        }
        if self.neighbours == 0 || self.iterations == 0 {
            return bad("neighbours and iterations must be at least 1".into());
        }
        // Written so that NaN fails every test.
        let valid =
            self.sparsity > 0.0 && self.sparsity <= 2.0 && self.sigma > 0.0 && self.lambda > 0.0;
        if !valid {
            return bad(format!(
                "need 0 < s <= 2, sigma > 0, lambda > 0 (got s {}, sigma {}, lambda {})",
                self.sparsity, self.sigma, self.lambda
            ));
        }
        Ok(())
    }
}

/// The wrapped difference b - a on the unit torus.
fn wrapped(a: Vec2, b: Vec2) -> Vec2 {
    let d = b - a;
    d - d.round()
}

/// A point's four torus nodes and bilinear weights.
struct Stencil {
    nodes: [usize; 4],
    weights: [f64; 4],
}

impl Stencil {
    fn of(p: Vec2, n: usize) -> Stencil {
        let m = n - 1;
        let u = p.clamp(Vec2::ZERO, Vec2::ONE).as_dvec2() * m as f64;
        let (k, l) = ((u.x as usize).min(m - 1), (u.y as usize).min(m - 1));
        let (tx, ty) = (u.x - k as f64, u.y - l as f64);
        let node = |k: usize, l: usize| (k % m) + (l % m) * m;
        Stencil {
            nodes: [
                node(k, l),
                node(k + 1, l),
                node(k, l + 1),
                node(k + 1, l + 1),
            ],
            weights: [
                (1.0 - tx) * (1.0 - ty),
                tx * (1.0 - ty),
                (1.0 - tx) * ty,
                tx * ty,
            ],
        }
    }

    fn apply(&self, d: &[[f64; 2]]) -> Vec2 {
        let mut s = [0.0; 2];
        for (j, &w) in self.nodes.iter().zip(&self.weights) {
            s[0] += w * d[*j][0];
            s[1] += w * d[*j][1];
        }
        Vec2::new(s[0] as f32, s[1] as f32)
    }
}

/// lambda L^T L of the wrapping four-point Laplacian on the m x m torus, as
/// (row, column) -> value.
fn laplacian_squared(m: usize, lambda: f64) -> BTreeMap<(usize, usize), f64> {
    let mut out = BTreeMap::new();
    let node = |k: isize, l: isize| {
        (k.rem_euclid(m as isize) + l.rem_euclid(m as isize) * m as isize) as usize
    };
    for l in 0..m as isize {
        for k in 0..m as isize {
            // Row of L at node (k, l): -4 at the node, 1 at each neighbour.
            let row = [
                (node(k, l), -4.0),
                (node(k + 1, l), 1.0),
                (node(k - 1, l), 1.0),
                (node(k, l + 1), 1.0),
                (node(k, l - 1), 1.0),
            ];
            for &(i, a) in &row {
                for &(j, b) in &row {
                    *out.entry((i, j)).or_insert(0.0) += lambda * a * b;
                }
            }
        }
    }
    out
}

/// One coordinate's system with the fixed nodes removed: the pattern of
/// the regulariser (which holds every coupling a grid cell makes), its
/// values, and its symbolic Cholesky factorisation, built once; each
/// iteration adds the matching term's values and refactors numerically.
struct System {
    /// Torus node -> unknown index (None: fixed at 0).
    unknown: Vec<Option<usize>>,
    count: usize,
    matrix: SparseColMat<usize, f64>,
    /// (row, column) unknowns of the lower triangle -> index into the values.
    position: HashMap<(usize, usize), usize>,
    symbolic: SymbolicLlt<usize>,
}

impl System {
    /// Coordinate 0 (x) fixes the column k = 0, coordinate 1 (y) the row l = 0.
    fn new(m: usize, axis: usize, regular: &BTreeMap<(usize, usize), f64>) -> Result<System> {
        let mut count = 0;
        let unknown: Vec<Option<usize>> = (0..m * m)
            .map(|i| {
                let fixed = if axis == 0 { i % m == 0 } else { i / m == 0 };
                (!fixed).then(|| {
                    count += 1;
                    count - 1
                })
            })
            .collect();
        let mut entries: BTreeMap<(usize, usize), f64> = BTreeMap::new();
        for (&(i, j), &v) in regular {
            if let (Some(a), Some(b)) = (unknown[i], unknown[j]) {
                if a >= b {
                    *entries.entry((a, b)).or_insert(0.0) += v;
                }
            }
        }
        let triplets: Vec<Triplet<usize, usize, f64>> = entries
            .into_iter()
            .map(|((a, b), v)| Triplet::new(a, b, v))
            .collect();
        let failed = |e: String| Error::InvalidArgument(format!("transport system: {e}"));
        let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(count, count, &triplets)
            .map_err(|e| failed(format!("{e:?}")))?;
        let mut position = HashMap::with_capacity(triplets.len());
        let (col_ptr, row_idx) = (matrix.symbolic().col_ptr(), matrix.symbolic().row_idx());
        for col in 0..count {
            for (k, &row) in row_idx
                .iter()
                .enumerate()
                .take(col_ptr[col + 1])
                .skip(col_ptr[col])
            {
                position.insert((row, col), k);
            }
        }
        let symbolic = SymbolicLlt::try_new(matrix.symbolic(), Side::Lower)
            .map_err(|e| failed(format!("{e:?}")))?;
        Ok(System {
            unknown,
            count,
            matrix,
            position,
            symbolic,
        })
    }

    /// Solves (regulariser + `data`) d = `rhs`, `data` as (node, node, value).
    fn solve(&self, data: &[Entry], rhs: &[f64]) -> Result<Vec<f64>> {
        let mut values = self.matrix.val().to_vec();
        for &(i, j, v) in data {
            if let (Some(a), Some(b)) = (self.unknown[i], self.unknown[j]) {
                if a >= b {
                    let k = self.position.get(&(a, b)).ok_or_else(|| {
                        Error::InvalidArgument(
                            "transport system: a coupling outside the pattern".into(),
                        )
                    })?;
                    values[*k] += v;
                }
            }
        }
        let matrix = SparseColMatRef::new(self.matrix.symbolic(), &values);
        let llt = Llt::try_new_with_symbolic(self.symbolic.clone(), matrix, Side::Lower).map_err(
            |e| Error::InvalidArgument(format!("transport system is not positive definite: {e:?}")),
        )?;
        let mut b = Mat::<f64>::zeros(self.count, 1);
        for (i, u) in self.unknown.iter().enumerate() {
            if let Some(a) = u {
                b[(*a, 0)] = rhs[i];
            }
        }
        llt.solve_in_place(b.as_mut());
        Ok(self
            .unknown
            .iter()
            .map(|u| u.map_or(0.0, |a| b[(a, 0)]))
            .collect())
    }
}

/// What one solve reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TransportReport {
    /// Mean distance from each point of A to its nearest point of B, before
    /// and after the transport (periodic, [0, 1] units).
    pub matching_before: f32,
    pub matching_after: f32,
    /// Mean node displacement of the grid.
    pub distortion: f32,
}

/// Mean distance of `points` to their nearest point in `tree`.
fn mean_nearest(tree: &ImmutableKdTree<f64, 2>, points: impl Iterator<Item = Vec2>) -> f32 {
    let (mut sum, mut n) = (0.0, 0usize);
    for p in points {
        let q = tree
            .query(&[p.x as f64, p.y as f64])
            .periodic_boundary_condition(&[1.0, 1.0])
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        sum += q.distance.sqrt();
        n += 1;
    }
    (sum / n.max(1) as f64) as f32
}

/// A sparse matrix entry (row, column, value); repeated entries add up.
type Entry = (usize, usize, f64);

/// The matching step's search: the points of B near a moved point of A.
struct Matcher<'a> {
    tree: ImmutableKdTree<f64, 2>,
    to: &'a [Vec2],
    /// Neighbours weighed per point.
    k: NonZero<usize>,
    /// Squared search radius (5 sigma).
    reach: f64,
    sigma: f64,
    sparsity: f64,
}

impl<'a> Matcher<'a> {
    fn new(to: &'a [Vec2], options: &TransportOptions) -> Result<Matcher<'a>> {
        let entries: Vec<[f64; 2]> = to.iter().map(|q| [q.x as f64, q.y as f64]).collect();
        let tree = ImmutableKdTree::new_from_slice(&entries).map_err(|e| {
            Error::InvalidArgument(format!("kd-tree of the target contours: {e:?}"))
        })?;
        Ok(Matcher {
            tree,
            to,
            k: NonZero::new(options.neighbours.min(to.len())).unwrap_or(NonZero::<usize>::MIN),
            reach: (5.0 * options.sigma).powi(2),
            sigma: options.sigma,
            sparsity: options.sparsity,
        })
    }

    /// The total weight of B's points near `c` and their weighted mean
    /// (periodic), or None when none is within reach.
    fn target(&self, c: Vec2) -> Option<(f64, glam::DVec2)> {
        let found = self
            .tree
            .query(&[c.x as f64, c.y as f64])
            .periodic_boundary_condition(&[1.0, 1.0])
            .nearest_n::<SquaredEuclidean<f64>>(self.k)
            .within(self.reach)
            .execute();
        let (mut weight, mut target) = (0.0f64, glam::DVec2::ZERO);
        for q in found {
            let r = wrapped(c, self.to[q.item as usize]).as_dvec2();
            let dist = r.length();
            let w = (-dist * dist / (2.0 * self.sigma * self.sigma)).exp()
                * dist.max(1e-3).powf(self.sparsity - 2.0);
            weight += w;
            target += w * (c.as_dvec2() + r);
        }
        (weight > 0.0).then(|| (weight, target / weight))
    }
}

/// One point's term of the data energy: its stencil, weight and the
/// displacement it should reach.
struct Goal<'a> {
    stencil: &'a Stencil,
    weight: f64,
    displacement: Vec2,
}

/// The normal equations of the data term, sum of w (stencil . d - goal)^2
/// over `goals` with weights normalised to 1: matrix triplets (shared by
/// both axes) and the right-hand side of each axis, over `unknowns` nodes.
fn data_term(goals: &[Goal], unknowns: usize) -> (Vec<Entry>, [Vec<f64>; 2]) {
    let total: f64 = goals.iter().map(|g| g.weight).sum();
    let mut data = Vec::with_capacity(16 * goals.len());
    let mut rhs = [vec![0.0f64; unknowns], vec![0.0f64; unknowns]];
    for g in goals {
        let (s, w) = (g.stencil, g.weight / total);
        for a in 0..4 {
            for b in 0..4 {
                data.push((s.nodes[a], s.nodes[b], w * s.weights[a] * s.weights[b]));
            }
            rhs[0][s.nodes[a]] += w * s.weights[a] * g.displacement.x as f64;
            rhs[1][s.nodes[a]] += w * s.weights[a] * g.displacement.y as f64;
        }
    }
    (data, rhs)
}

/// The n x n grid of the periodic (n - 1)^2 node displacements `current`.
fn grid_of(current: &[[f64; 2]], n: usize) -> Grid {
    let m = n - 1;
    let mut grid = Grid::identity(n);
    for (i, node) in grid.nodes.iter_mut().enumerate() {
        let (k, l) = (i % n, i / n);
        let d = current[(k % m) + (l % m) * m];
        *node += Vec2::new(d[0] as f32, d[1] as f32);
    }
    grid
}

/// The grid f: A -> B that transports `from` (contour points of A) onto `to`
/// (those of B), both in [0, 1]^2.
pub fn solve(
    from: &[Vec2],
    to: &[Vec2],
    options: &TransportOptions,
) -> Result<(Grid, TransportReport)> {
    options.check()?;
    if from.is_empty() || to.is_empty() {
        return Err(Error::InvalidArgument(
            "the transport needs contour points in both materials".into(),
        ));
    }
    let (n, m) = (options.n, options.n - 1);
    let matcher = Matcher::new(to, options)?;
    let stencils: Vec<Stencil> = from.iter().map(|&p| Stencil::of(p, n)).collect();
    let regular = laplacian_squared(m, options.lambda);
    let systems = [System::new(m, 0, &regular)?, System::new(m, 1, &regular)?];
    let mut current = vec![[0.0f64; 2]; m * m];
    for t in 1..=options.iterations {
        // Matching: per point, the weighted mean target of its neighbours.
        let goals: Vec<Goal> = from
            .iter()
            .zip(&stencils)
            .filter_map(|(p, stencil)| {
                let (weight, target) = matcher.target(*p + stencil.apply(&current))?;
                let displacement = (target - p.as_dvec2()).as_vec2();
                Some(Goal {
                    stencil,
                    weight,
                    displacement,
                })
            })
            .collect();
        if goals.is_empty() {
            break;
        }
        let (data, rhs) = data_term(&goals, m * m);
        let solved = [
            systems[0].solve(&data, &rhs[0])?,
            systems[1].solve(&data, &rhs[1])?,
        ];
        let step = t as f64 / options.iterations as f64;
        for (j, d) in current.iter_mut().enumerate() {
            for (axis, v) in d.iter_mut().enumerate() {
                *v += step * (solved[axis][j] - *v);
            }
        }
    }
    let grid = grid_of(&current, n);
    let report = TransportReport {
        matching_before: mean_nearest(&matcher.tree, from.iter().copied()),
        matching_after: mean_nearest(
            &matcher.tree,
            from.iter().map(|&p| grid.eval(p).rem_euclid(Vec2::ONE)),
        ),
        distortion: grid.distortion(),
    };
    Ok((grid, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a few circles, and the same circles moved by a smooth
    /// displacement that vanishes on the borders.
    fn circles(shift: f32) -> Vec<Vec2> {
        let centres = [
            Vec2::new(0.3, 0.3),
            Vec2::new(0.7, 0.35),
            Vec2::new(0.5, 0.72),
        ];
        centres
            .iter()
            .flat_map(|&c| {
                (0..400).map(move |i| {
                    c + 0.12 * Vec2::from_angle(i as f32 * std::f32::consts::TAU / 400.0)
                })
            })
            .map(|p| {
                p + shift
                    * Vec2::new(
                        (std::f32::consts::PI * p.x).sin() * (std::f32::consts::PI * p.y).sin(),
                        0.0,
                    )
            })
            .collect()
    }

    #[test]
    fn the_transport_pulls_the_contours_together() {
        let (from, to) = (circles(0.0), circles(0.012));
        let options = TransportOptions {
            n: 33,
            ..Default::default()
        };
        let (grid, report) = solve(&from, &to, &options).expect("solve");
        assert!(report.matching_before > 0.004, "{report:?}");
        assert!(
            report.matching_after < 0.35 * report.matching_before,
            "{report:?}"
        );
        // The border stays on the border in its normal coordinate.
        for l in 0..33 {
            assert!(
                grid.nodes[l * 33].x.abs() < 1e-6 && (grid.nodes[32 + l * 33].x - 1.0).abs() < 1e-6
            );
        }
        assert!(grid.nodes[0].length() < 1e-6);
    }

    /// Not exactly: each point's target is the IRLS mean of its k nearest
    /// points, which sits a little inside a curved contour.
    #[test]
    fn identical_contours_give_nearly_the_identity() {
        let from = circles(0.0);
        let (_, report) = solve(
            &from,
            &from,
            &TransportOptions {
                n: 17,
                ..Default::default()
            },
        )
        .expect("solve");
        assert!(
            report.distortion < 1e-3 && report.matching_after < 1e-3,
            "{report:?}"
        );
    }

    #[test]
    fn bad_options_are_rejected() {
        let p = circles(0.0);
        assert!(solve(
            &p,
            &p,
            &TransportOptions {
                sparsity: 0.0,
                ..Default::default()
            }
        )
        .is_err());
        assert!(solve(&p, &[], &TransportOptions::default()).is_err());
    }
}
