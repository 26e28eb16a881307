//! Training batches: tiles with their box pyramids, random light-view pairs
//! from the training set, and the ground truth rendered by the SDK's own
//! renderer (the one `matmip eval` uses).
//!
//! Training directions (fixed, docs/evaluation.md): 32 lights
//! uniform on the hemisphere of radius 1.5 at the Hammersley points
//! (i / 32, radical inverse base 2), 32 cosine-weighted views at the same
//! points; z < 0.1 pushed up. Each tile of a batch gets its own random
//! light-view pairs and a light intensity U[1, 10). The ground truth is
//! linear in the intensity: it is rendered at intensity 1 and scaled.

use burn::prelude::*;
use glam::Vec3;
use matmip::brdf::{BrdfModel, PointLight};
use matmip::eval::plane::composed_footprints;
use matmip::eval::protocol::{
    cosine_hemisphere, radical_inverse, uniform_hemisphere, Config, LIGHT_RADIUS,
};
use matmip::eval::{ground_truth_cpu, render_level_cpu};
use matmip::material::displacement;
use matmip::mip::{pyramid_cpu, Filter};
use matmip::Material;
use rayon::prelude::*;

use crate::augment::{scale_relief, scale_roughness, transform, Symmetry};
use crate::cascade::Level;
use crate::render::{Texels, V3};
use crate::tiles::{placed_tiles, Placement};

/// Levels the loss covers: 1..=5 of a 32x32 tile.
pub const LEVELS: usize = 5;

/// A training tile, its box pyramid (levels 0..=5) and where it is rendered.
#[derive(Clone, Debug)]
pub struct Tile {
    pub levels: Vec<Material>,
    pub placement: Placement,
}

impl Tile {
    pub fn new(level0: Material, placement: Placement) -> Tile {
        Tile {
            levels: pyramid_cpu(Filter::Box, &level0),
            placement,
        }
    }
}

/// Every aligned `side x side` tile of `m`, placed where it lies on `m`'s
/// plane ([`placed_tiles`]).
pub fn material_tiles(m: &Material, side: u32) -> Vec<Tile> {
    placed_tiles(m, side)
        .into_iter()
        .map(|(level0, placement)| Tile::new(level0, placement))
        .collect()
}

/// The 32 training lights and 32 training views.
pub fn training_directions() -> (Vec<Vec3>, Vec<Vec3>) {
    let n = 32;
    let lights = (0..n)
        .map(|i| uniform_hemisphere(i as f32 / n as f32, radical_inverse(i, 2)) * LIGHT_RADIUS)
        .collect();
    let views = (0..n)
        .map(|i| cosine_hemisphere(i as f32 / n as f32, radical_inverse(i, 2)))
        .collect();
    (lights, views)
}

/// A small deterministic generator (splitmix64).
#[derive(Clone, Debug)]
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    pub fn uniform(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// The network's channels of a level: (nx, ny, a, b, c, h').
pub fn level_tensor(levels: &[&Material], device: &Device) -> Level {
    let (w, h) = (levels[0].width as usize, levels[0].height as usize);
    let data: Vec<f32> = levels
        .iter()
        .flat_map(|m| {
            (0..m.texels()).flat_map(move |i| {
                let (n, s) = (m.normal[i], m.roughness[i]);
                [n[0], n[1], s.a, s.b, s.c, displacement(m.height_map[i])]
            })
        })
        .collect();
    Tensor::from_data(TensorData::new(data, [levels.len(), h, w, 6]), device)
}

/// One batch: the input level 0, the base filter's levels 1..=5, and per
/// level k = 1..=5 the texels' color,
/// metallic and positions, the lights, views and intensities, and the
/// ground truth radiance, all as [tiles, pairs, rows, columns].
pub struct Batch {
    pub level0: Level,
    /// The base filters' levels 1..=5 of the tiles (constants of the cascade).
    pub bases: Vec<Level>,
    /// The tiles' box levels 1..=5 (the baseline).
    pub boxed: Vec<Level>,
    pub levels: Vec<LevelTargets>,
}

/// What the loss needs at one level.
pub struct LevelTargets {
    pub base: V3<4>,
    pub metallic: Tensor<4>,
    pub x: Tensor<4>,
    pub y: Tensor<4>,
    pub light: V3<4>,
    pub intensity: Tensor<4>,
    pub view: V3<4>,
    pub truth: V3<4>,
}

fn t4(data: Vec<f32>, shape: [usize; 4], device: &Device) -> Tensor<4> {
    Tensor::from_data(TensorData::new(data, shape), device)
}

/// The levels 1..=5 of the pyramids of each of `tiles` by each of `bases`,
/// as network levels with the filters' channels side by side.
pub fn base_levels(bases: &[Filter], tiles: &[&Material], device: &Device) -> Vec<Level> {
    let per_filter: Vec<Vec<Level>> = bases
        .iter()
        .map(|&base| {
            let pyramids: Vec<Vec<Material>> =
                tiles.par_iter().map(|t| pyramid_cpu(base, t)).collect();
            (1..=LEVELS)
                .map(|k| level_tensor(&pyramids.iter().map(|p| &p[k]).collect::<Vec<_>>(), device))
                .collect()
        })
        .collect();
    (0..LEVELS)
        .map(|k| Tensor::cat(per_filter.iter().map(|l| l[k].clone()).collect(), 3))
        .collect()
}

/// Assembles a batch of `tiles` (each already augmented) with `pairs`
/// random light-view pairs per tile, on top of the `bases` filters.
pub fn batch(
    model: BrdfModel,
    bases: &[Filter],
    tiles: &[Tile],
    pairs: usize,
    rng: &mut Rng,
    device: &Device,
) -> Batch {
    batch_under(
        model,
        bases,
        tiles,
        &draw_configs(tiles.len(), pairs, rng),
        device,
    )
}

/// A batch of `tiles` under the given configurations (`configs[t]` for
/// tile t, the same number for every tile), on top of the `bases` filters.
pub fn batch_under(
    model: BrdfModel,
    bases: &[Filter],
    tiles: &[Tile],
    configs: &[Vec<Config>],
    device: &Device,
) -> Batch {
    let truths = ground_truths(model, tiles, configs);
    let inputs: Vec<&Material> = tiles.iter().map(|t| &t.levels[0]).collect();
    Batch {
        level0: level_tensor(&inputs, device),
        bases: base_levels(bases, &inputs, device),
        boxed: (1..=LEVELS)
            .map(|k| {
                level_tensor(
                    &tiles.iter().map(|t| &t.levels[k]).collect::<Vec<_>>(),
                    device,
                )
            })
            .collect(),
        levels: (1..=LEVELS)
            .map(|k| level_targets(k, tiles, configs, &truths, device))
            .collect(),
    }
}

/// `pairs` light-view pairs for each of `n` tiles, one light intensity per tile.
fn draw_configs(n: usize, pairs: usize, rng: &mut Rng) -> Vec<Vec<Config>> {
    let (lights, views) = training_directions();
    (0..n)
        .map(|_| {
            let intensity = 1.0 + 9.0 * rng.uniform();
            (0..pairs)
                .map(|_| Config {
                    light: PointLight {
                        position: lights[rng.below(32)],
                        intensity,
                    },
                    view: views[rng.below(32)],
                })
                .collect()
        })
        .collect()
}

/// Ground truth radiance at intensity 1: per tile, pair, level 1..=5 and texel.
type Truths = Vec<Vec<Vec<Vec<Vec3>>>>;

fn ground_truths(model: BrdfModel, tiles: &[Tile], configs: &[Vec<Config>]) -> Truths {
    tiles
        .par_iter()
        .zip(configs)
        .map(|(tile, cs)| {
            let l0 = &tile.levels[0];
            let (xs, ys) = (
                tile.placement.xs(0, l0.width as usize),
                tile.placement.ys(0, l0.height as usize),
            );
            cs.iter()
                .map(|c| {
                    let unit = Config {
                        light: PointLight {
                            intensity: 1.0,
                            ..c.light
                        },
                        ..*c
                    };
                    let r0 = render_level_cpu(model, l0, &xs, &ys, &unit);
                    (1..=LEVELS)
                        .map(|k| {
                            ground_truth_cpu(
                                &r0,
                                l0.width,
                                &composed_footprints(l0.width, k),
                                &composed_footprints(l0.height, k),
                            )
                        })
                        .collect()
                })
                .collect()
        })
        .collect()
}

/// Level `k`'s tensors: the box-filtered surface, plane positions, the
/// pairs' lights and views, and the ground truth scaled by each intensity.
fn level_targets(
    k: usize,
    tiles: &[Tile],
    configs: &[Vec<Config>],
    truths: &Truths,
    device: &Device,
) -> LevelTargets {
    let (n, pairs) = (tiles.len(), configs[0].len());
    let s = tiles[0].levels[k].width as usize;
    let shape = [n, pairs, s, s];
    let xs: Vec<Vec<f32>> = tiles.iter().map(|t| t.placement.xs(k, s)).collect();
    let ys: Vec<Vec<f32>> = tiles.iter().map(|t| t.placement.ys(k, s)).collect();
    let per_texel = |f: &dyn Fn(usize, &Material, usize) -> f32| -> Tensor<4> {
        let data = tiles
            .iter()
            .enumerate()
            .flat_map(|(j, t)| {
                (0..pairs).flat_map(move |_| (0..s * s).map(move |i| f(j, &t.levels[k], i)))
            })
            .collect();
        t4(data, shape, device)
    };
    let per_pair = |f: &dyn Fn(&Config) -> f32| -> Tensor<4> {
        let data = configs
            .iter()
            .flat_map(|cs| {
                cs.iter()
                    .flat_map(move |c| std::iter::repeat_n(f(c), s * s))
            })
            .collect();
        t4(data, shape, device)
    };
    let truth = |ch: usize| -> Tensor<4> {
        let data = truths
            .iter()
            .zip(configs)
            .flat_map(|(tp, cs)| {
                tp.iter().zip(cs).flat_map(move |(levels, c)| {
                    levels[k - 1].iter().map(move |v| v[ch] * c.light.intensity)
                })
            })
            .collect();
        t4(data, shape, device)
    };
    LevelTargets {
        base: V3 {
            x: per_texel(&|_, m, i| m.base_color[i][0]),
            y: per_texel(&|_, m, i| m.base_color[i][1]),
            z: per_texel(&|_, m, i| m.base_color[i][2]),
        },
        metallic: per_texel(&|_, m, i| m.metallic[i]),
        x: per_texel(&|j, _, i| xs[j][i % s]),
        y: per_texel(&|j, _, i| ys[j][i / s]),
        light: V3 {
            x: per_pair(&|c| c.light.position.x),
            y: per_pair(&|c| c.light.position.y),
            z: per_pair(&|c| c.light.position.z),
        },
        intensity: per_pair(&|c| c.light.intensity),
        view: V3 {
            x: per_pair(&|c| c.view.x),
            y: per_pair(&|c| c.view.y),
            z: per_pair(&|c| c.view.z),
        },
        truth: V3 {
            x: truth(0),
            y: truth(1),
            z: truth(2),
        },
    }
}

/// The largest strengths by which [`draw`] scales a tile's relief
/// ([`scale_relief`]) and roughness ([`scale_roughness`]); each strength is
/// drawn log-uniformly from [1 / max, max], and a max of 1 turns it off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scaling {
    pub relief: f32,
    pub roughness: f32,
}

impl Scaling {
    /// Tiles as the data has them.
    pub const NONE: Scaling = Scaling {
        relief: 1.0,
        roughness: 1.0,
    };
}

/// A strength drawn log-uniformly from [1 / max, max], or None at 1
/// (drawing nothing, so that the rest of the run's draws stay those of a
/// run without it).
fn strength(max: f32, rng: &mut Rng) -> Option<f32> {
    (max > 1.0).then(|| max.powf(2.0 * rng.uniform() - 1.0))
}

/// `count` tiles drawn from `pool`, each under a random symmetry and with
/// the `scaling` of its relief and roughness.
pub fn draw(pool: &[Tile], count: usize, scaling: Scaling, rng: &mut Rng) -> Vec<Tile> {
    let symmetries = Symmetry::all();
    (0..count)
        .map(|_| {
            let tile = &pool[rng.below(pool.len())];
            let sym = symmetries[rng.below(8)];
            let mut level0 = transform(&tile.levels[0], sym);
            if let Some(s) = strength(scaling.relief, rng) {
                level0 = scale_relief(&level0, s);
            }
            if let Some(s) = strength(scaling.roughness, rng) {
                level0 = scale_roughness(&level0, s);
            }
            Tile::new(level0, tile.placement)
        })
        .collect()
}

/// Texels of a predicted level, expanded over the batch's pairs.
pub fn texels(level: &Level, targets: &LevelTargets, pairs: usize) -> Texels<4> {
    let expand = |c: usize| -> Tensor<4> {
        let [n, h, w, _] = level.dims();
        level
            .clone()
            .narrow(3, c, 1)
            .reshape([n, 1, h, w])
            .repeat_dim(1, pairs)
    };
    let (nx, ny, nz) = crate::cascade::normal_xyz(level);
    let [n, h, w, _] = level.dims();
    let rep = |t: Level| t.reshape([n, 1, h, w]).repeat_dim(1, pairs);
    let normal = V3 {
        x: rep(nx),
        y: rep(ny),
        z: rep(nz),
    }
    .normalize();
    Texels {
        normal,
        a: expand(2),
        b: expand(3),
        c: expand(4),
        base: targets.base.clone(),
        metallic: targets.metallic.clone(),
        position: V3 {
            x: targets.x.clone(),
            y: targets.y.clone(),
            z: expand(5),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::augment::slopes;
    use matmip::material::procedural::bricks;
    use matmip::RoughnessTensor;

    fn relief(m: &Material) -> f32 {
        slopes(m).iter().sum()
    }

    fn roughness(m: &Material) -> f32 {
        m.roughness.iter().map(|s| s.a + s.b).sum()
    }

    /// Each drawn tile's relief and roughness against its source's.
    fn ratios(scaling: Scaling) -> Vec<[f32; 2]> {
        // Bricks made glossy enough that no alpha reaches 1 at twice its value.
        let mut bricks = bricks(32, 32, 1);
        for s in &mut bricks.roughness {
            *s = RoughnessTensor::isotropic(0.2 * s.a);
        }
        let pool = material_tiles(&bricks, 32);
        let source = &pool[0].levels[0];
        draw(&pool, 32, scaling, &mut Rng(9))
            .iter()
            .map(|t| {
                let m = &t.levels[0];
                [relief(m) / relief(source), roughness(m) / roughness(source)]
            })
            .collect()
    }

    #[test]
    fn drawn_tiles_take_strengths_within_each_scalings_range() {
        let unchanged = |q: f32| (q - 1.0).abs() < 1e-5;
        assert!(ratios(Scaling::NONE)
            .iter()
            .flatten()
            .all(|&q| unchanged(q)));
        let relief = Scaling {
            relief: 2.0,
            ..Scaling::NONE
        };
        let rough = Scaling {
            roughness: 2.0,
            ..Scaling::NONE
        };
        for (scaling, scaled) in [(relief, 0), (rough, 1)] {
            let q = ratios(scaling);
            assert!(q.iter().all(|r| unchanged(r[1 - scaled])), "{scaling:?}");
            let moved: Vec<f32> = q.iter().map(|r| r[scaled]).collect();
            assert!(
                moved.iter().all(|q| (0.5 - 1e-4..=2.0 + 1e-4).contains(q))
                    && moved.iter().any(|&q| q < 0.8)
                    && moved.iter().any(|&q| q > 1.25),
                "{scaling:?}: {moved:?}"
            );
        }
    }
}
