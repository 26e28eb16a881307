//! A training set from the texture packs of Cube 2 and Red Eclipse (the
//! Debian packages cube2-data and redeclipse-data, docs/training.md),
//! built on the user's machine: the packs' `*.cfg` files list texture sets
//! (`texture 0|c` color, `n` normal, `s` specular, `z` height); each set
//! with a normal map becomes a material folder of renamed links that
//! `matmip::material::load_folder` reads: color, DirectX-convention
//! normals, height, and the specular map as gloss, so roughness is derived
//! as r = 1 - specular (labelled "derived" in the index). Sets are split
//! into training and validation by pack (author), so variants that share a
//! normal map stay on one side.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// One texture set of a pack.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TextureSet {
    pub pack: String,
    pub name: String,
    pub color: Option<PathBuf>,
    pub normal: PathBuf,
    pub specular: Option<PathBuf>,
    pub height: Option<PathBuf>,
}

/// The index the tool writes beside the material folders.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Index {
    /// How roughness was obtained.
    pub roughness: String,
    pub normal_convention: String,
    pub validation_packs: Vec<String>,
    pub materials: Vec<IndexEntry>,
}

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct IndexEntry {
    pub folder: PathBuf,
    pub pack: String,
    pub split: String,
    pub set: TextureSet,
    /// The set's licence, as its source states it.
    #[serde(default)]
    pub licence: Option<String>,
}

/// The texture sets listed in one cfg file's text; paths are relative to
/// `data_root` (the folder the packs' paths start from).
pub fn parse_cfg(text: &str, data_root: &Path) -> Vec<TextureSet> {
    let mut sets = vec![];
    let mut current: Option<BTreeMap<String, PathBuf>> = None;
    let flush = |slots: Option<BTreeMap<String, PathBuf>>, sets: &mut Vec<TextureSet>| {
        let Some(slots) = slots else { return };
        let Some(normal) = slots.get("n").cloned() else {
            return;
        };
        let rel = normal
            .strip_prefix(data_root)
            .unwrap_or(&normal)
            .to_path_buf();
        let pack = rel
            .components()
            .next()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .unwrap_or_default();
        let name = slots
            .get("0")
            .or(slots.get("c"))
            .unwrap_or(&normal)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        sets.push(TextureSet {
            pack,
            name,
            color: slots.get("0").or(slots.get("c")).cloned(),
            normal,
            specular: slots.get("s").cloned(),
            height: slots.get("z").cloned(),
        });
    };
    for line in text.lines() {
        let line = line.split("//").next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        match words.next() {
            Some("setshader") => flush(current.take(), &mut sets),
            Some("texture") => {
                let (Some(slot), Some(path)) = (words.next(), words.next()) else {
                    continue;
                };
                // Paths may carry loader options such as "<dds>" in front.
                let path = path.trim_matches('"');
                let path = path.rsplit('>').next().unwrap_or(path);
                if slot == "0" || slot == "c" {
                    flush(current.take(), &mut sets);
                }
                current
                    .get_or_insert_with(BTreeMap::new)
                    .insert(slot.to_string(), data_root.join(path));
            }
            _ => {}
        }
    }
    flush(current, &mut sets);
    sets
}

/// Every texture set with a normal map in the cfg files under `data_root`
/// whose files exist; duplicates (the same maps listed twice) dropped.
pub fn scan(data_root: &Path) -> Vec<TextureSet> {
    let mut cfgs = vec![];
    let mut stack = vec![data_root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "cfg") {
                cfgs.push(p);
            }
        }
    }
    cfgs.sort();
    let mut seen = BTreeSet::new();
    let mut out = vec![];
    for cfg in cfgs {
        let Ok(text) = std::fs::read_to_string(&cfg) else {
            continue;
        };
        for set in parse_cfg(&text, data_root) {
            let files = [
                Some(&set.normal),
                set.color.as_ref(),
                set.specular.as_ref(),
                set.height.as_ref(),
            ];
            let readable = |p: &PathBuf| {
                p.extension()
                    .is_some_and(|x| x == "png" || x == "jpg" || x == "jpeg")
                    && p.is_file()
            };
            if files.iter().flatten().all(|p| readable(p))
                && seen.insert((
                    set.color.clone(),
                    set.normal.clone(),
                    set.specular.clone(),
                    set.height.clone(),
                ))
            {
                out.push(set);
            }
        }
    }
    out
}

/// Every `every`-th pack (sorted by name, starting with the second) is a validation pack.
pub fn validation_packs(sets: &[TextureSet], every: usize) -> Vec<String> {
    let packs: BTreeSet<&str> = sets.iter().map(|s| s.pack.as_str()).collect();
    packs
        .into_iter()
        .enumerate()
        .filter(|(i, _)| i % every.max(1) == 1)
        .map(|(_, p)| p.to_string())
        .collect()
}

/// The file a data set's folder lists its materials in.
pub const INDEX_FILE: &str = "index.json";

/// The index of the data set in `dir`.
pub fn read_index(dir: &Path) -> Result<Index, String> {
    let path = dir.join(INDEX_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Makes one folder per set under `out` (links named as matmip reads them)
/// and writes `out/index.json`.
pub fn build(sets: &[TextureSet], out: &Path, every: usize) -> std::io::Result<Index> {
    let validation = validation_packs(sets, every);
    let mut materials = vec![];
    for (i, set) in sets.iter().enumerate() {
        let folder = out.join(&set.pack).join(format!("{:04}-{}", i, set.name));
        std::fs::create_dir_all(&folder)?;
        let link = |src: &Path, kind: &str| -> std::io::Result<()> {
            let ext = src
                .extension()
                .map(|e| e.to_string_lossy().into_owned())
                .unwrap_or_default();
            let dst = folder.join(format!("{}_{kind}.{ext}", set.name));
            let _ = std::fs::remove_file(&dst);
            std::os::unix::fs::symlink(src, dst)
        };
        link(&set.normal, "NormalDX")?;
        if let Some(c) = &set.color {
            link(c, "basecolor")?;
        }
        if let Some(s) = &set.specular {
            link(s, "gloss")?;
        }
        if let Some(h) = &set.height {
            link(h, "height")?;
        }
        let split = if validation.contains(&set.pack) {
            "validation"
        } else {
            "train"
        };
        let licence = Some(
            "as the Debian package's copyright file states for this pack (mostly CC-BY-SA 3.0)"
                .to_string(),
        );
        materials.push(IndexEntry {
            folder,
            pack: set.pack.clone(),
            split: split.to_string(),
            set: set.clone(),
            licence,
        });
    }
    let index = Index {
        roughness: "derived: r = 1 - specular level (the packs have no roughness maps); 0.5 where a set has no specular map".into(),
        normal_convention: "dx (the packs' normal maps measure as DirectX against white-is-high heights)".into(),
        validation_packs: validation,
        materials,
    };
    std::fs::write(
        out.join(INDEX_FILE),
        serde_json::to_string_pretty(&index).unwrap_or_default(),
    )?;
    Ok(index)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cfg_sets_split_at_color_slots_and_shaders() {
        let text = "setshader bumpspecmapparallaxworld\n\ntexture 0 \"wicked/a.jpg\" 0 0 0 0.5\ntexture n \"wicked/an.jpg\"\ntexture s \"wicked/as.jpg\"\ntexture z \"wicked/az.jpg\"\ntexture 0 \"wicked/b.jpg\" // same normal\ntexture n \"wicked/an.jpg\"\nsetshader stdworld\ntexture 0 \"wicked/plain.jpg\"\n\ttexture 0 <dds>gk/p/x_cc.png 0 0 0 .5\n\ttexture n <dds>gk/p/x_nm.png\n";
        let sets = parse_cfg(text, Path::new("/d"));
        assert_eq!(sets.len(), 3, "{sets:?}");
        assert_eq!(sets[0].pack, "wicked");
        assert_eq!(
            sets[0].specular.as_deref(),
            Some(Path::new("/d/wicked/as.jpg"))
        );
        assert_eq!(
            (sets[1].name.as_str(), sets[1].normal.as_path()),
            ("b", Path::new("/d/wicked/an.jpg"))
        );
        assert_eq!(
            (sets[2].pack.as_str(), sets[2].normal.as_path()),
            ("gk", Path::new("/d/gk/p/x_nm.png"))
        );
        assert_eq!(validation_packs(&sets, 2), vec!["wicked".to_string()]);
    }
}
