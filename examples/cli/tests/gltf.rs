//! `matmip gltf`: the bundled sample on a plane, as GLB and as .gltf with a
//! .bin beside it. Each file is read back (its JSON, its KTX2 textures),
//! checked by the Khronos glTF-Validator (`scripts/gltf-validate`, node) and
//! loaded by three.js in headless Chromium (`scripts/browser-check`); both
//! checks must also fail on a broken copy.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{matmip, sample_dir, script, stderr};

fn gltf(out: &Path, extra: &[&str]) {
    let sample = sample_dir();
    let mut args = vec!["gltf", "--material", sample.to_str().unwrap()];
    args.extend(["--out", out.to_str().unwrap(), "--backend", "cpu"]);
    args.extend_from_slice(extra);
    let o = matmip(&args, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The JSON chunk of a GLB.
fn glb_json(bytes: &[u8]) -> serde_json::Value {
    assert_eq!(&bytes[0..4], b"glTF");
    let length = json_length(bytes);
    assert_eq!(&bytes[16..20], b"JSON");
    serde_json::from_slice(&bytes[20..20 + length]).expect("JSON chunk")
}

#[test]
fn a_material_on_a_plane_with_every_level_and_anisotropy() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (glb, text) = (
        tmp.path().join("bricks.glb"),
        tmp.path().join("bricks.gltf"),
    );
    gltf(&glb, &[]);
    gltf(&text, &["--filter", "box", "--zstd", "--fallback-png"]);
    assert!(tmp.path().join("bricks.bin").exists());
    let bytes = std::fs::read(&glb).expect("the GLB");
    let json = glb_json(&bytes);
    let material = &json["materials"][0];
    assert_eq!(
        material["extensions"]["KHR_materials_anisotropy"]["anisotropyStrength"],
        1.0
    );
    assert_eq!(json["extensionsRequired"][0], "KHR_texture_basisu");
    let bin_start = 20 + json_length(&bytes) + 8;
    for (i, image) in json["images"]
        .as_array()
        .expect("images")
        .iter()
        .enumerate()
    {
        assert_eq!(image["mimeType"], "image/ktx2");
        let view = &json["bufferViews"][image["bufferView"].as_u64().unwrap() as usize];
        let offset = bin_start + view["byteOffset"].as_u64().unwrap() as usize;
        let length = view["byteLength"].as_u64().unwrap() as usize;
        let reader = ktx2::Reader::new(&bytes[offset..offset + length]).expect("KTX2");
        let header = reader.header();
        assert_eq!(
            (header.pixel_width, header.level_count),
            (384, 9),
            "image {i}"
        );
        assert_eq!(
            reader.basic_dfd().and_then(|d| d.color_model),
            Some(ktx2::ColorModel::UASTC)
        );
    }
    let fallback: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&text).expect("the .gltf")).expect("JSON");
    assert!(
        fallback["extensionsRequired"].is_null(),
        "optional with a fallback"
    );
    for (i, texture) in fallback["textures"]
        .as_array()
        .expect("textures")
        .iter()
        .enumerate()
    {
        let png = texture["source"].as_u64().expect("a core source") as usize;
        assert_eq!(
            fallback["images"][png]["mimeType"], "image/png",
            "texture {i}"
        );
        let ktx2 = texture["extensions"]["KHR_texture_basisu"]["source"].as_u64();
        assert_eq!(
            fallback["images"][ktx2.unwrap() as usize]["mimeType"],
            "image/ktx2"
        );
    }
    let o = script("gltf-validate", &[&glb, &text]);
    let report = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{report}{}", stderr(&o));
    assert!(report.contains("0 errors, 0 warnings"), "{report}");
    let o = script("browser-check", &[&glb, &text]);
    let report = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{report}{}", stderr(&o));
    assert_eq!(
        report
            .matches(r#""levels":9,"generateMipmaps":false"#)
            .count(),
        10,
        "{report}"
    );

    // Without KHR_texture_basisu three.js takes the PNG fallback and makes
    // its own mips: the browser check must fail.
    let mut png_only = fallback.clone();
    for texture in png_only["textures"].as_array_mut().expect("textures") {
        texture
            .as_object_mut()
            .expect("texture")
            .remove("extensions");
    }
    let png_file = tmp.path().join("png-only.gltf");
    std::fs::write(&png_file, serde_json::to_vec(&png_only).unwrap()).unwrap();
    let o = script("browser-check", &[&png_file]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(stderr(&o).contains("runtime mips true"), "{}", stderr(&o));

    // A broken copy must fail: POSITION without its required bounds.
    let mut broken: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&text).expect("the .gltf")).expect("JSON");
    broken["accessors"][0]
        .as_object_mut()
        .expect("accessor")
        .remove("min");
    let bad = tmp.path().join("broken.gltf");
    std::fs::write(&bad, serde_json::to_vec(&broken).unwrap()).unwrap();
    let o = script("gltf-validate", &[&bad]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

/// Bytes of a GLB's JSON chunk.
fn json_length(glb: &[u8]) -> usize {
    u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize
}

#[test]
fn bad_gltf_arguments_are_refused_before_any_work() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let sample = sample_dir();
    for (out, extra, code) in [
        ("plane.obj", vec![], 12),
        ("plane.glb", vec!["--repeats", "0"], 12),
        ("plane.glb", vec!["--filter", "nope"], 2),
    ] {
        let out = tmp.path().join(out);
        let mut args = vec!["gltf", "--material", sample.to_str().unwrap(), "--out"];
        args.push(out.to_str().unwrap());
        args.extend(extra);
        let o = matmip(&args, &[]);
        assert_eq!(o.status.code(), Some(code), "{args:?}: {}", stderr(&o));
        assert!(!out.exists());
    }
}

/// three.js's frames of the bundled sample's plane with box and with MIPNet
/// mips, against matmip's supersampled ground truth of the same view
/// (`scripts/browser-flip`): MIPNet's frame is the closer by FLIP.
#[test]
fn in_the_browser_mipnet_mips_come_closer_to_the_ground_truth_than_box() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scripts/browser-flip");
    let o = Command::new(path)
        .arg(sample_dir())
        .args(["--filters", "box,mipnet", "--json"])
        .env("MATMIP", env!("CARGO_BIN_EXE_matmip"))
        .output()
        .expect("scripts/browser-flip runs");
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let flip = |i: usize| report["frames"][i]["flip"].as_f64().expect("a FLIP");
    let (boxed, mipnet, runtime) = (flip(0), flip(1), flip(2));
    assert!(mipnet < boxed, "MIPNet {mipnet} against box {boxed}");
    // Every frame is a view of the material: far from a blank or wrong image.
    for f in [boxed, mipnet, runtime] {
        assert!(f > 0.0 && f < 0.5, "{report}");
    }
}
