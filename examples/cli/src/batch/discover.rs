//! Which material folders a batch covers: every folder under the roots that
//! `matmip mips` would load (at least one recognised map), or the folders of
//! a list file, each with the name its output folder takes.

use std::path::{Component, Path, PathBuf};

use matmip::material::{find_maps, FolderMaps};
use matmip::{Error, Result};

/// One material of the batch.
pub struct Entry {
    /// Its path relative to its root ('/'-separated): the output folder
    /// under `--out`, the shard hash's input and the name in events.
    pub name: String,
    pub dir: PathBuf,
    pub maps: FolderMaps,
}

/// The materials under `roots` and in the list file `list`, sorted by name.
/// Folders whose names start with '.', symbolic links to folders and the
/// output folder `out` are not entered; a material folder's subfolders are
/// not searched. Two materials with one name are an error.
pub fn discover(roots: &[PathBuf], list: Option<&Path>, out: &Path) -> Result<Vec<Entry>> {
    let skip = out.canonicalize().ok();
    let mut entries = vec![];
    for root in roots {
        if !root.is_dir() {
            return Err(if root.exists() {
                Error::NotAFolder { path: root.clone() }
            } else {
                Error::NotFound { path: root.clone() }
            });
        }
        let top = root
            .canonicalize()
            .ok()
            .and_then(|r| r.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_else(|| "material".into());
        walk(root, &mut vec![], &top, skip.as_deref(), &mut entries)?;
    }
    if let Some(list) = list {
        entries.extend(read_list(list)?);
    }
    entries.sort_by(|a, b| a.name.cmp(&b.name));
    if let Some(pair) = entries.windows(2).find(|p| p[0].name == p[1].name) {
        return Err(Error::InvalidArgument(format!(
            "{} and {} would both be written to {}/ under --out",
            pair[0].dir.display(),
            pair[1].dir.display(),
            pair[0].name
        )));
    }
    Ok(entries)
}

/// Adds `dir` (at `path` below its root) if it is a material, else searches
/// its subfolders.
fn walk(
    dir: &Path,
    path: &mut Vec<String>,
    top: &str,
    skip: Option<&Path>,
    entries: &mut Vec<Entry>,
) -> Result<()> {
    if skip.is_some() && dir.canonicalize().ok().as_deref() == skip {
        return Ok(());
    }
    if let Ok(maps) = find_maps(dir) {
        let name = if path.is_empty() {
            top.to_owned()
        } else {
            path.join("/")
        };
        entries.push(Entry {
            name,
            dir: dir.to_path_buf(),
            maps,
        });
        return Ok(());
    }
    let read = std::fs::read_dir(dir).map_err(|e| Error::decode(dir, e))?;
    let mut subfolders: Vec<(String, PathBuf)> = read
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .filter_map(|e| {
            let name = e.file_name().to_str()?.to_owned();
            (!name.starts_with('.')).then(|| (name, e.path()))
        })
        .collect();
    subfolders.sort();
    for (name, sub) in subfolders {
        path.push(name);
        walk(&sub, path, top, skip, entries)?;
        path.pop();
    }
    Ok(())
}

/// The folders of a list file: one per line, relative ones to the list's
/// folder; blank lines and lines starting with '#' are skipped. A folder's
/// name is its path as written, without root or '.' and '..' parts.
fn read_list(list: &Path) -> Result<Vec<Entry>> {
    let text = std::fs::read_to_string(list).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => Error::NotFound { path: list.into() },
        _ => Error::decode(list, e),
    })?;
    let base = list.parent().unwrap_or(Path::new("."));
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|line| {
            let written = Path::new(line);
            let dir = base.join(written);
            let name: Vec<String> = written
                .components()
                .filter_map(|c| match c {
                    Component::Normal(part) => Some(part.to_string_lossy().into_owned()),
                    _ => None,
                })
                .collect();
            if name.is_empty() {
                return Err(Error::InvalidArgument(format!(
                    "{}: {line:?} names no folder",
                    list.display()
                )));
            }
            Ok(Entry {
                name: name.join("/"),
                maps: find_maps(&dir)?,
                dir,
            })
        })
        .collect()
}
