//! Helpers shared by the CLI's test files.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `matmip` binary with the validation layer on and a test cache.
pub fn matmip<S: AsRef<OsStr>>(args: &[S], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_matmip"));
    cmd.args(args).env("MATMIP_VALIDATION", "1").env(
        "XDG_CACHE_HOME",
        std::env::temp_dir().join("matmip-test-cache"),
    );
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("the matmip binary runs")
}

/// The bundled sample material.
pub fn sample_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/bricks")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
