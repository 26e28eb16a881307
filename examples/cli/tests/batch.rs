//! `matmip batch` over a generated library: shards partition it, re-runs
//! skip what is up to date and redo what changed, a corrupt material fails
//! alone, a killed run resumes to the same outputs, and the scheduler's
//! environment variables pick the shard.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::{Duration, Instant};

use common::{matmip, matmip_command, snapshot, stderr};

const PATTERNS: [&str; 6] = ["bricks", "tiles", "weave", "cellular", "rock", "pebbles"];

/// A library of `n` sample materials of `size`^2 in three groups: lib/g<i % 3>/m<i>.
fn library(root: &Path, n: usize, size: u32) -> PathBuf {
    let lib = root.join("lib");
    for i in 0..n {
        let dir = lib.join(format!("g{}", i % 3)).join(format!("m{i:02}"));
        let o = matmip(
            &[
                "sample",
                "--out",
                dir.to_str().unwrap(),
                "--size",
                &size.to_string(),
                "--seed",
                &(i + 1).to_string(),
                "--pattern",
                PATTERNS[i % PATTERNS.len()],
            ],
            &[],
        );
        assert!(o.status.success(), "sample {i}: {}", stderr(&o));
    }
    lib
}

/// The batch arguments of these tests: the CPU backend, quiet.
fn batch_args(lib: &Path, out: &Path, events: &Path, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "batch",
        lib.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--events",
        events.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]
    .map(String::from)
    .to_vec();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn batch(lib: &Path, out: &Path, events: &Path, extra: &[&str]) -> Output {
    matmip(&batch_args(lib, out, events, extra), &[])
}

/// The events of a log, as (event, material) pairs in order.
fn events(path: &Path) -> Vec<(String, String)> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(|l| {
            let e: serde_json::Value = serde_json::from_str(l).expect("a JSON line");
            (
                e["event"].as_str().unwrap().to_owned(),
                e["material"].as_str().unwrap().to_owned(),
            )
        })
        .collect()
}

fn named<'a>(events: &'a [(String, String)], kind: &str) -> Vec<&'a str> {
    events
        .iter()
        .filter(|(e, _)| e == kind)
        .map(|(_, m)| m.as_str())
        .collect()
}

#[test]
fn three_shards_cover_the_library_once_and_reruns_redo_only_what_changed() {
    let tmp = tempfile::tempdir().unwrap();
    let lib = library(tmp.path(), 30, 32);
    let out = tmp.path().join("out");
    let logs: Vec<PathBuf> = (0..3)
        .map(|i| tmp.path().join(format!("shard{i}.jsonl")))
        .collect();
    let run_shards = |extra: &[&str]| {
        let children: Vec<_> = (0..3)
            .map(|i| {
                let shard = format!("{i}/3");
                let mut args = vec!["--filter", "box", "--shard", shard.as_str()];
                args.extend(extra);
                matmip_command(&batch_args(&lib, &out, &logs[i], &args), &[])
                    .spawn()
                    .expect("matmip starts")
            })
            .collect();
        for child in children {
            let o = child.wait_with_output().expect("wait");
            assert!(o.status.success(), "{}", stderr(&o));
        }
    };
    run_shards(&[]);
    let mut built = vec![];
    for log in &logs {
        built.extend(named(&events(log), "done").into_iter().map(String::from));
    }
    let unique: BTreeSet<&String> = built.iter().collect();
    assert_eq!((built.len(), unique.len()), (30, 30), "{built:?}");
    assert!(unique
        .iter()
        .all(|m| out.join(m).join("manifest.json").is_file()));

    let before: Vec<usize> = logs.iter().map(|l| events(l).len()).collect();
    run_shards(&[]);
    for (log, n) in logs.iter().zip(&before) {
        let again = &events(log)[*n..];
        assert!(again.iter().all(|(e, _)| e == "skipped"), "{again:?}");
    }
    let skipped: usize = logs
        .iter()
        .zip(&before)
        .map(|(l, n)| events(l).len() - n)
        .sum();
    assert_eq!(skipped, 30);

    // New content in one input: only that material is rebuilt.
    let changed = lib.join("g1/m04/rock_roughness.png");
    std::fs::copy(lib.join("g1/m10/rock_roughness.png"), &changed).unwrap();
    let before: Vec<usize> = logs.iter().map(|l| events(l).len()).collect();
    run_shards(&[]);
    let mut redone = vec![];
    for (log, n) in logs.iter().zip(&before) {
        redone.extend(
            named(&events(log)[*n..], "done")
                .into_iter()
                .map(String::from),
        );
    }
    assert_eq!(redone, vec!["g1/m04".to_string()]);

    // Another option changes every key.
    let before: Vec<usize> = logs.iter().map(|l| events(l).len()).collect();
    run_shards(&["--png-depth", "16"]);
    let redone: usize = logs
        .iter()
        .zip(&before)
        .map(|(l, n)| named(&events(l)[*n..], "done").len())
        .sum();
    assert_eq!(redone, 30);

    let report = matmip(
        &[
            &["batch-report", "--json"][..],
            &logs.iter().map(|l| l.to_str().unwrap()).collect::<Vec<_>>(),
        ]
        .concat(),
        &[],
    );
    assert!(report.status.success(), "{}", stderr(&report));
    let report: serde_json::Value = serde_json::from_slice(&report.stdout).unwrap();
    assert_eq!(report["materials"], 30);
    let shards = report["shards"].as_object().unwrap();
    assert_eq!(shards.len(), 3);
    let total: u64 = shards.values().map(|s| s["built"].as_u64().unwrap()).sum();
    assert_eq!(total, 30);
}

#[test]
fn a_corrupt_material_fails_alone_with_its_own_exit_code() {
    let tmp = tempfile::tempdir().unwrap();
    let lib = library(tmp.path(), 6, 32);
    std::fs::write(lib.join("g2/m02/weave_normal.png"), b"not a png").unwrap();
    let (out, log) = (tmp.path().join("out"), tmp.path().join("events.jsonl"));
    let o = batch(&lib, &out, &log, &["--filter", "box", "--jobs", "2"]);
    assert_eq!(o.status.code(), Some(16), "{}", stderr(&o));
    let e = events(&log);
    assert_eq!(named(&e, "failed"), vec!["g2/m02"]);
    assert_eq!(named(&e, "done").len(), 5);
    let line = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .find(|l| l.contains("\"failed\""))
        .unwrap()
        .to_owned();
    let failed: serde_json::Value = serde_json::from_str(&line).unwrap();
    assert_eq!(failed["error"]["kind"], "Decode");
    assert_eq!(failed["error"]["exit_code"], 5);
    assert!(failed["error"]["message"]
        .as_str()
        .unwrap()
        .contains("weave_normal.png"));
    assert!(
        !out.join("g2/m02").exists(),
        "a failed material leaves nothing"
    );

    let report = matmip(&["batch-report", log.to_str().unwrap()], &[]);
    let text = String::from_utf8_lossy(&report.stdout);
    assert!(
        text.contains("| g2/m02 | 0/1 | failed | Decode |"),
        "{text}"
    );
}

#[test]
fn a_killed_run_resumes_to_the_outputs_of_an_uninterrupted_one() {
    let tmp = tempfile::tempdir().unwrap();
    let lib = library(tmp.path(), 12, 128);
    let whole = tmp.path().join("whole");
    let o = batch(&lib, &whole, &tmp.path().join("whole.jsonl"), &[]);
    assert!(o.status.success(), "{}", stderr(&o));

    let (out, log) = (tmp.path().join("out"), tmp.path().join("events.jsonl"));
    let mut child = matmip_command(&batch_args(&lib, &out, &log, &[]), &[])
        .spawn()
        .expect("matmip starts");
    let deadline = Instant::now() + Duration::from_secs(300);
    while named(&events(&log), "done").len() < 3 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("SIGKILL");
    child.wait().unwrap();
    let first = events(&log);
    assert!(
        named(&first, "done").len() < 12,
        "the run ended before it was killed"
    );
    let o = batch(&lib, &out, &log, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let resumed = &events(&log)[first.len()..];
    assert_eq!(
        named(resumed, "skipped").len() + named(resumed, "done").len(),
        12
    );
    // Every file the same, the manifests up to the output root they name.
    let strip = |files: BTreeMap<PathBuf, Vec<u8>>, root: &Path| -> BTreeMap<PathBuf, Vec<u8>> {
        let prefix = root.to_str().unwrap().as_bytes().to_vec();
        files
            .into_iter()
            .map(|(p, bytes)| {
                let text = String::from_utf8(bytes.clone());
                let bytes = match text {
                    Ok(t) if p.ends_with("manifest.json") => t
                        .replace(std::str::from_utf8(&prefix).unwrap(), "ROOT")
                        .into_bytes(),
                    _ => bytes,
                };
                (p.strip_prefix(root).unwrap().to_path_buf(), bytes)
            })
            .collect()
    };
    let (a, b) = (strip(snapshot(&whole), &whole), strip(snapshot(&out), &out));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (path, bytes) in &a {
        assert!(bytes == &b[path], "{} differs", path.display());
    }
}

#[test]
fn the_schedulers_environment_picks_the_shard() {
    let tmp = tempfile::tempdir().unwrap();
    let lib = library(tmp.path(), 9, 16);
    let built = |name: &str, extra: &[&str], env: &[(&str, &str)]| -> BTreeSet<String> {
        let log = tmp.path().join(format!("{name}.jsonl"));
        let out = tmp.path().join(name);
        let mut args = vec!["--filter", "box"];
        args.extend(extra);
        let o = matmip(&batch_args(&lib, &out, &log, &args), env);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        named(&events(&log), "done")
            .into_iter()
            .map(String::from)
            .collect()
    };
    let flag = built("flag", &["--shard", "1/3"], &[]);
    let slurm = built(
        "slurm",
        &[],
        &[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ],
    );
    let k8s = built(
        "k8s",
        &["--shard-count", "3"],
        &[("JOB_COMPLETION_INDEX", "1")],
    );
    assert!(!flag.is_empty() && flag.len() < 9, "{flag:?}");
    assert_eq!(slurm, flag);
    assert_eq!(k8s, flag);
    let o = matmip(
        &batch_args(
            &lib,
            &tmp.path().join("bad"),
            &tmp.path().join("bad.jsonl"),
            &[],
        ),
        &[("JOB_COMPLETION_INDEX", "1")],
    );
    assert_eq!(
        o.status.code(),
        Some(12),
        "an index without a count: {}",
        stderr(&o)
    );
}

#[test]
fn no_device_stops_the_whole_run_with_its_own_code() {
    let tmp = tempfile::tempdir().unwrap();
    let lib = library(tmp.path(), 3, 16);
    let missing = tmp.path().join("no-such-icd.json");
    let missing = missing.to_str().unwrap();
    let (out, log) = (tmp.path().join("out"), tmp.path().join("events.jsonl"));
    let mut args = batch_args(&lib, &out, &log, &["--filter", "box"]);
    let at = args.iter().position(|a| a == "cpu").unwrap();
    args[at] = "vulkan".into();
    let o = matmip(
        &args,
        &[("VK_ICD_FILENAMES", missing), ("VK_DRIVER_FILES", missing)],
    );
    assert_eq!(o.status.code(), Some(10), "{}", stderr(&o));
    assert!(events(&log).is_empty(), "{:?}", events(&log));
}
