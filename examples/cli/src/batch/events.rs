//! The batch's event log: one JSON object per line, appended (`--events
//! FILE`), each line written with one call so that shards may share a file.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

use matmip::{Error, Result};

/// An open event log (or none).
pub struct Events {
    file: Option<Mutex<(File, PathBuf)>>,
}

/// Seconds since the Unix epoch.
pub fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

impl Events {
    /// Appends to `path` (made if missing); no log for `None`.
    pub fn open(path: Option<&Path>) -> Result<Events> {
        let file = path
            .map(|p| {
                std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(p)
                    .map(|f| Mutex::new((f, p.to_path_buf())))
                    .map_err(|e| Error::output(p, e))
            })
            .transpose()?;
        Ok(Events { file })
    }

    /// Appends `event` with its `time`.
    pub fn write(&self, mut event: serde_json::Value) -> Result<()> {
        let Some(file) = &self.file else {
            return Ok(());
        };
        event["time"] = now().into();
        let mut line = event.to_string();
        line.push('\n');
        let mut guard = file.lock().unwrap_or_else(|e| e.into_inner());
        let (f, path) = &mut *guard;
        f.write_all(line.as_bytes())
            .map_err(|e| Error::output(path.as_path(), e))
    }
}
