//! Helpers shared by the CLI's test files (each test file uses some of them).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `matmip` binary with `args` and `env`, the validation layer on and a test cache.
pub fn matmip_command<S: AsRef<OsStr>>(args: &[S], env: &[(&str, &str)]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_matmip"));
    cmd.args(args).env("MATMIP_VALIDATION", "1").env(
        "XDG_CACHE_HOME",
        std::env::temp_dir().join("matmip-test-cache"),
    );
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd
}

/// Runs the `matmip` binary (see [`matmip_command`]) to its end.
pub fn matmip<S: AsRef<OsStr>>(args: &[S], env: &[(&str, &str)]) -> Output {
    matmip_command(args, env)
        .output()
        .expect("the matmip binary runs")
}

/// The bundled sample material.
pub fn sample_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/bricks")
}

/// A copy of the bundled sample in a temp folder.
pub fn sample_copy() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().expect("temp dir");
    for entry in std::fs::read_dir(sample_dir()).expect("sample exists") {
        let p = entry.expect("entry").path();
        std::fs::copy(&p, tmp.path().join(p.file_name().unwrap())).expect("copy");
    }
    tmp
}

/// A PNG holding only a header that claims `width x height`.
pub fn png_header_only(width: u32, height: u32) -> Vec<u8> {
    fn crc32(data: &[u8]) -> u32 {
        let mut crc = 0xffff_ffffu32;
        for &b in data {
            crc ^= b as u32;
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xedb8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }
    let mut chunk = b"IHDR".to_vec();
    chunk.extend(width.to_be_bytes());
    chunk.extend(height.to_be_bytes());
    chunk.extend([8, 0, 0, 0, 0]); // 8-bit grey, no interlace
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(13u32.to_be_bytes());
    png.extend(&chunk);
    png.extend(crc32(&chunk).to_be_bytes());
    for tag in [b"IDAT", b"IEND"] {
        png.extend(0u32.to_be_bytes());
        png.extend(tag);
        png.extend(crc32(tag).to_be_bytes());
    }
    png
}

/// Runs `scripts/<script>` on `files`.
pub fn script(script: &str, files: &[&Path]) -> Output {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scripts")
        .join(script);
    Command::new(path)
        .args(files)
        .output()
        .unwrap_or_else(|e| panic!("scripts/{script} runs: {e}"))
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file of `dir` (recursively, hidden ones included) with its bytes.
pub fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    for entry in std::fs::read_dir(dir).expect("readable folder") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            files.extend(snapshot(&path));
        } else {
            files.insert(path.clone(), std::fs::read(&path).expect("readable file"));
        }
    }
    files
}
