//! CPU twin of MIPNet inference (rayon over rows); the GPU kernels are
//! `shaders/mipnet_{inputs,dense,finish}.comp`.

use rayon::prelude::*;

use super::{
    a_inputs, b_inputs, neighbour_coord, network_texel, residual, stored_normal, Model, CHANNELS,
    MAX_BASES, OUTPUTS,
};
use crate::material::{is_last_level, level_sizes, Material};
use crate::mip::planes::texels;
use crate::mip::{EncodedLevel, Filter, Planes};

/// One level as the networks read it: every texel's network inputs
/// (nx, ny, a, b, c, displacement), row-major.
pub(crate) struct NetworkLevel {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[f32; CHANNELS]>,
}

impl NetworkLevel {
    fn of_material(m: &Material) -> Self {
        let texels = (0..m.texels())
            .into_par_iter()
            .map(|i| {
                let [_, normal, tensor] = texels(m, i);
                network_texel(normal, tensor)
            })
            .collect();
        NetworkLevel {
            width: m.width,
            height: m.height,
            texels,
        }
    }

    fn of_planes([_, normal, tensor]: &Planes, (width, height): (u32, u32)) -> Self {
        let texels = normal
            .par_iter()
            .zip(tensor)
            .map(|(n, t)| network_texel(*n, *t))
            .collect();
        NetworkLevel {
            width,
            height,
            texels,
        }
    }

    fn texel(&self, x: u32, y: u32) -> [f32; CHANNELS] {
        self.texels[(y * self.width + x) as usize]
    }

    /// Column and row of texel `d` of the 2x2 block under output (x, y), clamped.
    fn child(&self, x: u32, y: u32, d: usize) -> (u32, u32) {
        (
            (2 * x + (d & 1) as u32).min(self.width - 1),
            (2 * y + (d >> 1) as u32).min(self.height - 1),
        )
    }
}

/// The 2x2 block of `level` under output texel (x, y), row-major: 24 inputs.
fn block2(level: &NetworkLevel, x: u32, y: u32, out: &mut [f32]) {
    for d in 0..4 {
        let (cx, cy) = level.child(x, y, d);
        out[d * CHANNELS..(d + 1) * CHANNELS].copy_from_slice(&level.texel(cx, cy));
    }
}

/// The 4x4 block of `k2` under output texel (x, y) (through the 2x2 block of
/// `k1`), row-major: 96 inputs.
fn block4(k2: &NetworkLevel, k1: &NetworkLevel, x: u32, y: u32, out: &mut [f32]) {
    for d1 in 0..4 {
        let (x1, y1) = k1.child(x, y, d1);
        for d2 in 0..4 {
            let (x2, y2) = k2.child(x1, y1, d2);
            let row = 2 * (d1 >> 1) + (d2 >> 1);
            let col = 2 * (d1 & 1) + (d2 & 1);
            let at = (row * 4 + col) * CHANNELS;
            out[at..at + CHANNELS].copy_from_slice(&k2.texel(x2, y2));
        }
    }
}

/// Copies the bases' network texels after `at` in `out`, one after the other.
fn put_bases(bases: &[[f32; CHANNELS]], at: usize, out: &mut [f32]) {
    for (j, b) in bases.iter().enumerate() {
        out[at + j * CHANNELS..at + (j + 1) * CHANNELS].copy_from_slice(b);
    }
}

/// The base filters' decoded level k, as the networks read it.
pub(super) struct BaseLevel {
    planes: Vec<Planes>,
    width: u32,
    height: u32,
    /// k: how many levels below level 0.
    level: usize,
}

impl BaseLevel {
    pub fn decode(bases: &[EncodedLevel], level: usize) -> Self {
        BaseLevel {
            planes: bases.iter().map(EncodedLevel::decoded_planes).collect(),
            width: bases[0].width,
            height: bases[0].height,
            level,
        }
    }

    /// The network texels of texel `i`, one per base, into `out`.
    pub fn texels(&self, i: usize, out: &mut [[f32; CHANNELS]]) {
        for (o, [_, normal, tensor]) in out.iter_mut().zip(&self.planes) {
            *o = network_texel(normal[i], tensor[i]);
        }
    }

    /// The bases' network texels of the texels around (x, y), row-major
    /// over the 3x3 neighbourhood without its centre, each kept in the
    /// texel's aligned tile ([`neighbour_coord`]): the neighbour after the
    /// other, the bases in order, into `out`.
    fn around(&self, (x, y): (u32, u32), out: &mut [f32]) {
        let mut at = 0;
        for d in (0..9).filter(|&d| d != 4) {
            let nx = neighbour_coord(x, d % 3 - 1, self.width, self.level);
            let ny = neighbour_coord(y, d / 3 - 1, self.height, self.level);
            let i = (ny * self.width + nx) as usize;
            for [_, normal, tensor] in &self.planes {
                out[at..at + CHANNELS].copy_from_slice(&network_texel(normal[i], tensor[i]));
                at += CHANNELS;
            }
        }
    }
}

/// H_A's input for output texel (x, y): the 2x2 block of `k1`, the base
/// filters' texels `bases` and, if `model` sees its neighbours, theirs
/// around (x, y) in `level` (`a_inputs` values into `out`).
pub(super) fn a_input(
    model: &Model,
    k1: &NetworkLevel,
    (x, y): (u32, u32),
    bases: &[[f32; CHANNELS]],
    level: &BaseLevel,
    out: &mut [f32],
) {
    block2(k1, x, y, &mut out[..4 * CHANNELS]);
    put_bases(bases, 4 * CHANNELS, out);
    if model.neighbours.a {
        level.around((x, y), &mut out[a_inputs(bases.len(), false)..]);
    }
}

/// H_B's input for output texel (x, y): the 4x4 block of `k2`, the 2x2 block
/// of `k1`, H_A's estimate with the bases' h', then the base filters' texels
/// `bases` and, if `model`'s H_B sees its neighbours, theirs around (x, y)
/// in `level` (`b_inputs` values into `out`).
pub(super) fn b_input(
    model: &Model,
    (k2, k1): (&NetworkLevel, &NetworkLevel),
    (x, y): (u32, u32),
    estimate: &[f32; OUTPUTS],
    bases: &[[f32; CHANNELS]],
    level: &BaseLevel,
    out: &mut [f32],
) {
    let (blocks, rest) = out.split_at_mut(16 * CHANNELS);
    block4(k2, k1, x, y, blocks);
    block2(k1, x, y, &mut rest[..4 * CHANNELS]);
    rest[4 * CHANNELS..5 * CHANNELS - 1].copy_from_slice(estimate);
    rest[5 * CHANNELS - 1] = bases[0][CHANNELS - 1];
    put_bases(bases, 5 * CHANNELS, rest);
    if model.neighbours.b {
        level.around((x, y), &mut out[b_inputs(bases.len(), false)..]);
    }
}

/// Output texel (x, y) of level k from level k-1 (`k1`), past level 1
/// level k-2 (`k2`), and the base filters' network texels of level k
/// (`bases`). Returns (nx, ny, a, b, c).
fn texel_step(
    model: &Model,
    k2: Option<&NetworkLevel>,
    k1: &NetworkLevel,
    x: u32,
    y: u32,
    bases: &[[f32; CHANNELS]],
    level: &BaseLevel,
) -> [f32; OUTPUTS] {
    let mut input = [0.0f32; INPUT_ROOM];
    a_input(model, k1, (x, y), bases, level, &mut input);
    let estimate = residual(bases, &model.a.forward(&input[..model.a.layers[0].inputs]));
    let Some(k2) = k2 else { return estimate };
    b_input(model, (k2, k1), (x, y), &estimate, bases, level, &mut input);
    residual(bases, &model.b.forward(&input[..model.b.layers[0].inputs]))
}

/// The most inputs either network takes.
const INPUT_ROOM: usize = if a_inputs(MAX_BASES, true) > b_inputs(MAX_BASES, true) {
    a_inputs(MAX_BASES, true)
} else {
    b_inputs(MAX_BASES, true)
};

/// Writes a network result (nx, ny, a, b, c) into a level's normal texel
/// (keeping its height) and tensor texel.
pub(super) fn store(v: [f32; OUTPUTS], normal: &mut [f32; 4], tensor: &mut [f32; 4]) {
    let s = stored_normal(v[0], v[1]);
    *normal = [s[0], s[1], s[2], normal[3]];
    *tensor = [v[2], v[3], v[4], 0.0];
}

/// Rewrites the normal and tensor of `next` (the box level k) with MIPNet's,
/// on top of `bases` (the base filters' levels k), one texel at a time.
fn mipnet_level(
    model: &Model,
    k2: Option<&NetworkLevel>,
    k1: &NetworkLevel,
    bases: &[EncodedLevel],
    next: &mut Planes,
    k: usize,
) {
    let decoded = BaseLevel::decode(bases, k);
    let [_, normal, tensor] = next;
    let w = bases[0].width as usize;
    normal
        .par_chunks_mut(w)
        .zip(tensor.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, (nrow, trow))| {
            let mut b = [[0.0; CHANNELS]; MAX_BASES];
            let b = &mut b[..bases.len()];
            for (x, (n, t)) in nrow.iter_mut().zip(trow.iter_mut()).enumerate() {
                decoded.texels(y * w + x, b);
                store(
                    texel_step(model, k2, k1, x as u32, y as u32, b, &decoded),
                    n,
                    t,
                );
            }
        });
}

/// Rewrites level k's normal and tensor (box level `next`) from levels k-1,
/// k-2 and the base filters' encoded levels k; the last argument is k.
pub(super) type LevelStep =
    fn(&Model, Option<&NetworkLevel>, &NetworkLevel, &[EncodedLevel], &mut Planes, usize);

/// Where a cascade starts: level `at` of a chain and the MIPNet level
/// before it (none at level 0).
pub(super) struct Start<'a> {
    pub previous: Option<&'a Material>,
    pub level: &'a Material,
    pub at: usize,
}

/// At most `count` MIPNet levels after `start` (down to 1x1 at most), each
/// level's networks run by `step`, `bases` being the model's base filters
/// at the level after it. Returns the levels and the base filters at the
/// last of them. `progress(done, total)` counts levels. From level 0 this
/// is the whole chain, or a band's levels; from the stacked bands of a
/// coarse level it is how a banded build goes on.
pub(super) fn cascade(
    model: &Model,
    start: Start,
    mut bases: Vec<EncodedLevel>,
    step: LevelStep,
    count: usize,
    progress: &mut dyn FnMut(usize, usize),
) -> (Vec<Material>, Vec<EncodedLevel>) {
    let Start {
        previous,
        level,
        at,
    } = start;
    let mut k2 = previous.map(NetworkLevel::of_material);
    let mut k1 = NetworkLevel::of_material(level);
    // The box level after k1, which the networks rewrite.
    let mut next = EncodedLevel::level1(Filter::Box, level);
    let total = (level_sizes(level.width, level.height).len() - 1).min(count);
    let mut levels = vec![];
    loop {
        step(
            model,
            k2.as_ref(),
            &k1,
            &bases,
            &mut next.planes,
            at + levels.len() + 1,
        );
        levels.push(next.decode());
        progress(levels.len(), total);
        if levels.len() == total {
            return (levels, bases);
        }
        let coarser = next.next();
        k2 = Some(std::mem::replace(
            &mut k1,
            NetworkLevel::of_planes(&next.planes, (next.width, next.height)),
        ));
        next = coarser;
        bases = bases.iter().map(EncodedLevel::next).collect();
    }
}

/// The MIPNet levels of `level0` after level 0, each level's networks run
/// by `step`.
pub(super) fn pyramid_levels(
    model: &Model,
    level0: &Material,
    step: LevelStep,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<Material> {
    if is_last_level(level0.width, level0.height) {
        return vec![];
    }
    let bases = base_levels1(model, level0);
    let start = Start {
        previous: None,
        level: level0,
        at: 0,
    };
    cascade(model, start, bases, step, usize::MAX, progress).0
}

/// The model's base filters at level 1 of `level0`, in the model's order:
/// what [`cascade`] starts from at level 0.
pub(super) fn base_levels1(model: &Model, level0: &Material) -> Vec<EncodedLevel> {
    model
        .bases
        .iter()
        .map(|&f| EncodedLevel::level1(f, level0))
        .collect()
}

/// The MIPNet chain of `level0` down to 1x1, level 0 included: the
/// reference, one texel at a time.
pub fn pyramid_cpu(model: &Model, level0: &Material) -> Vec<Material> {
    let mut levels = vec![level0.clone()];
    levels.extend(pyramid_levels(model, level0, mipnet_level, &mut |_, _| {}));
    levels
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brdf::BrdfModel;
    use crate::material::procedural::{generate, Pattern};
    use crate::mip::{pyramid_cpu as filter_pyramid, Filter};
    use crate::mipnet::{a_inputs, b_inputs, net_outputs, Layer, Mlp, Neighbours};

    /// A model over `bases` whose every weight is 0: deltas and gate logits
    /// of 0 (its networks seeing their `neighbours`).
    fn untrained(bases: &[Filter], neighbours: Neighbours) -> Model {
        let zeros = |dims: &[usize]| Mlp {
            layers: dims
                .windows(2)
                .map(|d| Layer {
                    inputs: d[0],
                    outputs: d[1],
                    weight: vec![0.0; d[0] * d[1]],
                    bias: vec![0.0; d[1]],
                })
                .collect(),
        };
        let k = bases.len();
        Model::from_networks(
            BrdfModel::Ggx,
            bases.to_vec(),
            zeros(&[a_inputs(k, neighbours.a), 8, 8, net_outputs(k)]),
            zeros(&[b_inputs(k, neighbours.b), 8, 8, 8, net_outputs(k)]),
            "zeros",
        )
        .unwrap()
    }

    #[test]
    fn zero_deltas_give_the_base_filter_at_any_size() {
        for (w, h, neighbours) in [
            (64, 64, Neighbours::NONE),
            (37, 21, Neighbours::NONE),
            (9, 1, Neighbours::NONE),
            (70, 40, Neighbours::A),
            (70, 40, Neighbours::BOTH),
        ] {
            let m = generate(Pattern::Bricks, w, h, 3);
            let model = untrained(&[Filter::from_name("toksvig").unwrap()], neighbours);
            let mipnet = pyramid_cpu(&model, &m);
            let base = filter_pyramid(model.bases[0], &m);
            assert_eq!(mipnet.len(), base.len());
            for (k, (a, b)) in mipnet.iter().zip(&base).enumerate().skip(1) {
                for i in 0..a.texels() {
                    for c in 0..3 {
                        assert!(
                            (a.normal[i][c] - b.normal[i][c]).abs() < 1e-5,
                            "{w}x{h} level {k} texel {i}"
                        );
                    }
                    assert!(
                        (a.roughness[i].a - b.roughness[i].a).abs() < 1e-6
                            && (a.roughness[i].c - b.roughness[i].c).abs() < 1e-6
                    );
                    assert_eq!(
                        (a.base_color[i], a.height_map[i]),
                        (b.base_color[i], b.height_map[i])
                    );
                }
            }
        }
    }

    #[test]
    fn an_untrained_gate_over_two_bases_is_their_mean() {
        let bases = [Filter::from_name("toksvig").unwrap(), Filter::SggxLinear];
        let model = untrained(&bases, Neighbours::NONE);
        let m = generate(Pattern::Cellular, 48, 40, 2);
        let mipnet = pyramid_cpu(&model, &m);
        let [p, q] = [0, 1].map(|j| filter_pyramid(bases[j], &m));
        for k in 1..mipnet.len() {
            for i in 0..mipnet[k].texels() {
                let (n, t) = (mipnet[k].normal[i], mipnet[k].roughness[i]);
                let (np, nq) = (p[k].normal[i], q[k].normal[i]);
                let (tp, tq) = (p[k].roughness[i], q[k].roughness[i]);
                // The stored normal is the unit normal of the mean (nx, ny).
                let mean = [(np[0] + nq[0]) / 2.0, (np[1] + nq[1]) / 2.0];
                let s = crate::mipnet::stored_normal(mean[0], mean[1]);
                assert!(
                    (0..3).all(|c| (n[c] - s[c]).abs() < 1e-5),
                    "level {k} texel {i}"
                );
                assert!(
                    (t.a - (tp.a + tq.a) / 2.0).abs() < 1e-6
                        && (t.b - (tp.b + tq.b) / 2.0).abs() < 1e-6
                        && (t.c - (tp.c + tq.c) / 2.0).abs() < 1e-6,
                    "level {k} texel {i}: {t:?} vs {tp:?}, {tq:?}"
                );
            }
        }
    }

    #[test]
    fn trained_model_corrects_its_base_where_normals_vary() {
        let m = generate(Pattern::Grooves, 64, 64, 1);
        let model = Model::builtin(BrdfModel::Ggx).unwrap();
        let mipnet = pyramid_cpu(&model, &m);
        let base = filter_pyramid(model.bases[0], &m);
        let diff: f32 = mipnet[3]
            .roughness
            .iter()
            .zip(&base[3].roughness)
            .map(|(a, b)| (a.a - b.a).abs() + (a.b - b.b).abs())
            .sum();
        let mean = diff / mipnet[3].texels() as f32;
        // An untrained model gives 0; the shipped one measures 7.9e-5: a
        // small correction of Toksvig (sdk/models/README.md).
        assert!(
            mean > 2e-5,
            "mean tensor change against the base filter {mean}"
        );
        for level in &mipnet[1..] {
            for (n, t) in level.normal.iter().zip(&level.roughness) {
                assert!(((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-5);
                assert!(
                    t.a >= crate::material::ALPHA_EPS
                        && t.a <= 1.0
                        && t.b >= crate::material::ALPHA_EPS
                        && t.b <= 1.0
                );
            }
        }
    }
}
