//! A material's build key: a hash of everything its outputs depend on (the
//! input files' contents, the output options, the model and the matmip
//! version), kept in its manifest. Contents are hashed again only for files
//! whose size or modification time changed since the manifest was written.

use std::path::Path;
use std::time::UNIX_EPOCH;

use sha2::{Digest, Sha256};

use matmip::material::FolderMaps;
use matmip::mip::Method;
use matmip::{Error, Result};

/// One input file as the manifest records it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InputFile {
    /// The file name in the material folder.
    pub file: String,
    pub kind: String,
    pub bytes: u64,
    /// Modification time, nanoseconds since the Unix epoch.
    pub mtime_ns: u64,
    pub sha256: String,
}

/// What a previous build left in an output folder's manifest.
#[derive(Default, serde::Deserialize)]
pub struct Previous {
    #[serde(default)]
    pub batch_key: Option<String>,
    #[serde(default)]
    pub inputs: Vec<InputFile>,
    #[serde(default)]
    pub files: Vec<PreviousFile>,
}

#[derive(serde::Deserialize)]
pub struct PreviousFile {
    pub path: String,
}

impl Previous {
    /// The manifest of `dir`, or nothing where there is none or it does not parse.
    pub fn read(dir: &Path) -> Previous {
        std::fs::read(dir.join("manifest.json"))
            .ok()
            .and_then(|bytes| serde_json::from_slice(&bytes).ok())
            .unwrap_or_default()
    }

    /// Whether every file the manifest lists is still in `dir`.
    pub fn files_present(&self, dir: &Path) -> bool {
        !self.files.is_empty()
            && self.files.iter().all(|f| {
                Path::new(&f.path)
                    .file_name()
                    .is_some_and(|name| dir.join(name).is_file())
            })
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The records of the files `maps` chose, the content hashes of unchanged
/// files (same name, size and time) taken from `previous`.
pub fn input_files(maps: &FolderMaps, previous: &[InputFile]) -> Result<Vec<InputFile>> {
    maps.chosen
        .iter()
        .map(|(kind, path, _)| {
            let meta = std::fs::metadata(path).map_err(|e| Error::decode(path, e))?;
            let mtime_ns = meta
                .modified()
                .ok()
                .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_nanos() as u64);
            let file = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let known = previous
                .iter()
                .find(|p| p.file == file && p.bytes == meta.len() && p.mtime_ns == mtime_ns);
            let sha256 = match known {
                Some(p) => p.sha256.clone(),
                None => hex(&Sha256::digest(
                    std::fs::read(path).map_err(|e| Error::decode(path, e))?,
                )),
            };
            Ok(InputFile {
                file,
                kind: kind.name().to_owned(),
                bytes: meta.len(),
                mtime_ns,
                sha256,
            })
        })
        .collect()
}

/// A digest of the model behind `method`: its base filters, widths and
/// every weight (empty for an analytic filter).
pub fn model_digest(method: &Method) -> String {
    let Method::MipNet(model) = method else {
        return String::new();
    };
    let mut hash = Sha256::new();
    hash.update(model.bases_label().as_bytes());
    for layer in model.a.layers.iter().chain(&model.b.layers) {
        hash.update((layer.inputs as u64).to_le_bytes());
        hash.update((layer.outputs as u64).to_le_bytes());
        for v in layer.weight.iter().chain(&layer.bias) {
            hash.update(v.to_le_bytes());
        }
    }
    hex(&hash.finalize())
}

/// The build key of a material with `inputs`, built with `options` (the
/// output options by name) and the model of digest `model`.
pub fn build_key(inputs: &[InputFile], options: &serde_json::Value, model: &str) -> String {
    let contents: Vec<(&str, &str)> = inputs
        .iter()
        .map(|i| (i.kind.as_str(), i.sha256.as_str()))
        .collect();
    let identity = serde_json::json!({
        "matmip": env!("CARGO_PKG_VERSION"),
        "options": options,
        "model": model,
        "inputs": contents,
    });
    hex(&Sha256::digest(identity.to_string().as_bytes()))
}
