//! Mip methods named on the command line (`--filter`, `--filters`, `--model`).

use std::path::Path;

use matmip::brdf::BrdfModel;
use matmip::mip::Method;
use matmip::{Context, Error, Material, Result};

/// The methods `eval` and `render` compare unless told: box, the
/// analytic filters engines ship, matmip's albedo-weighted filter and MIPNet.
pub const COMPARED_BY_DEFAULT: &str = "box,toksvig,lean,sggx-linear,albedo-weighted,mipnet";

/// Checks a method name for clap.
pub fn parse_method_name(name: &str) -> Result<String, String> {
    let names = Method::names();
    if names.contains(&name) {
        Ok(name.to_string())
    } else {
        Err(format!(
            "unknown filter {name:?}; filters: {}",
            names.join(", ")
        ))
    }
}

/// The methods called `names`; "mipnet" runs `model` or the built-in model
/// for `brdf`. A model with no "mipnet" among the names is an error (it
/// would be ignored).
pub fn methods(names: &[String], model: Option<&Path>, brdf: BrdfModel) -> Result<Vec<Method>> {
    if let (Some(path), false) = (model, names.iter().any(|n| n == Method::MIPNET)) {
        return Err(Error::InvalidArgument(format!(
            "a model ({}) applies to the mipnet method, which --filters does not name",
            path.display()
        )));
    }
    names
        .iter()
        .map(|n| Method::from_name(n, model.filter(|_| n == Method::MIPNET), brdf))
        .collect()
}

/// Each method's chain of `material` on the GPU.
pub fn pyramids(
    ctx: &Context,
    methods: &[Method],
    material: &Material,
) -> Result<Vec<Vec<Material>>> {
    methods
        .iter()
        .map(|m| m.pyramid(ctx, material, &mut |_, _| {}).map(|p| p.levels))
        .collect()
}
