//! The two glTF containers: GLB (a header, a JSON chunk and a BIN chunk)
//! and `.gltf` (JSON whose buffers and images are files beside it or data
//! URIs), written from a [`Document`] and read into a [`GltfFile`].
//!
//! The JSON is kept as a `serde_json::Value`, not as typed structs, so
//! that whatever matmip does not edit (other extensions, extras, unknown
//! properties) is written back exactly as it was read.

use std::path::{Path, PathBuf};

use base64::Engine;
use serde_json::{json, Value};

use crate::error::{Error, Result};

/// The GLB magic, version and chunk types.
const GLB_MAGIC: &[u8; 4] = b"glTF";
const GLB_VERSION: u32 = 2;
const CHUNK_JSON: &[u8; 4] = b"JSON";
const CHUNK_BIN: &[u8; 4] = b"BIN\0";

/// A glTF document to write: its JSON and the bytes of its buffer 0 (the
/// GLB BIN chunk, or the `.bin` file of a `.gltf`).
pub struct Document {
    pub json: Value,
    pub bin: Vec<u8>,
}

impl Document {
    /// The binary glTF (GLB): header, JSON chunk, BIN chunk (left out when
    /// buffer 0 is empty).
    pub fn to_glb(&self) -> Vec<u8> {
        let mut json = serde_json::to_vec(&self.json).unwrap_or_default();
        pad(&mut json, b' ');
        let mut bin = self.bin.clone();
        pad(&mut bin, 0);
        let mut chunks = vec![(json, CHUNK_JSON)];
        if !bin.is_empty() {
            chunks.push((bin, CHUNK_BIN));
        }
        let total = 12 + chunks.iter().map(|(c, _)| 8 + c.len()).sum::<usize>();
        let mut out = Vec::with_capacity(total);
        out.extend(GLB_MAGIC);
        out.extend(GLB_VERSION.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        for (chunk, kind) in chunks {
            out.extend((chunk.len() as u32).to_le_bytes());
            out.extend(kind);
            out.extend(chunk);
        }
        out
    }

    /// Whether buffer 0 is this document's own `bin` (it has no URI), which
    /// a GLB holds as its BIN chunk and a `.gltf` as a file beside it.
    pub fn has_own_buffer(&self) -> bool {
        self.json
            .pointer("/buffers/0")
            .is_some_and(|b| b.get("uri").is_none())
    }

    /// The JSON of a `.gltf` whose own buffer 0, if it has one, is the file
    /// `bin_uri` beside it.
    pub fn to_gltf(&self, bin_uri: &str) -> Vec<u8> {
        let mut json = self.json.clone();
        if self.has_own_buffer() {
            json["buffers"][0]["uri"] = json!(bin_uri);
        }
        serde_json::to_vec_pretty(&json).unwrap_or_default()
    }
}

/// Pads `bytes` with `fill` to a multiple of 4 bytes, as GLB chunks and
/// buffer views want.
pub(crate) fn pad(bytes: &mut Vec<u8>, fill: u8) {
    while !bytes.len().is_multiple_of(4) {
        bytes.push(fill);
    }
}

/// A buffer being filled, and the views into it.
#[derive(Default)]
pub(crate) struct Buffer {
    pub data: Vec<u8>,
    pub views: Vec<Value>,
}

impl Buffer {
    /// Appends `bytes` (4-byte aligned) as a view of buffer 0, for `target`
    /// if given; its index counts from `first_view`.
    pub fn bytes(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        pad(&mut self.data, 0);
        let mut view =
            json!({"buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len()});
        if let Some(target) = target {
            view["target"] = json!(target);
        }
        self.data.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }

    pub fn floats(&mut self, values: &[f32], target: u32) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.bytes(&bytes, Some(target))
    }

    pub fn indices(&mut self, values: &[u16]) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.bytes(&bytes, Some(34963))
    }
}

/// A glTF file as read: its JSON and every buffer's bytes.
pub struct GltfFile {
    pub path: PathBuf,
    pub json: Value,
    /// The bytes of each buffer, by index.
    pub buffers: Vec<Vec<u8>>,
    /// Whether buffer 0 is the GLB's BIN chunk (it has no URI).
    pub glb_bin: bool,
}

impl GltfFile {
    /// Reads a `.glb` or `.gltf` file and the buffers it names.
    pub fn read(path: &Path) -> Result<GltfFile> {
        let bytes = std::fs::read(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => Error::NotFound { path: path.into() },
            _ => Error::decode(path, e),
        })?;
        let (json, bin) = if bytes.starts_with(GLB_MAGIC) {
            glb_chunks(&bytes).map_err(|why| Error::decode(path, why))?
        } else {
            (bytes.as_slice(), None)
        };
        let json: Value = serde_json::from_slice(json)
            .map_err(|e| Error::decode(path, format!("the glTF JSON: {e}")))?;
        let version = json.pointer("/asset/version").and_then(Value::as_str);
        if !version.is_some_and(|v| v.starts_with("2.")) {
            return Err(Error::decode(
                path,
                format!("asset.version is {version:?}: matmip reads glTF 2.0"),
            ));
        }
        let mut file = GltfFile {
            path: path.into(),
            json,
            buffers: vec![],
            glb_bin: false,
        };
        let buffers = file.array("buffers").to_vec();
        for (i, buffer) in buffers.iter().enumerate() {
            let data = match (buffer.get("uri").and_then(Value::as_str), i, bin) {
                (Some(uri), _, _) => file.uri_bytes(uri)?,
                (None, 0, Some(bin)) => {
                    file.glb_bin = true;
                    bin.to_vec()
                }
                (None, ..) => return Err(file.invalid(format!("buffers[{i}] has no uri"))),
            };
            let length = buffer.get("byteLength").and_then(Value::as_u64);
            if length.is_none_or(|n| n as usize > data.len()) {
                return Err(file.invalid(format!(
                    "buffers[{i}] declares byteLength {length:?} but holds {} bytes",
                    data.len()
                )));
            }
            file.buffers.push(data);
        }
        Ok(file)
    }

    /// The top-level array `name` (empty when absent).
    pub fn array(&self, name: &str) -> &[Value] {
        self.json
            .get(name)
            .and_then(Value::as_array)
            .map_or(&[], Vec::as_slice)
    }

    /// An [`Error::InvalidData`] about this file.
    pub fn invalid(&self, reason: impl std::fmt::Display) -> Error {
        Error::InvalidData {
            path: self.path.clone(),
            reason: reason.to_string(),
        }
    }

    /// The bytes of buffer view `index`.
    pub fn view_bytes(&self, index: usize) -> Result<&[u8]> {
        let view = self
            .array("bufferViews")
            .get(index)
            .ok_or_else(|| self.invalid(format!("bufferViews[{index}] does not exist")))?;
        let field = |name: &str| view.get(name).and_then(Value::as_u64);
        let buffer = field("buffer").and_then(|b| self.buffers.get(b as usize));
        let (offset, length) = (field("byteOffset").unwrap_or(0), field("byteLength"));
        match (buffer, length) {
            (Some(data), Some(length)) => data
                .get(offset as usize..(offset + length) as usize)
                .ok_or_else(|| self.invalid(format!("bufferViews[{index}] runs past its buffer"))),
            _ => Err(self.invalid(format!("bufferViews[{index}] names no buffer or length"))),
        }
    }

    /// The encoded bytes of image `index` (from its buffer view or URI).
    pub fn image_bytes(&self, index: usize) -> Result<Vec<u8>> {
        let image = self
            .array("images")
            .get(index)
            .ok_or_else(|| self.invalid(format!("images[{index}] does not exist")))?;
        match (
            image.get("bufferView").and_then(Value::as_u64),
            image.get("uri").and_then(Value::as_str),
        ) {
            (Some(view), _) => Ok(self.view_bytes(view as usize)?.to_vec()),
            (None, Some(uri)) => self.uri_bytes(uri),
            (None, None) => Err(self.invalid(format!("images[{index}] has no uri or bufferView"))),
        }
    }

    /// The file a relative URI names, beside this file.
    pub fn uri_path(&self, uri: &str) -> PathBuf {
        let folder = self.path.parent().unwrap_or(Path::new("."));
        folder.join(percent_decoded(uri))
    }

    /// The relative path a URI names (its `%xx` escapes decoded).
    pub fn uri_relative_path(uri: &str) -> PathBuf {
        PathBuf::from(percent_decoded(uri))
    }

    /// The bytes a URI holds: a `data:` URI's, or a file's beside this one.
    fn uri_bytes(&self, uri: &str) -> Result<Vec<u8>> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (_, data) = rest
                .split_once(";base64,")
                .ok_or_else(|| self.invalid("a data URI that is not base64"))?;
            return base64::engine::general_purpose::STANDARD
                .decode(data)
                .map_err(|e| self.invalid(format!("a data URI: {e}")));
        }
        if uri.contains("://") {
            return Err(self.invalid(format!(
                "{uri}: matmip reads local files and data URIs only"
            )));
        }
        let path = self.uri_path(uri);
        std::fs::read(&path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => Error::NotFound { path },
            _ => Error::decode(path, e),
        })
    }
}

/// `%xx` escapes of a URI decoded (glTF URIs are RFC 3986).
fn percent_decoded(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match (bytes[i], hex) {
            (b'%', Some(v)) => {
                out.push(v);
                i += 3;
            }
            (b, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The JSON chunk and the BIN chunk (if any) of a GLB file.
fn glb_chunks(bytes: &[u8]) -> std::result::Result<(&[u8], Option<&[u8]>), String> {
    let word = |at: usize| {
        bytes
            .get(at..at + 4)
            .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]) as usize)
    };
    if word(4) != Some(GLB_VERSION as usize) {
        return Err(format!("GLB version {:?}: matmip reads version 2", word(4)));
    }
    let total = word(8).ok_or("a GLB header cut short")?.min(bytes.len());
    let mut chunks = vec![];
    let mut at = 12;
    while at + 8 <= total {
        let length = word(at).ok_or("a GLB chunk header cut short")?;
        let data = bytes
            .get(at + 8..at + 8 + length)
            .ok_or("a GLB chunk runs past the end of the file")?;
        chunks.push((&bytes[at + 4..at + 8], data));
        at += 8 + length;
    }
    match chunks.as_slice() {
        [(kind, json), rest @ ..] if *kind == CHUNK_JSON => Ok((
            json,
            rest.first()
                .filter(|(k, _)| *k == CHUNK_BIN)
                .map(|(_, b)| *b),
        )),
        _ => Err("a GLB file whose first chunk is not JSON".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glb_round_trips_and_data_uris_decode() {
        let document = Document {
            json: json!({"asset": {"version": "2.0"}, "buffers": [{"byteLength": 5}],
                "bufferViews": [{"buffer": 0, "byteOffset": 1, "byteLength": 3}]}),
            bin: vec![1, 2, 3, 4, 5],
        };
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("a.glb");
        std::fs::write(&path, document.to_glb()).expect("write");
        let file = GltfFile::read(&path).expect("read back");
        assert!(file.glb_bin);
        assert_eq!(file.view_bytes(0).expect("view"), &[2, 3, 4]);

        let gltf = dir.path().join("b c.gltf");
        let data = base64::engine::general_purpose::STANDARD.encode([9u8, 8, 7]);
        std::fs::write(dir.path().join("b c.bin"), [0u8, 1, 2, 3]).expect("bin");
        let json = json!({"asset": {"version": "2.0"},
            "buffers": [{"byteLength": 4, "uri": "b%20c.bin"}, {"byteLength": 3, "uri": format!("data:application/octet-stream;base64,{data}")}],
            "images": [{"uri": format!("data:image/png;base64,{data}")}]});
        std::fs::write(&gltf, json.to_string()).expect("gltf");
        let file = GltfFile::read(&gltf).expect("read");
        assert_eq!(file.buffers, vec![vec![0, 1, 2, 3], vec![9, 8, 7]]);
        assert_eq!(file.image_bytes(0).expect("image"), vec![9, 8, 7]);
    }

    #[test]
    fn broken_containers_are_errors_that_name_the_file() {
        let dir = tempfile::tempdir().expect("temp dir");
        let cases: [(&str, &[u8]); 4] = [
            ("cut.glb", b"glTF\x02\0\0\0\xff\0\0\0\x10\0\0\0JSON{}"),
            ("v1.glb", b"glTF\x01\0\0\0\x0c\0\0\0"),
            ("bad.gltf", b"{not json"),
            ("old.gltf", br#"{"asset": {"version": "1.0"}}"#),
        ];
        for (name, bytes) in cases {
            let path = dir.path().join(name);
            std::fs::write(&path, bytes).expect("write");
            let error = GltfFile::read(&path).err().expect("an error");
            assert!(error.to_string().contains(name), "{name}: {error}");
        }
        let missing = dir.path().join("buffer.gltf");
        let json =
            json!({"asset": {"version": "2.0"}, "buffers": [{"byteLength": 4, "uri": "gone.bin"}]});
        std::fs::write(&missing, json.to_string()).expect("write");
        let error = GltfFile::read(&missing).err().expect("an error");
        assert!(error.to_string().contains("gone.bin"), "{error}");
    }
}
