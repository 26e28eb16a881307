//! A trained MIPNet: the trainer's safetensors weights and JSON metadata,
//! checked before use. The default GGX model is embedded in the library.

use std::path::{Path, PathBuf};

use safetensors::{Dtype, SafeTensors};

use super::{
    a_inputs, b_inputs, net_outputs, Neighbours, INPUT_ORDER, INPUT_ORDER_V3, INPUT_ORDER_V4,
    MAX_BASES,
};
use crate::brdf::BrdfModel;
use crate::error::{Error, Result};
use crate::material::ALPHA_EPS;
use crate::mip::Filter;

/// Version of the weights format the trainer writes. Version 3: residuals
/// on top of a learned blend of one to four base filters (`base_filters`),
/// whose texels both networks take as input. Version 4 adds `neighbours`
/// (true or false): whether H_A also takes the base texels of the texels
/// around it. Version 5 makes it an object, `{"a": .., "b": ..}`, one flag
/// per network. Older files are read as version 5: version 4 with H_B
/// seeing no neighbours, version 3 with neither network, version 2 (one
/// `base_filter`) as version 3 with that one base.
pub const FORMAT_VERSION: u64 = 5;

/// The input order version 2 files recorded: version 3's for one base.
const INPUT_ORDER_V2: &str = "block texels row-major (top row first, left to right); per texel (nx, ny, a, b, c, h' = 0.01 (h - 0.5)); H_A input = 2x2 block of level k-1, then the base filter's texel of level k; H_B input = 4x4 block of level k-2, then 2x2 block of level k-1, then H_A's estimate of level k, then the base filter's texel of level k";

/// Network normals live on the disk of this radius (docs/mipnet.md).
pub const DISK: f32 = 0.999;

/// Slope of the LeakyReLU between layers.
pub const LEAKY_SLOPE: f32 = 0.01;

/// The LeakyReLU between layers, in place.
pub(crate) fn leaky_relu(values: &mut [f32]) {
    values
        .iter_mut()
        .for_each(|v| *v = if *v < 0.0 { *v * LEAKY_SLOPE } else { *v });
}

const DEFAULT_GGX_WEIGHTS: &[u8] = include_bytes!("../../models/mipnet-ggx.safetensors");
const DEFAULT_GGX_METADATA: &str = include_str!("../../models/mipnet-ggx.json");
const DEFAULT_BECKMANN_WEIGHTS: &[u8] = include_bytes!("../../models/mipnet-beckmann.safetensors");
const DEFAULT_BECKMANN_METADATA: &str = include_str!("../../models/mipnet-beckmann.json");
const DEFAULT_AS_WEIGHTS: &[u8] = include_bytes!("../../models/mipnet-as.safetensors");
const DEFAULT_AS_METADATA: &str = include_str!("../../models/mipnet-as.json");

/// The weights, metadata and name of the model shipped for `brdf`.
fn builtin_files(brdf: BrdfModel) -> (&'static [u8], &'static str, &'static str) {
    match brdf {
        BrdfModel::Ggx => (DEFAULT_GGX_WEIGHTS, DEFAULT_GGX_METADATA, "mipnet-ggx"),
        BrdfModel::Beckmann => (
            DEFAULT_BECKMANN_WEIGHTS,
            DEFAULT_BECKMANN_METADATA,
            "mipnet-beckmann",
        ),
        BrdfModel::AshikhminShirley => (DEFAULT_AS_WEIGHTS, DEFAULT_AS_METADATA, "mipnet-as"),
    }
}

/// One fully connected layer: `y = x W + bias`, `W` stored `[inputs][outputs]`
/// row-major (as burn stores a Linear).
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    pub inputs: usize,
    pub outputs: usize,
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
}

/// A multilayer perceptron with LeakyReLU between its layers and none after the last.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    pub layers: Vec<Layer>,
}

impl Mlp {
    /// The network applied to `x` (length `layers[0].inputs`).
    pub fn forward(&self, x: &[f32]) -> Vec<f32> {
        let mut x = x.to_vec();
        let last = self.layers.len().saturating_sub(1);
        for (i, layer) in self.layers.iter().enumerate() {
            let mut y = layer.bias.clone();
            for (xi, row) in x.iter().zip(layer.weight.chunks_exact(layer.outputs)) {
                for (yo, w) in y.iter_mut().zip(row) {
                    *yo += xi * w;
                }
            }
            if i < last {
                leaky_relu(&mut y);
            }
            x = y;
        }
        x
    }

    /// Multiply-adds of one forward pass.
    pub fn macs(&self) -> u64 {
        self.layers
            .iter()
            .map(|l| (l.inputs * l.outputs) as u64)
            .sum()
    }
}

/// A trained MIPNet: H_A, H_B and what they were trained for.
#[derive(Clone, Debug)]
pub struct Model {
    /// Where it came from: a file path or "built-in".
    pub source: String,
    pub brdf: BrdfModel,
    pub preset: String,
    pub width_a: usize,
    pub width_b: usize,
    /// The analytic filters whose gated blend the networks' residuals sit on.
    pub bases: Vec<Filter>,
    /// Which networks also take the base texels of the texels around the
    /// one they write ([`super::NEIGHBOURS`]).
    pub neighbours: Neighbours,
    pub a: Mlp,
    pub b: Mlp,
    /// The metadata file as written by the trainer.
    pub metadata: serde_json::Value,
}

impl Model {
    /// The name pyramids and reports give this model's method.
    pub fn label(&self) -> String {
        format!("mipnet ({})", self.source)
    }

    /// The model shipped in the library for `brdf`.
    pub fn builtin(brdf: BrdfModel) -> Result<Model> {
        let (weights, metadata, name) = builtin_files(brdf);
        Model::from_bytes(weights, metadata, &format!("built-in {name}"))
    }

    /// The `.safetensors` bytes of the model shipped for `brdf` (what the
    /// trainer loads to evaluate or fine-tune it).
    pub fn builtin_weights(brdf: BrdfModel) -> &'static [u8] {
        builtin_files(brdf).0
    }

    /// Loads `weights` (`.safetensors`) and the metadata beside it
    /// (the same stem with `.json`).
    pub fn load(weights: &Path) -> Result<Model> {
        let metadata_path = weights.with_extension("json");
        let bytes = crate::material::read_input(weights)?;
        let meta = crate::material::read_input(&metadata_path)?;
        let meta = String::from_utf8(meta)
            .map_err(|_| model_error(&metadata_path, "metadata is not UTF-8"))?;
        Model::from_parts(&bytes, &meta, weights, &metadata_path)
    }

    /// A model from the bytes of its safetensors file and the text of its
    /// metadata; `source` names it in errors.
    pub fn from_bytes(weights: &[u8], metadata: &str, source: &str) -> Result<Model> {
        let at = PathBuf::from(source);
        Model::from_parts(weights, metadata, &at, &at.with_extension("json"))
    }

    /// [`Model::from_bytes`], each error naming the file it is about.
    fn from_parts(weights: &[u8], metadata: &str, at: &Path, meta_at: &Path) -> Result<Model> {
        let value: serde_json::Value = serde_json::from_str(metadata)
            .map_err(|e| model_error(meta_at, format!("metadata is not JSON: {e}")))?;
        let meta = Metadata {
            value: &value,
            at: meta_at,
        };
        let version = meta.number("format_version")?;
        let input_order = [INPUT_ORDER_V2, INPUT_ORDER_V3, INPUT_ORDER_V4, INPUT_ORDER]
            .into_iter()
            .zip(2..=FORMAT_VERSION)
            .find(|&(_, v)| v as f64 == version)
            .map(|(order, _)| order)
            .ok_or_else(|| {
                meta.error(format!(
                    "format version {version}, this library reads versions 2 to {FORMAT_VERSION}"
                ))
            })?;
        let v2 = version == 2.0;
        meta.require("model", "mipnet")?;
        meta.require("input_order", input_order)?;
        meta.require("activation", &format!("leaky_relu {LEAKY_SLOPE}"))?;
        meta.require("normal_convention", "gl")?;
        meta.require_number("eps", ALPHA_EPS)?;
        meta.require_number("disk_radius", DISK)?;
        let brdf_name = meta.text("brdf")?;
        let brdf = BrdfModel::from_name(&brdf_name)
            .ok_or_else(|| meta.error(format!("unknown BRDF {brdf_name:?}")))?;
        let (width_a, width_b) = (meta.width("width_a")?, meta.width("width_b")?);
        let bases = meta.bases(v2)?;
        let neighbours = meta.neighbours(version)?;
        let outputs = net_outputs(bases.len());

        let tensors = SafeTensors::deserialize(weights)
            .map_err(|e| model_error(at, format!("not a safetensors file: {e}")))?;
        let k = bases.len();
        let a_shape = [a_inputs(k, neighbours.a), width_a, width_a, outputs];
        let a = read_mlp(&tensors, at, "a", &a_shape)?;
        let b_shape = [
            b_inputs(k, neighbours.b),
            width_b,
            width_b,
            width_b,
            outputs,
        ];
        let b = read_mlp(&tensors, at, "b", &b_shape)?;
        let expected = a.layers.len() * 2 + b.layers.len() * 2;
        if tensors.len() != expected {
            let mut names = tensors.names();
            names.sort();
            return Err(model_error(
                at,
                format!(
                    "{} tensors, expected {expected} for widths {width_a}/{width_b}: {names:?}",
                    tensors.len()
                ),
            ));
        }
        Ok(Model {
            source: at.display().to_string(),
            brdf,
            preset: meta.text("preset")?,
            width_a,
            width_b,
            bases,
            neighbours,
            a,
            b,
            metadata: value,
        })
    }

    /// A model from networks made elsewhere (a converter, a test), checked
    /// against the shapes the format gives `bases`: H_A three layers, H_B
    /// four, hidden widths constant. Each network's input width says whether
    /// it sees its neighbours.
    pub fn from_networks(
        brdf: BrdfModel,
        bases: Vec<Filter>,
        a: Mlp,
        b: Mlp,
        source: &str,
    ) -> Result<Model> {
        let at = Path::new(source);
        if bases.is_empty() || bases.len() > MAX_BASES {
            return Err(model_error(
                at,
                format!("{} base filters, expected 1 to {MAX_BASES}", bases.len()),
            ));
        }
        let outputs = net_outputs(bases.len());
        let shape = |net: &Mlp, name: &str, inputs: usize, layers: usize| -> Result<usize> {
            let width = net.layers.first().map_or(0, |l| l.outputs);
            let mut dims = vec![inputs];
            dims.extend(std::iter::repeat_n(width, layers - 1));
            dims.push(outputs);
            let fits = net.layers.len() == layers
                && net.layers.iter().zip(dims.windows(2)).all(|(l, d)| {
                    (l.inputs, l.outputs) == (d[0], d[1])
                        && l.weight.len() == d[0] * d[1]
                        && l.bias.len() == d[1]
                });
            if fits {
                Ok(width)
            } else {
                Err(model_error(
                    at,
                    format!("{name} does not have the layer sizes {dims:?}"),
                ))
            }
        };
        let k = bases.len();
        let inputs = |net: &Mlp| net.layers.first().map_or(0, |l| l.inputs);
        let neighbours = Neighbours::of_input_widths(k, inputs(&a), inputs(&b));
        let width_a = shape(&a, "H_A", a_inputs(k, neighbours.a), 3)?;
        let width_b = shape(&b, "H_B", b_inputs(k, neighbours.b), 4)?;
        Ok(Model {
            source: source.to_owned(),
            brdf,
            preset: "custom".to_owned(),
            width_a,
            width_b,
            bases,
            neighbours,
            a,
            b,
            metadata: serde_json::Value::Null,
        })
    }

    /// A GGX model over `bases` (hidden widths 16 for H_A, 32 for H_B),
    /// its networks seeing their `neighbours`, with every layer drawn
    /// uniform in +-1/sqrt(fan-in) from `seed`, the output layer included,
    /// so that its gates and deltas vary from texel to texel as a trained
    /// model's do: what tests compare the inference paths on.
    pub fn random(bases: Vec<Filter>, neighbours: Neighbours, seed: u64) -> Result<Model> {
        let step = |s: u64| {
            s.wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407)
        };
        let mut state = step(seed);
        let mut uniform = move || {
            state = step(state);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut mlp = |dims: &[usize]| Mlp {
            layers: dims
                .windows(2)
                .map(|d| {
                    let bound = 1.0 / (d[0] as f32).sqrt();
                    let mut draw = |n| (0..n).map(|_| bound * (2.0 * uniform() - 1.0)).collect();
                    Layer {
                        inputs: d[0],
                        outputs: d[1],
                        weight: draw(d[0] * d[1]),
                        bias: draw(d[1]),
                    }
                })
                .collect(),
        };
        let k = bases.len();
        let a = mlp(&[a_inputs(k, neighbours.a), 16, 16, net_outputs(k)]);
        let b = mlp(&[b_inputs(k, neighbours.b), 32, 32, 32, net_outputs(k)]);
        Model::from_networks(BrdfModel::Ggx, bases, a, b, "random")
    }

    /// The names of the base filters, joined by '+'.
    pub fn bases_label(&self) -> String {
        self.bases
            .iter()
            .map(|f| f.name())
            .collect::<Vec<_>>()
            .join("+")
    }

    /// Multiply-adds per texel of a level k >= 2 (H_A's estimate, then H_B).
    pub fn macs_per_texel(&self) -> u64 {
        self.a.macs() + self.b.macs()
    }
}

fn model_error(at: &Path, reason: impl Into<String>) -> Error {
    Error::Model {
        path: at.to_path_buf(),
        reason: reason.into(),
    }
}

/// Typed reads of a model's JSON metadata, each error naming the file.
struct Metadata<'a> {
    value: &'a serde_json::Value,
    at: &'a Path,
}

impl Metadata<'_> {
    fn error(&self, reason: impl Into<String>) -> Error {
        model_error(self.at, reason)
    }

    fn field(&self, name: &str) -> Result<&serde_json::Value> {
        self.value
            .get(name)
            .ok_or_else(|| self.error(format!("metadata lacks \"{name}\"")))
    }

    fn text(&self, name: &str) -> Result<String> {
        let v = self.field(name)?;
        v.as_str()
            .map(str::to_owned)
            .ok_or_else(|| self.error(format!("metadata \"{name}\" is not a string")))
    }

    fn number(&self, name: &str) -> Result<f64> {
        let v = self.field(name)?;
        v.as_f64()
            .ok_or_else(|| self.error(format!("metadata \"{name}\" is not a number")))
    }

    fn flag(&self, name: &str) -> Result<bool> {
        let v = self.field(name)?;
        v.as_bool()
            .ok_or_else(|| self.error(format!("metadata \"{name}\" is not true or false")))
    }

    /// Which networks see their neighbours in a file of format `version`:
    /// none before version 4, H_A alone by the flag `neighbours` in version
    /// 4, each network by its flag of the object `neighbours` from version 5.
    fn neighbours(&self, version: f64) -> Result<Neighbours> {
        if version < 4.0 {
            return Ok(Neighbours::NONE);
        }
        if version == 4.0 {
            return Ok(Neighbours {
                a: self.flag("neighbours")?,
                b: false,
            });
        }
        let field = self.field("neighbours")?;
        let network = |name: &str| {
            field[name].as_bool().ok_or_else(|| {
                self.error(format!(
                    "metadata \"neighbours\" has no \"{name}\": true or false"
                ))
            })
        };
        Ok(Neighbours {
            a: network("a")?,
            b: network("b")?,
        })
    }

    /// Text field `name` must be `want`.
    fn require(&self, name: &str, want: &str) -> Result<()> {
        let got = self.text(name)?;
        if got == want {
            Ok(())
        } else {
            Err(self.error(format!("metadata \"{name}\" is {got:?}, expected {want:?}")))
        }
    }

    /// Number field `name` must be this library's constant `want`.
    fn require_number(&self, name: &str, want: f32) -> Result<()> {
        let got = self.number(name)?;
        if (got - want as f64).abs() > 1e-6 {
            return Err(self.error(format!(
                "metadata \"{name}\" is {got}, this library uses {want}"
            )));
        }
        Ok(())
    }

    /// A hidden width in 1..=4096.
    fn width(&self, name: &str) -> Result<usize> {
        let w = self.number(name)?;
        if (1.0..=4096.0).contains(&w) && w.fract() == 0.0 {
            Ok(w as usize)
        } else {
            Err(self.error(format!(
                "metadata \"{name}\" = {w} is not a width in 1..=4096"
            )))
        }
    }

    /// The base filters: format 2's one `base_filter`, format 3's list.
    fn bases(&self, v2: bool) -> Result<Vec<Filter>> {
        let names = if v2 {
            vec![self.text("base_filter")?]
        } else {
            self.field("base_filters")?
                .as_array()
                .and_then(|names| {
                    names
                        .iter()
                        .map(|n| n.as_str().map(str::to_owned))
                        .collect()
                })
                .ok_or_else(|| self.error("metadata \"base_filters\" is not a list of names"))?
        };
        let bases = names
            .iter()
            .map(|name| {
                Filter::from_name(name)
                    .ok_or_else(|| self.error(format!("unknown base filter {name:?}")))
            })
            .collect::<Result<Vec<_>>>()?;
        if bases.is_empty() || bases.len() > MAX_BASES {
            return Err(self.error(format!(
                "{} base filters, expected 1 to {MAX_BASES}",
                bases.len()
            )));
        }
        Ok(bases)
    }
}

/// Reads `<net>.layers.<i>.{weight, bias}` for layer sizes `dims`.
fn read_mlp(tensors: &SafeTensors, at: &Path, net: &str, dims: &[usize]) -> Result<Mlp> {
    let read = |name: String, shape: &[usize]| -> Result<Vec<f32>> {
        let t = tensors
            .tensor(&name)
            .map_err(|_| model_error(at, format!("tensor {name} is missing")))?;
        if t.dtype() != Dtype::F32 {
            return Err(model_error(
                at,
                format!("tensor {name} is {:?}, expected F32", t.dtype()),
            ));
        }
        if t.shape() != shape {
            return Err(model_error(
                at,
                format!(
                    "tensor {name} has shape {:?}, expected {shape:?}",
                    t.shape()
                ),
            ));
        }
        let values: Vec<f32> = t
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if values.iter().any(|v| !v.is_finite()) {
            return Err(model_error(at, format!("tensor {name} holds NaN or Inf")));
        }
        Ok(values)
    };
    let layers = dims
        .windows(2)
        .enumerate()
        .map(|(i, d)| {
            Ok(Layer {
                inputs: d[0],
                outputs: d[1],
                weight: read(format!("{net}.layers.{i}.weight"), &[d[0], d[1]])?,
                bias: read(format!("{net}.layers.{i}.bias"), &[d[1]])?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Mlp { layers })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn builtin_parts() -> (serde_json::Value, &'static [u8]) {
        (
            serde_json::from_str(DEFAULT_GGX_METADATA).unwrap(),
            DEFAULT_GGX_WEIGHTS,
        )
    }

    fn reason(result: Result<Model>) -> String {
        match result {
            Err(Error::Model { reason, .. }) => reason,
            other => panic!("expected a model error, got {other:?}"),
        }
    }

    #[test]
    fn builtin_models_load_with_their_widths_and_bases() {
        // GGX and Beckmann are preset wide-a, Ashikhmin-Shirley fast (sdk/models/README.md).
        for (brdf, wa, wb) in [
            (BrdfModel::Ggx, 128, 128),
            (BrdfModel::Beckmann, 128, 128),
            (BrdfModel::AshikhminShirley, 64, 128),
        ] {
            let m = Model::builtin(brdf).unwrap();
            assert_eq!((m.width_a, m.width_b, m.brdf), (wa, wb, brdf));
            assert_eq!(m.bases, [Filter::AlbedoWeighted, Filter::SggxWeighted]);
            assert_eq!(m.a.layers.len(), 3);
            assert_eq!(m.b.layers.len(), 4);
            // Two bases: 12 more inputs per network (96 more with its
            // neighbours) and two gate logits.
            let a_in = if m.neighbours.a { 132 } else { 36 };
            let b_in = if m.neighbours.b { 234 } else { 138 };
            assert_eq!(
                m.macs_per_texel() as usize,
                (a_in * wa + wa * wa + wa * 7) + (b_in * wb + 2 * wb * wb + wb * 7)
            );
        }
    }

    #[test]
    fn mismatched_metadata_is_rejected_with_the_reason() {
        let (meta, weights) = builtin_parts();
        let with = |key: &str, value: serde_json::Value| {
            let mut m = meta.clone();
            m[key] = value;
            Model::from_bytes(weights, &m.to_string(), "test.safetensors")
        };
        assert!(reason(with("format_version", 1.into())).contains("format version 1"));
        assert!(reason(with(
            "base_filters",
            serde_json::json!(["toksvig", "median"])
        ))
        .contains("unknown base filter"));
        assert!(reason(with("input_order", "columns first".into())).contains("input_order"));
        assert!(reason(with("width_b", 64.into()))
            .contains("b.layers.0.weight has shape [138, 128], expected [138, 64]"));
        assert!(reason(with("brdf", "phong".into())).contains("unknown BRDF"));
        assert!(reason(Model::from_bytes(weights, "{", "x")).contains("not JSON"));
        assert!(reason(Model::from_bytes(
            &weights[..1000],
            DEFAULT_GGX_METADATA,
            "x"
        ))
        .contains("not a safetensors file"));
    }

    #[test]
    fn each_format_version_reads_its_own_neighbours_field() {
        // The built-in GGX file is version 3: neither network sees its neighbours.
        let (meta, weights) = builtin_parts();
        let load = |version: u64, order: &str, neighbours: serde_json::Value| {
            let mut m = meta.clone();
            m["format_version"] = version.into();
            m["input_order"] = order.into();
            m["neighbours"] = neighbours;
            Model::from_bytes(weights, &m.to_string(), "test.safetensors")
        };
        assert_eq!(
            Model::builtin(BrdfModel::Ggx).unwrap().neighbours,
            Neighbours::NONE
        );
        let v4 = load(4, INPUT_ORDER_V4, false.into()).unwrap();
        assert_eq!(v4.neighbours, Neighbours::NONE);
        let none = serde_json::json!({"a": false, "b": false});
        assert_eq!(
            load(5, INPUT_ORDER, none).unwrap().neighbours,
            Neighbours::NONE
        );
        // Version 5 wants the object, and a flag the weights do not fit is refused.
        assert!(reason(load(5, INPUT_ORDER, true.into())).contains("has no \"a\""));
        let b = serde_json::json!({"a": false, "b": true});
        assert!(reason(load(5, INPUT_ORDER, b)).contains("expected [234, 128]"));
        assert!(reason(load(4, INPUT_ORDER, false.into())).contains("input_order"));
    }

    #[test]
    fn forward_matches_a_hand_computed_layer() {
        let layer = Layer {
            inputs: 2,
            outputs: 2,
            weight: vec![1.0, 2.0, 3.0, 4.0],
            bias: vec![0.5, -100.0],
        };
        let net = Mlp {
            layers: vec![layer.clone(), layer],
        };
        // First layer: (1, 1) -> (4.5, -94) -> LeakyReLU (4.5, -0.94); second: 4.5*1 - 0.94*3 + 0.5, 4.5*2 - 0.94*4 - 100.
        let y = net.forward(&[1.0, 1.0]);
        assert!(
            (y[0] - 2.18).abs() < 1e-5 && (y[1] + 94.76).abs() < 1e-4,
            "{y:?}"
        );
    }
}
