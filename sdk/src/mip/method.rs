//! The mip methods a user picks by name: the linear filters and MIPNet.

use std::path::Path;
use std::sync::Arc;

use super::{box_occlusion, pyramid_gpu, Filter, Pyramid};
use crate::brdf::BrdfModel;
use crate::error::{Error, Result};
use crate::gpu::Context;
use crate::material::Material;
use crate::mipnet::{self, GpuOptions, Model};

/// A way to build a mip chain.
#[derive(Clone, Debug)]
pub enum Method {
    /// One of the baselines of [`Filter`].
    Filter(Filter),
    /// MIPNet with a trained model.
    MipNet(Arc<Model>),
}

impl Method {
    /// MIPNet's method name.
    pub const MIPNET: &'static str = "mipnet";

    /// Every method name the CLI takes, MIPNet first (the default).
    pub fn names() -> Vec<&'static str> {
        std::iter::once(Method::MIPNET)
            .chain(Filter::ALL.map(|f| f.name()))
            .collect()
    }

    /// The method called `name`; for "mipnet", the model in `model` (a
    /// .safetensors file with its .json beside it) or the built-in one for `brdf`.
    pub fn from_name(name: &str, model: Option<&Path>, brdf: BrdfModel) -> Result<Method> {
        if name == Method::MIPNET {
            let model = match model {
                Some(path) => Model::load(path)?,
                None => Model::builtin(brdf)?,
            };
            return Method::mipnet(Arc::new(model), brdf);
        }
        if let Some(path) = model {
            return Err(Error::InvalidArgument(format!(
                "a model ({}) applies to the mipnet method only, not {name}",
                path.display()
            )));
        }
        Filter::from_name(name).map(Method::Filter).ok_or_else(|| {
            Error::InvalidArgument(format!(
                "unknown mip method {name:?}; methods: {}",
                Method::names().join(", ")
            ))
        })
    }

    /// MIPNet with `model`, which must have been trained for `brdf`.
    pub fn mipnet(model: Arc<Model>, brdf: BrdfModel) -> Result<Method> {
        if model.brdf != brdf {
            return Err(Error::Model {
                path: model.source.clone().into(),
                reason: format!(
                    "trained for the {} BRDF, not {} (pass --brdf {})",
                    model.brdf.name(),
                    brdf.name(),
                    model.brdf.name()
                ),
            });
        }
        Ok(Method::MipNet(model))
    }

    /// The name reports use: the filter's, or "mipnet".
    pub fn name(&self) -> &'static str {
        match self {
            Method::Filter(f) => f.name(),
            Method::MipNet(_) => Method::MIPNET,
        }
    }

    /// The name pyramids give this method: the filter's, or "mipnet (<model>)".
    pub fn label(&self) -> String {
        match self {
            Method::Filter(f) => f.name().to_string(),
            Method::MipNet(model) => model.label(),
        }
    }

    /// The chain of `level0` down to 1x1 on the GPU; `progress(done, total)`
    /// reports tiles of long MIPNet runs.
    pub fn pyramid(
        &self,
        ctx: &Context,
        level0: &Material,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Pyramid> {
        let mut pyramid = match self {
            Method::Filter(f) => pyramid_gpu(ctx, *f, level0),
            Method::MipNet(model) => {
                mipnet::pyramid_gpu(ctx, model, level0, &GpuOptions::default(), progress)
            }
        }?;
        box_occlusion(&mut pyramid.levels);
        Ok(pyramid)
    }
}
