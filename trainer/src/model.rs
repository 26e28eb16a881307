//! The two MLPs of MIPNet (docs/mipnet.md): H_A maps a 2x2 block of level
//! k-1 and the base filters' texels of level k (24 + 6K inputs) to a
//! residual of level k and the gate logits, H_B the 4x4 block of level k-2,
//! the 2x2 block of level k-1, H_A's estimate and the base texels of level k
//! (126 + 6K inputs). LeakyReLU between layers (the SDK's slope), none on the
//! output.

use burn::module::Param;
use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::activation::leaky_relu;

use crate::data::Rng;

// The network's shape is the SDK's: it checks the weights against it on load.
pub use matmip::mipnet::{
    a_inputs, b_inputs, net_outputs, Neighbours, CHANNELS, LEAKY_SLOPE, OUTPUTS,
};

/// Widths of the hidden layers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Preset {
    pub name: &'static str,
    pub width_a: usize,
    pub width_b: usize,
}

/// Chapter V's widths: W_A 64, W_B 128.
pub const FAST: Preset = Preset {
    name: "fast",
    width_a: 64,
    width_b: 128,
};
/// Chapter V's W_B with twice its W_A (128/128): H_A, which writes level 1
/// and every level's estimate for H_B, gets the width. 1.26x `fast`'s
/// multiply-adds per texel of levels 2-5, 1.76x over a whole pyramid.
pub const WIDE_A: Preset = Preset {
    name: "wide-a",
    width_a: 128,
    width_b: 128,
};
/// Twice chapter V's widths: W_A 128, W_B 256 (about 4x the multiply-adds).
pub const WIDE: Preset = Preset {
    name: "wide",
    width_a: 128,
    width_b: 256,
};
/// The paper's widths: W_A 512, W_B 1024.
pub const PAPER: Preset = Preset {
    name: "paper",
    width_a: 512,
    width_b: 1024,
};

/// A multilayer perceptron with LeakyReLU between its layers.
#[derive(Module, Debug)]
pub struct Mlp {
    pub layers: Vec<Linear>,
}

impl Mlp {
    /// Layers of sizes `dims[0] -> dims[1] -> ... -> dims[n]`, drawn from
    /// `rng`: weights and biases uniform in +-1/sqrt(fan-in) (burn's default
    /// Kaiming-uniform, but from the run's own seed, so a run is
    /// reproducible), except the output layer, which starts at zero so that
    /// an untrained cascade is exactly its base filter (the mean of its bases).
    /// The weights of the first layer's last `silent` inputs start at zero
    /// too, and the rest are drawn as for `dims[0] - silent` inputs: the
    /// network starts as the same seed's network without those inputs.
    pub fn new(dims: &[usize], silent: usize, rng: &mut Rng, device: &Device) -> Mlp {
        let last = dims.len().saturating_sub(2);
        let layers = dims
            .windows(2)
            .enumerate()
            .map(|(i, d)| {
                let drawn_inputs = if i == 0 { d[0] - silent } else { d[0] };
                let bound = if i == last {
                    0.0
                } else {
                    1.0 / (drawn_inputs as f32).sqrt()
                };
                let mut draw = |n: usize| -> Vec<f32> {
                    (0..n)
                        .map(|_| bound * (2.0 * rng.uniform() - 1.0))
                        .collect()
                };
                let mut weights = draw(drawn_inputs * d[1]);
                weights.resize(d[0] * d[1], 0.0);
                let weight =
                    Tensor::<1>::from_floats(weights.as_slice(), device).reshape([d[0], d[1]]);
                let bias = Tensor::<1>::from_floats(draw(d[1]).as_slice(), device);
                Linear {
                    weight: Param::from_tensor(weight),
                    bias: Some(Param::from_tensor(bias)),
                }
            })
            .collect();
        Mlp { layers }
    }

    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len().saturating_sub(1);
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if i < last {
                x = leaky_relu(x, LEAKY_SLOPE as f64);
            }
        }
        x
    }
}

/// How the first-layer weights of the neighbour inputs start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum NeighbourStart {
    /// Drawn with the others (the fan-in counts them).
    Drawn,
    /// At zero, the others drawn as without neighbours: an untrained
    /// network is the same seed's network that does not see them.
    Zero,
}

/// H_A and H_B.
#[derive(Module, Debug)]
pub struct MipNet {
    pub a: Mlp,
    pub b: Mlp,
}

impl MipNet {
    /// Which networks take their neighbours' base texels: those whose
    /// first layer is as wide as [`a_inputs`] or [`b_inputs`] with
    /// neighbours says.
    pub fn neighbours(&self) -> Neighbours {
        let outputs = self.a.layers.last().map_or(0, |l| l.weight.dims()[1]);
        let bases = outputs.saturating_sub(OUTPUTS).max(1);
        let inputs = |mlp: &Mlp| mlp.layers[0].weight.dims()[0];
        Neighbours::of_input_widths(bases, inputs(&self.a), inputs(&self.b))
    }

    /// The network with both gates' first logit starting at `logit` instead
    /// of 0, so that an untrained network leans to its first base filter
    /// (weight e^logit / (e^logit + K - 1)). No change with one base.
    pub fn leaning_to_first_base(mut self, logit: f32, device: &Device) -> MipNet {
        for mlp in [&mut self.a, &mut self.b] {
            let Some(last) = mlp.layers.last_mut() else {
                continue;
            };
            let outputs = last.weight.dims()[1];
            if outputs <= OUTPUTS || logit == 0.0 {
                continue;
            }
            let mut values = last
                .bias
                .as_ref()
                .map(|b| crate::floats(b.val()))
                .unwrap_or_else(|| vec![0.0; outputs]);
            values.resize(outputs, 0.0);
            values[OUTPUTS] = logit;
            last.bias = Some(Param::from_tensor(Tensor::<1>::from_floats(
                values.as_slice(),
                device,
            )));
        }
        self
    }

    /// The network the SDK ships for `brdf`, with the SDK's model (its base
    /// filters and metadata).
    pub fn builtin(
        brdf: matmip::brdf::BrdfModel,
        device: &Device,
    ) -> Result<(MipNet, matmip::mipnet::Model), String> {
        use burn::store::{ModuleSnapshot, SafetensorsStore};
        let model = matmip::mipnet::Model::builtin(brdf).map_err(|e| e.to_string())?;
        let preset = Preset {
            name: "built-in",
            width_a: model.width_a,
            width_b: model.width_b,
        };
        let mut net = MipNet::new(preset, model.bases.len(), model.neighbours, 1, device);
        let weights = matmip::mipnet::Model::builtin_weights(brdf).to_vec();
        net.load_from(&mut SafetensorsStore::from_bytes(Some(weights)))
            .map_err(|e| format!("built-in {} model: {e:?}", brdf.name()))?;
        Ok((net, model))
    }

    /// A freshly initialised network of `preset`'s widths over `bases` base
    /// filters, the networks `neighbours` names seeing their neighbours'
    /// base texels, the same for the same `seed`.
    pub fn new(
        preset: Preset,
        bases: usize,
        neighbours: Neighbours,
        seed: u64,
        device: &Device,
    ) -> MipNet {
        Self::starting(
            preset,
            bases,
            neighbours,
            NeighbourStart::Drawn,
            seed,
            device,
        )
    }

    /// [`MipNet::new`] with the neighbour inputs' weights starting as `start` says.
    pub fn starting(
        preset: Preset,
        bases: usize,
        neighbours: Neighbours,
        start: NeighbourStart,
        seed: u64,
        device: &Device,
    ) -> MipNet {
        let mut rng = Rng(seed);
        let outputs = net_outputs(bases);
        let silent = |inputs: fn(usize, bool) -> usize, sees: bool| match start {
            NeighbourStart::Zero if sees => inputs(bases, true) - inputs(bases, false),
            _ => 0,
        };
        MipNet {
            a: Mlp::new(
                &[
                    a_inputs(bases, neighbours.a),
                    preset.width_a,
                    preset.width_a,
                    outputs,
                ],
                silent(a_inputs, neighbours.a),
                &mut rng,
                device,
            ),
            b: Mlp::new(
                &[
                    b_inputs(bases, neighbours.b),
                    preset.width_b,
                    preset.width_b,
                    preset.width_b,
                    outputs,
                ],
                silent(b_inputs, neighbours.b),
                &mut rng,
                device,
            ),
        }
    }
}
