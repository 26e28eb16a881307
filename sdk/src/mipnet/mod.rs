//! MIPNet inference (docs/mipnet.md): normal-map detail lost in coarse
//! mips becomes anisotropic roughness.
//!
//! Every step is a residual on top of analytic filters, the model's
//! *bases* (one to four of box, Toksvig, LEAN and SGGX-linear, named in its
//! metadata): each base filter's pyramid of level 0 is built first, then
//! level 1 = project(gate(base_1) + H_A(level 0, base_1)) and every later
//! level k = project(gate(base_k) + H_B(level k-2, level k-1, H_A's
//! estimate, base_k)) on the normal and the tensor, where `gate` blends the
//! bases' texels by the softmax of the network's last outputs ([`blend`]);
//! base color, metallic and height are box filtered. A network whose
//! output layer is zero is therefore exactly its base filter (or the mean
//! of its bases).
//! The cascade runs to 1x1 on the GPU ([`pyramid_gpu`]) with a CPU twin beside
//! it ([`pyramid_cpu`], one texel at a time) and the CPU backend
//! ([`pyramid_batched`], texels batched into GEMMs): per level and chunk of texels, `mipnet_inputs.comp`
//! gathers the blocks, `mipnet_dense.comp` runs each layer (16 outputs per
//! invocation, inputs unrolled), `mipnet_finish.comp` projects.
//!
//! A network texel is (nx, ny, a, b, c, h' = 0.01 (h - 0.5)) (see
//! [`INPUT_ORDER`]). Odd sizes: the base follows the foundation's footprint
//! rule (the last column/row takes the odd remainder, see
//! [`crate::mip::footprint`]); the networks see the aligned blocks
//! [2x, 2x + 2) x [2y, 2y + 2) of level k-1 and [4x, 4x + 4) x [4y, 4y + 4)
//! of level k-2, indices clamped to the level where a side is 1. So the
//! odd last column reaches the result through the base term only, and a
//! level-k texel depends on its aligned 2^k block of level 0 (plus the odd
//! remainder at the last row/column), or with [`Model::neighbours`] on its
//! aligned [`NEIGHBOUR_TILE`] tile: aligned tiles (of at least that side)
//! give the same result as the whole map, which is how maps larger than
//! the device's buffers run.

mod batched;
mod cpu;
mod gpu;
mod model;

pub use batched::{coarser_levels_batched, pyramid_batched};
pub use cpu::pyramid_cpu;
pub use gpu::{
    pyramid_gpu, GpuOptions, Precision, MIPNET_DENSE, MIPNET_DENSE_F16, MIPNET_FINISH,
    MIPNET_FINISH_F16, MIPNET_INPUTS, MIPNET_INPUTS_F16,
};
pub use model::{Layer, Mlp, Model, DISK, FORMAT_VERSION, LEAKY_SLOPE};

/// Channels of a network texel: (nx, ny, a, b, c, h').
pub const CHANNELS: usize = 6;
/// Channels the networks change: (nx, ny, a, b, c).
pub const OUTPUTS: usize = 5;
/// Most base filters a model can blend.
pub const MAX_BASES: usize = 4;

/// Texels around the one a network writes whose base texels it also takes
/// when it sees its neighbours: the 3x3 neighbourhood without its centre.
pub const NEIGHBOURS: usize = 8;
/// Side in level-0 texels of the aligned tiles that neighbours stay in: a
/// neighbour outside the texel's tile is the tile's edge texel instead. A
/// level-k texel then still depends on its aligned tile of level 0 alone,
/// so tiles and bands of this side or multiples of it give the whole map's
/// result.
pub const NEIGHBOUR_TILE: u32 = 32;

/// Inputs a network that sees its `neighbours` adds for `bases` base
/// filters: their texels of the [`NEIGHBOURS`] around the one it writes.
const fn around_inputs(bases: usize, neighbours: bool) -> usize {
    if neighbours {
        NEIGHBOURS * bases * CHANNELS
    } else {
        0
    }
}

/// H_A's inputs: a 2x2 block, the texel of each of `bases` base filters
/// and, if it sees its `neighbours`, theirs of the [`NEIGHBOURS`] around it.
pub const fn a_inputs(bases: usize, neighbours: bool) -> usize {
    (4 + bases) * CHANNELS + around_inputs(bases, neighbours)
}

/// Coordinate `x + d` (d in -1..=1) of a level `side` texels long,
/// `level` levels below level 0, kept in x's aligned [`NEIGHBOUR_TILE`]
/// tile of level 0 and in the level (GPU twin: `neighbour_coord` in
/// `shaders/mipnet.glsl`).
pub(crate) fn neighbour_coord(x: u32, d: i32, side: u32, level: usize) -> u32 {
    let tile = (NEIGHBOUR_TILE >> level.min(31)).max(1);
    let first = x / tile * tile;
    let last = (first + tile).min(side) - 1;
    x.saturating_add_signed(d).clamp(first, last)
}

/// H_B's inputs: a 4x4 block, a 2x2 block, H_A's estimate, the texel of
/// each of `bases` base filters and, if it sees its `neighbours`, theirs of
/// the [`NEIGHBOURS`] around it.
pub const fn b_inputs(bases: usize, neighbours: bool) -> usize {
    (16 + 4 + 1 + bases) * CHANNELS + around_inputs(bases, neighbours)
}

/// Which networks of a model also take the base texels of the
/// [`NEIGHBOURS`] around the texel they write (kept in its aligned
/// [`NEIGHBOUR_TILE`] tile).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Neighbours {
    pub a: bool,
    pub b: bool,
}

impl Neighbours {
    /// Neither network.
    pub const NONE: Neighbours = Neighbours { a: false, b: false };
    /// H_A alone (model format version 4).
    pub const A: Neighbours = Neighbours { a: true, b: false };
    /// Both networks.
    pub const BOTH: Neighbours = Neighbours { a: true, b: true };

    /// Whether either network does: a level-k texel then depends on its
    /// aligned [`NEIGHBOUR_TILE`] tile, not only its 2^k block.
    pub fn any(self) -> bool {
        self.a || self.b
    }

    /// Which networks over `bases` base filters see their neighbours, read
    /// from their input widths (`a_width` for H_A, `b_width` for H_B).
    pub fn of_input_widths(bases: usize, a_width: usize, b_width: usize) -> Neighbours {
        Neighbours {
            a: a_width == a_inputs(bases, true),
            b: b_width == b_inputs(bases, true),
        }
    }
}

/// Gate logits after the [`OUTPUTS`] deltas: one per base when there are
/// several, none for a single base.
pub const fn gate_logits(bases: usize) -> usize {
    if bases > 1 {
        bases
    } else {
        0
    }
}

/// Outputs of both networks over `bases` base filters: the deltas, then the gate logits.
pub const fn net_outputs(bases: usize) -> usize {
    OUTPUTS + gate_logits(bases)
}

/// The gate: the bases' (nx, ny, a, b, c) weighted by the softmax of
/// `logits` (one per base; a single base is taken as it is).
pub(crate) fn blend(bases: &[[f32; CHANNELS]], logits: &[f32]) -> [f32; OUTPUTS] {
    if bases.len() == 1 {
        return std::array::from_fn(|c| bases[0][c]);
    }
    let top = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut weights = [0.0f32; MAX_BASES];
    let weights = &mut weights[..logits.len()];
    weights
        .iter_mut()
        .zip(logits)
        .for_each(|(w, l)| *w = (l - top).exp());
    let total: f32 = weights.iter().sum();
    std::array::from_fn(|c| {
        bases
            .iter()
            .zip(&*weights)
            .map(|(b, w)| b[c] * w)
            .sum::<f32>()
            / total
    })
}

/// The level texel of network output `out` (deltas, then gate logits) on
/// top of the bases' texels: project(gate(bases) + delta).
pub(crate) fn residual(bases: &[[f32; CHANNELS]], out: &[f32]) -> [f32; OUTPUTS] {
    let gated = blend(bases, &out[OUTPUTS..OUTPUTS + gate_logits(bases.len())]);
    project(std::array::from_fn(|i| gated[i] + out[i]))
}

/// The input order's text, with `$h_a_tail` after H_A's base texels and
/// `$h_b_tail` after H_B's.
macro_rules! input_order {
    ($h_a_tail:expr, $h_b_tail:expr) => {
        concat!(
            "block texels row-major (top row first, left to right); per texel (nx, ny, a, b, c, h' = 0.01 (h - 0.5)); H_A input = 2x2 block of level k-1, then each base filter's texel of level k in base_filters order",
            $h_a_tail,
            "; H_B input = 4x4 block of level k-2, then 2x2 block of level k-1, then H_A's estimate of level k, then each base filter's texel of level k",
            $h_b_tail,
            "; outputs (nx, ny, a, b, c) deltas, then one gate logit per base filter when there are several"
        )
    };
}
/// What a network that sees its neighbours takes after its base texels.
macro_rules! neighbours_tail {
    () => {
        ", then with neighbours the base filters' texels of the 8 texels around it (3x3 row-major without the centre; per texel the base filters in order), each kept within the texel's aligned 32x32 tile of level 0"
    };
}
/// The flattening order of the networks' inputs and outputs; part of the
/// weights format, written by the trainer into the metadata and checked on
/// load.
pub const INPUT_ORDER: &str = input_order!(neighbours_tail!(), neighbours_tail!());
/// The input order version 4 files recorded: neighbours for H_A alone.
pub(crate) const INPUT_ORDER_V4: &str = input_order!(neighbours_tail!(), "");
/// The input order version 3 files recorded: no neighbours.
pub(crate) const INPUT_ORDER_V3: &str = input_order!("", "");

/// The network texel of a normal plane texel (xyz, height) and a tensor texel.
pub(crate) fn network_texel(normal: [f32; 4], tensor: [f32; 4]) -> [f32; CHANNELS] {
    [
        normal[0],
        normal[1],
        tensor[0],
        tensor[1],
        tensor[2],
        crate::material::displacement(normal[3]),
    ]
}

/// (nx, ny) scaled onto the disk of radius [`DISK`], and nz = sqrt(max(1 - nx^2 - ny^2, 1e-3)).
pub(crate) fn disk_normal(nx: f32, ny: f32) -> [f32; 3] {
    let r = (nx * nx + ny * ny + 1e-12).sqrt();
    let scale = DISK / r.max(DISK);
    let (x, y) = (nx * scale, ny * scale);
    [x, y, (1.0 - x * x - y * y).max(1e-3).sqrt()]
}

/// The projection of the spec, in its order: the tensor onto its valid set
/// ([`crate::brdf::tensor::project`]), then the normal onto the disk. Input
/// and output are (nx, ny, a, b, c).
pub(crate) fn project(v: [f32; OUTPUTS]) -> [f32; OUTPUTS] {
    let t = crate::brdf::tensor::project(crate::material::RoughnessTensor {
        a: v[2],
        b: v[3],
        c: v[4],
    });
    let n = disk_normal(v[0], v[1]);
    [n[0], n[1], t.a, t.b, t.c]
}

/// The unit normal stored for network normal (nx, ny) (already on the disk).
pub fn stored_normal(nx: f32, ny: f32) -> [f32; 3] {
    let nz = (1.0 - nx * nx - ny * ny).max(1e-3).sqrt();
    let len = (nx * nx + ny * ny + nz * nz).sqrt();
    [nx / len, ny / len, nz / len]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::ALPHA_EPS;

    #[test]
    fn projection_puts_normals_on_the_disk_and_keeps_valid_texels() {
        for (nx, ny) in [(0.0, 0.0), (0.3, -0.4), (1.0, 0.0), (-2.0, 3.0), (0.7, 0.7)] {
            let p = project([nx, ny, 2.0, -1.0, 5.0]);
            assert!(
                (p[0] * p[0] + p[1] * p[1]).sqrt() <= DISK + 1e-6,
                "{nx} {ny}: {p:?}"
            );
            assert_eq!((p[2], p[3], p[4]), (1.0, ALPHA_EPS, 0.0));
        }
        // Inside the valid set, projection changes nothing.
        assert_eq!(
            project([0.1, -0.2, 0.3, 0.2, 0.01]),
            [0.1, -0.2, 0.3, 0.2, 0.01]
        );
    }
}
