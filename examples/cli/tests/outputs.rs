//! Outputs are all-or-nothing: a failed, full-disk or killed run never
//! damages the previous output, stale temporaries are cleaned by the next
//! run, arguments are checked before any work, and paths need not be UTF-8.

mod common;

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{matmip, sample_dir, snapshot, stderr};

fn temporaries(dir: &Path) -> Vec<PathBuf> {
    snapshot(dir)
        .into_keys()
        .filter(|p| p.to_string_lossy().contains(".matmip-"))
        .collect()
}

fn mips(material: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<OsString> = vec!["mips".into(), material.into(), "--out".into(), out.into()];
    args.extend(extra.iter().map(OsString::from));
    args.push("--quiet".into());
    matmip(&args, &[])
}

#[cfg(unix)]
#[test]
fn paths_need_not_be_utf8() {
    use std::os::unix::ffi::OsStringExt;
    let tmp = tempfile::tempdir().expect("temp dir");
    let material = tmp.path().join(OsString::from_vec(b"m\xff".to_vec()));
    std::fs::create_dir(&material).expect("folder");
    for entry in std::fs::read_dir(sample_dir()).expect("sample") {
        let p = entry.expect("entry").path();
        std::fs::copy(&p, material.join(p.file_name().expect("name"))).expect("copy");
    }
    let out = tmp.path().join(OsString::from_vec(b"out\xfe".to_vec()));
    let o = mips(&material, &out, &["--filter", "box", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).expect("manifest"))
            .expect("manifest is JSON");
    assert!(
        manifest["source"]
            .as_str()
            .is_some_and(|s| s.ends_with("m\u{fffd}")),
        "{}",
        manifest["source"]
    );
    let files = manifest["files"].as_array().expect("files").len();
    let levels = manifest["levels"].as_array().expect("levels").len();
    assert_eq!(files, levels * 8, "every level of every map");
    serde_json::from_slice::<serde_json::Value>(&o.stdout).expect("--json prints JSON");
}

#[test]
fn arguments_are_checked_before_any_work() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("morph");
    let s = sample_dir();
    // A morph of the sample with itself, with `extra` options.
    let morph = |extra: &[&str]| {
        let mut args: Vec<OsString> = vec!["morph".into(), s.clone().into(), s.clone().into()];
        args.extend(["--out".into(), out.clone().into()]);
        args.extend(extra.iter().map(OsString::from));
        matmip(&args, &[])
    };
    let o = morph(&["--steps", "0,NaN,1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("NaN"), "{}", stderr(&o));
    assert!(
        !out.exists(),
        "nothing is written before the arguments are checked"
    );
    let missing_map = tmp.path().join("missing.png");
    let o = morph(&["--alpha-map", missing_map.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("missing.png"), "{}", stderr(&o));
    assert!(!out.exists());
    let missing_model = tmp.path().join("none.safetensors");
    let o = mips(&s, &out, &["--model", missing_model.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(!out.exists());
}

/// A tmpfs mounted for the life of the value (needs root; `None` elsewhere).
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(dir: &Path, bytes: u64) -> Option<SmallDisk> {
        std::fs::create_dir_all(dir).ok()?;
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={bytes}")])
            .arg("tmpfs")
            .arg(dir)
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| SmallDisk(dir.to_path_buf()))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_leaves_the_previous_output_whole() {
    let tmp = tempfile::tempdir().expect("temp dir");
    // How much one run writes, measured on the ordinary disk.
    let probe = tmp.path().join("probe");
    assert!(mips(&sample_dir(), &probe, &["--filter", "box"])
        .status
        .success());
    let size: u64 = snapshot(&probe).values().map(|b| b.len() as u64).sum();
    let Some(disk) = SmallDisk::mount(&tmp.path().join("disk"), size * 3 / 2 + (64 << 10)) else {
        eprintln!("skipped: cannot mount a tmpfs here (needs root)");
        return;
    };
    let out = disk.0.join("mips");
    assert!(mips(&sample_dir(), &out, &["--filter", "box"])
        .status
        .success());
    let before = snapshot(&out);
    // A second set does not fit beside the first: the run must fail whole.
    let o = mips(&sample_dir(), &out, &["--filter", "toksvig"]);
    assert_eq!(o.status.code(), Some(9), "{}", stderr(&o));
    assert!(stderr(&o).contains("mips"), "{}", stderr(&o));
    assert_eq!(snapshot(&out), before, "the previous output changed");
    drop(disk);
}

#[test]
fn a_killed_run_leaves_the_previous_output_and_the_next_run_cleans_up() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let material = tmp.path().join("rock");
    let o = matmip(
        &[
            "sample",
            "--pattern",
            "rock",
            "--size",
            "1024x1024",
            "--out",
            material.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = tmp.path().join("mips");
    assert!(mips(&material, &out, &["--filter", "box"]).status.success());
    let before = snapshot(&out);
    let mut child = Command::new(env!("CARGO_BIN_EXE_matmip"))
        .args([
            "mips",
            material.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--filter", "toksvig", "--quiet"])
        .env(
            "XDG_CACHE_HOME",
            std::env::temp_dir().join("matmip-test-cache"),
        )
        .spawn()
        .expect("matmip starts");
    // Kill it as soon as it has staged files, i.e. in the middle of writing.
    let deadline = Instant::now() + Duration::from_secs(120);
    while temporaries(&out).is_empty() && Instant::now() < deadline {
        if child.try_wait().expect("wait").is_some() {
            panic!("the run finished before it could be killed");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("kill");
    child.wait().expect("reaped");
    let after: BTreeMap<_, _> = snapshot(&out)
        .into_iter()
        .filter(|(p, _)| !p.to_string_lossy().contains(".matmip-"))
        .collect();
    assert_eq!(after, before, "the killed run changed the previous output");
    assert!(mips(&material, &out, &["--filter", "toksvig"])
        .status
        .success());
    assert!(temporaries(&out).is_empty(), "stale temporaries were left");
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).expect("manifest"))
            .expect("JSON");
    assert_eq!(manifest["filter"], "toksvig");
}
