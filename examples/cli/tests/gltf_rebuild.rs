//! `matmip gltf IN --out OUT`: an exporter-like glTF (level 0 as PNG, made
//! by `matmip gltf --material ... --png`) rebuilt with every level in UASTC
//! KTX2 and KHR_materials_anisotropy, from GLB and from .gltf with external
//! and data-URI images; what matmip does not edit passes through; shared
//! textures are rebuilt once; the Khronos validator and three.js in
//! Chromium check the outputs.

mod common;

use std::path::{Path, PathBuf};

use base64::Engine;
use common::{matmip, png_header_only, sample_dir, script, stderr};
use serde_json::{json, Value};

/// Runs `matmip` and returns its JSON summary.
fn run_json(args: &[&str]) -> Value {
    let mut args = args.to_vec();
    args.extend(["--json", "--backend", "cpu", "--uastc-level", "fastest"]);
    let o = matmip(&args, &[]);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).expect("JSON summary")
}

/// Validator and browser check on `files`, both clean.
fn checked_by_validator_and_three(files: &[&Path]) -> String {
    let o = script("gltf-validate", files);
    let report = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{report}{}", stderr(&o));
    assert_eq!(
        report.matches("0 errors, 0 warnings").count(),
        files.len(),
        "{report}"
    );
    let o = script("browser-check", files);
    let report = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{report}{}", stderr(&o));
    report
}

/// The JSON of a GLB.
fn glb_json(path: &Path) -> Value {
    let bytes = std::fs::read(path).expect("the GLB");
    let length = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&bytes[20..20 + length]).expect("JSON chunk")
}

/// An exporter-like input: the bundled bricks and a procedural rock on two
/// planes, level 0 as PNG (`.glb` or `.gltf` + `.bin` by `out`'s name).
fn exported(out: &Path, rock: &Path) {
    let sample = sample_dir();
    let args = [
        "gltf",
        "--material",
        sample.to_str().unwrap(),
        "--material",
        rock.to_str().unwrap(),
        "--png",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    let o = matmip(&args, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
}

fn rock(dir: &Path) -> PathBuf {
    let rock = dir.join("rock");
    let o = matmip(
        &[
            "sample",
            "--pattern",
            "rock",
            "--size",
            "128",
            "--out",
            rock.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    rock
}

#[test]
fn a_glb_s_materials_are_rebuilt_with_every_level_and_anisotropy() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (input, output) = (tmp.path().join("in.glb"), tmp.path().join("out.glb"));
    // The rock has ambient occlusion: its plane packs it into the
    // metallicRoughness R (glTF's ORM), which the rebuild must keep packed.
    let rock = rock(tmp.path());
    std::fs::copy(rock.join("rock_height.png"), rock.join("rock_ao.png")).expect("an AO map");
    exported(&input, &rock);
    let summary = run_json(&[
        "gltf",
        input.to_str().unwrap(),
        "--out",
        output.to_str().unwrap(),
    ]);
    assert_eq!(summary["rebuilt"], 2, "{summary}");
    let materials = summary["materials"].as_array().expect("materials");
    assert_eq!(materials[0]["levels"], 9, "bricks 384x256");
    assert_eq!(materials[1]["levels"], 8, "rock 128x128");
    for m in materials {
        assert_eq!(m["wrap"], json!(["repeat", "repeat"]));
        assert_eq!(
            m["textures"],
            json!([
                "anisotropyTexture",
                "baseColorTexture",
                "metallicRoughnessTexture",
                "normalTexture"
            ])
        );
    }
    let json = glb_json(&output);
    let before = glb_json(&input);
    // Meshes, accessors and the original images pass through; 8 textures are new.
    for key in ["meshes", "nodes", "accessors", "scenes"] {
        assert_eq!(json[key], before[key], "{key}");
    }
    assert_eq!(json["textures"].as_array().map(Vec::len), Some(6 + 8));
    assert_eq!(json["extensionsRequired"], json!(["KHR_texture_basisu"]));
    let m = &json["materials"][1];
    assert_eq!(
        m["extensions"]["KHR_materials_anisotropy"]["anisotropyStrength"],
        1.0
    );
    let input_orm = &before["materials"][1]["pbrMetallicRoughness"]["metallicRoughnessTexture"];
    assert_eq!(
        before["materials"][1]["occlusionTexture"]["index"],
        input_orm["index"]
    );
    let orm = &m["pbrMetallicRoughness"]["metallicRoughnessTexture"]["index"];
    assert_eq!(
        &m["occlusionTexture"]["index"], orm,
        "occlusion stays packed in the new ORM"
    );
    let report = checked_by_validator_and_three(&[&output]);
    assert_eq!(
        report
            .matches(r#""levels":9,"generateMipmaps":false"#)
            .count(),
        5,
        "{report}"
    );
    assert_eq!(
        report
            .matches(r#""levels":8,"generateMipmaps":false"#)
            .count(),
        6, // the rock's aoMap too
        "{report}"
    );
}

#[test]
fn a_gltf_with_its_files_and_data_uris_keeps_what_matmip_does_not_edit() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let src = tmp.path().join("src");
    std::fs::create_dir(&src).expect("src");
    let input = src.join("scene.gltf");
    exported(&input, &rock(tmp.path()));
    let mut doc: Value = serde_json::from_slice(&std::fs::read(&input).expect("gltf")).unwrap();
    let bin = std::fs::read(src.join("scene.bin")).expect("bin");
    let view_bytes = |doc: &Value, image: usize| {
        let view =
            &doc["bufferViews"][doc["images"][image]["bufferView"].as_u64().unwrap() as usize];
        let offset = view["byteOffset"].as_u64().unwrap_or(0) as usize;
        bin[offset..offset + view["byteLength"].as_u64().unwrap() as usize].to_vec()
    };
    // Image 0 (bricks' base color) as a file beside it, image 1 (its normal) as a data URI.
    std::fs::write(src.join("bricks color.png"), view_bytes(&doc, 0)).expect("png");
    let data = base64::engine::general_purpose::STANDARD.encode(view_bytes(&doc, 1));
    doc["images"][0] = json!({"uri": "bricks%20color.png"});
    doc["images"][1] = json!({"uri": format!("data:image/png;base64,{data}")});
    // What matmip must keep: an extension it does not know, extras.
    doc["extensionsUsed"] = json!(["EXT_matmip_test"]);
    doc["materials"][1]["extensions"] = json!({"EXT_matmip_test": {"kept": [1, 2]}});
    doc["materials"][1]["extras"] = json!({"note": "kept"});
    doc["asset"]["extras"] = json!({"pipeline": "kept"});
    // A third material sharing the bricks' textures, on a third plane.
    let mut shared = doc["materials"][0].clone();
    shared["name"] = json!("bricks again");
    doc["materials"].as_array_mut().unwrap().push(shared);
    let mut mesh = doc["meshes"][0].clone();
    mesh["primitives"][0]["material"] = json!(2);
    doc["meshes"].as_array_mut().unwrap().push(mesh);
    doc["nodes"]
        .as_array_mut()
        .unwrap()
        .push(json!({"mesh": 2, "translation": [2.2, 0, 0]}));
    doc["scenes"][0]["nodes"] = json!([0, 1, 2]);
    std::fs::write(&input, serde_json::to_vec(&doc).unwrap()).expect("edited gltf");

    let out = tmp.path().join("out");
    std::fs::create_dir(&out).expect("out");
    let output = out.join("scene.gltf");
    let summary = run_json(&[
        "gltf",
        input.to_str().unwrap(),
        "--out",
        output.to_str().unwrap(),
        "--fallback-png",
    ]);
    assert_eq!(summary["rebuilt"], 3, "{summary}");
    let third = &summary["materials"][2];
    assert_eq!(
        third["shared"],
        json!([
            "anisotropyTexture",
            "baseColorTexture",
            "metallicRoughnessTexture",
            "normalTexture"
        ])
    );
    // Its own files are copied beside the output; ours go in a new buffer 0.
    let copied: Vec<&str> = summary["copied"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert_eq!(copied, ["scene.bin", "bricks%20color.png"]);
    assert!(out.join("scene.bin").exists() && out.join("bricks color.png").exists());
    let json: Value = serde_json::from_slice(&std::fs::read(&output).expect("output")).unwrap();
    assert_eq!(
        json["buffers"][1], doc["buffers"][0],
        "the input's buffer, one index up"
    );
    assert_eq!(json["buffers"][0]["uri"], "scene-mips.bin");
    assert_eq!(
        json["materials"][1]["extensions"]["EXT_matmip_test"],
        json!({"kept": [1, 2]})
    );
    assert_eq!(json["materials"][1]["extras"], json!({"note": "kept"}));
    assert_eq!(json["asset"]["extras"], json!({"pipeline": "kept"}));
    assert_eq!(json["images"][1], doc["images"][1]);
    assert_eq!(
        json["textures"].as_array().map(Vec::len),
        Some(6 + 8),
        "shared textures once"
    );
    assert!(
        json["extensionsRequired"].is_null(),
        "optional with PNG fallbacks"
    );
    let third = &json["materials"][2];
    assert_eq!(
        third["normalTexture"],
        json["materials"][0]["normalTexture"]
    );
    checked_by_validator_and_three(&[&output]);
}

#[test]
fn materials_matmip_cannot_rebuild_pass_through_or_fail_clearly() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let input = tmp.path().join("in.gltf");
    exported(&input, &rock(tmp.path()));
    let mut doc: Value = serde_json::from_slice(&std::fs::read(&input).expect("gltf")).unwrap();
    // Material 1's normal map is moved by a transform its metallicRoughness does not share.
    doc["extensionsUsed"] = json!(["KHR_texture_transform"]);
    doc["materials"][1]["normalTexture"]["extensions"] =
        json!({"KHR_texture_transform": {"scale": [2.0, 2.0]}});
    std::fs::write(&input, serde_json::to_vec(&doc).unwrap()).expect("edited");
    let output = tmp.path().join("out.gltf");
    let summary = run_json(&[
        "gltf",
        input.to_str().unwrap(),
        "--out",
        output.to_str().unwrap(),
    ]);
    assert_eq!(summary["rebuilt"], 1);
    let notices = summary["materials"][1]["notices"].to_string();
    assert!(
        notices.contains("different texture coordinates"),
        "{notices}"
    );
    let json: Value = serde_json::from_slice(&std::fs::read(&output).expect("output")).unwrap();
    assert_eq!(json["materials"][1], doc["materials"][1], "passed through");

    // A metallicRoughness image of another size than the normal map: an error naming the file.
    let small = image::RgbImage::from_pixel(8, 8, image::Rgb([0, 128, 0]));
    let mut png = std::io::Cursor::new(vec![]);
    small
        .write_to(&mut png, image::ImageFormat::Png)
        .expect("png");
    let mr = doc["materials"][0]["pbrMetallicRoughness"]["metallicRoughnessTexture"]["index"]
        .as_u64()
        .unwrap() as usize;
    let image = doc["textures"][mr]["source"].as_u64().unwrap() as usize;
    let bad = tmp.path().join("bad.gltf");
    let refused = tmp.path().join("refused.glb");
    // The input with `png` as the metallicRoughness image fails with `code`,
    // its message naming the file and `size`, and writes nothing.
    let mut refuses = |png: Vec<u8>, code: i32, size: &str| {
        let data = base64::engine::general_purpose::STANDARD.encode(png);
        doc["images"][image] = json!({"uri": format!("data:image/png;base64,{data}")});
        std::fs::write(&bad, serde_json::to_vec(&doc).unwrap()).expect("bad");
        let (input, out) = (bad.to_str().unwrap(), refused.to_str().unwrap());
        let o = matmip(&["gltf", input, "--out", out, "--backend", "cpu"], &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(code), "{err}");
        assert!(err.contains("bad.gltf") && err.contains(size), "{err}");
        assert!(!refused.exists());
    };
    refuses(png.into_inner(), 6, "8x8");
    // A header that declares more than matmip takes: refused before decoding.
    refuses(png_header_only(20000, 16), 8, "20000x16");
    let o = matmip(
        &[
            "gltf",
            tmp.path().join("none.glb").to_str().unwrap(),
            "--out",
            refused.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
}
