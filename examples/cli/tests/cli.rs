//! The `matmip` binary end to end: the happy path on the bundled sample and
//! every kind of bad input, each with its exit code, a message naming the
//! file, and no output left behind.

mod common;

use std::path::Path;

use common::{matmip, png_header_only, sample_copy, sample_dir, stderr};

/// Runs `mips` on the bundled sample into `out` with `extra` arguments.
fn sample_mips(out: &Path, extra: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let (material, out) = (sample_dir(), out.to_str().unwrap().to_string());
    let mut args = vec!["mips", material.to_str().unwrap(), "--out", &out];
    args.extend_from_slice(extra);
    matmip(&args, env)
}

/// Runs `mips` on `material` into a fresh folder and checks the failure:
/// exit `code`, `needle` in the message, no output folder created.
fn fails_with(material: &Path, code: i32, needle: &str) {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("out");
    let o = matmip(
        &[
            "mips",
            material.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "stderr: {err}");
    assert!(err.contains(needle), "expected {needle:?} in: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "an output folder was left behind");
}

#[test]
fn mips_of_the_bundled_sample() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("mips");
    let o = sample_mips(&out, &["--json"], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON summary");
    let levels = summary["levels"].as_array().expect("levels");
    // 384x256 -> ... -> 3x2 -> 1x1: nine levels.
    assert_eq!(levels.len(), 9);
    assert_eq!(levels[7]["width"], 3);
    assert_eq!(summary["material"]["normal_convention"], "Gl");
    assert_eq!(summary["material"]["convention_source"], "height map");
    assert_eq!(summary["filter"], "mipnet", "MIPNet is the default");
    assert_eq!(summary["model"]["width_b"], 128);
    for k in 0..9 {
        for map in matmip::material::LevelMap::ALL {
            let f = out.join(format!("{map}_mip{k}.png"));
            assert!(f.exists(), "{} missing", f.display());
        }
    }
    let mip1 = image::open(out.join("normal_mip1.png")).expect("readable PNG");
    assert_eq!((mip1.width(), mip1.height()), (192, 128));
    assert_eq!(mip1.color(), image::ColorType::Rgb16);
    assert_eq!(
        image::open(out.join("tensor_mip3.png"))
            .expect("tensor PNG")
            .color(),
        image::ColorType::Rgb16
    );
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).expect("manifest"))
            .expect("JSON");
    assert_eq!(
        manifest["files"].as_array().map(|f| f.len()),
        Some(9 * matmip::material::LevelMap::ALL.len())
    );
    assert_eq!(
        manifest["maps"].as_array().map(|m| m.len()),
        Some(matmip::material::LevelMap::ALL.len())
    );
    // No temporary files remain.
    assert!(std::fs::read_dir(&out).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .starts_with('.')));
}

#[test]
fn exr_output_holds_linear_floats() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("exr");
    let o = sample_mips(&out, &["--format", "exr", "--quiet"], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let image = exr::prelude::read_first_flat_layer_from_file(out.join("normal_mip2.exr"))
        .expect("EXR reads back");
    assert_eq!((image.layer_data.size.0, image.layer_data.size.1), (96, 64));
    let channels = &image.layer_data.channel_data.list;
    assert_eq!(channels.len(), 3);
    // Normals are stored as vectors: some components are negative.
    assert!(channels
        .iter()
        .any(|c| c.sample_data.values_as_f32().any(|v| v < -0.05)));
}

#[test]
fn every_command_has_help() {
    for args in [
        vec!["--help"],
        vec!["mips", "--help"],
        vec!["info", "--help"],
        vec!["sample", "--help"],
        vec!["warpgrid", "--help"],
        vec!["morph", "--help"],
        vec!["amplify", "--help"],
    ] {
        let o = matmip(&args, &[]);
        assert!(o.status.success());
        assert!(String::from_utf8_lossy(&o.stdout).contains("Usage"));
    }
}

#[test]
fn info_names_the_device() {
    let o = matmip(&["info", "--json"], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert!(info["device"]["name"]
        .as_str()
        .is_some_and(|n| !n.is_empty()));
    // Auto takes the CPU backend exactly when the chosen device is a CPU.
    let expected = if info["device"]["kind"] == "cpu" {
        "cpu"
    } else {
        "vulkan"
    };
    assert_eq!(info["auto_backend"], expected, "{info}");
    assert!(info["device"]["max_storage_buffer_range"]
        .as_u64()
        .is_some_and(|r| r > 0));
}

#[test]
fn nonexistent_folder() {
    fails_with(
        Path::new("/nonexistent/material"),
        3,
        "/nonexistent/material: no such file or folder",
    );
}

#[test]
fn folder_without_maps() {
    let tmp = tempfile::tempdir().expect("temp dir");
    std::fs::write(tmp.path().join("readme.txt"), "not a map").unwrap();
    std::fs::write(tmp.path().join("preview.png"), "not a map either").unwrap();
    fails_with(tmp.path(), 4, "no recognisable material maps");
}

#[test]
fn truncated_png() {
    let tmp = sample_copy();
    let f = tmp.path().join("bricks_basecolor.png");
    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(&f, &bytes[..bytes.len() / 3]).unwrap();
    fails_with(tmp.path(), 5, "bricks_basecolor.png: cannot decode");
}

#[test]
fn corrupt_png_header() {
    let tmp = sample_copy();
    std::fs::write(
        tmp.path().join("bricks_roughness.png"),
        b"\x89PNG\r\n\x1a\ngarbage garbage garbage",
    )
    .unwrap();
    fails_with(tmp.path(), 5, "bricks_roughness.png: cannot decode");
}

#[test]
fn exr_with_nan() {
    let tmp = sample_copy();
    std::fs::remove_file(tmp.path().join("bricks_height.png")).unwrap();
    let f = tmp.path().join("bricks_height.exr");
    exr::prelude::write_rgb_file(&f, 384, 256, |x, y| {
        if (x, y) == (5, 7) {
            (f32::NAN, 0.0, 0.0)
        } else {
            (0.5f32, 0.5, 0.5)
        }
    })
    .unwrap();
    fails_with(
        tmp.path(),
        6,
        "bricks_height.exr: non-finite value NaN at texel (5, 7)",
    );
}

#[test]
fn exr_with_infinity() {
    let tmp = sample_copy();
    let f = tmp.path().join("bricks_metallic.exr");
    std::fs::remove_file(tmp.path().join("bricks_metallic.png")).unwrap();
    exr::prelude::write_rgb_file(&f, 384, 256, |x, _| {
        if x == 0 {
            (f32::INFINITY, 0.0, 0.0)
        } else {
            (0.0f32, 0.0, 0.0)
        }
    })
    .unwrap();
    fails_with(tmp.path(), 6, "bricks_metallic.exr: non-finite value inf");
}

#[test]
fn maps_of_different_sizes() {
    let tmp = sample_copy();
    image::RgbImage::new(100, 80)
        .save(tmp.path().join("bricks_basecolor.png"))
        .unwrap();
    fails_with(
        tmp.path(),
        7,
        "bricks_basecolor.png: size 100x80 differs from",
    );
}

#[test]
fn too_large_a_map() {
    let tmp = tempfile::tempdir().expect("temp dir");
    std::fs::write(
        tmp.path().join("huge_height.png"),
        png_header_only(20000, 16),
    )
    .unwrap();
    fails_with(
        tmp.path(),
        8,
        "huge_height.png: size 20000x16 is outside the supported range 1..=16384",
    );
}

#[test]
fn zero_sized_map() {
    let tmp = tempfile::tempdir().expect("temp dir");
    std::fs::write(tmp.path().join("empty_height.png"), png_header_only(0, 0)).unwrap();
    // The PNG decoder itself rejects a zero-sized header as invalid.
    fails_with(tmp.path(), 5, "empty_height.png: cannot decode");
}

#[test]
fn unwritable_output_folder() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let blocker = tmp.path().join("a-file");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("mips");
    let o = sample_mips(&out, &[], &[]);
    assert_eq!(o.status.code(), Some(9), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("a-file is not a folder"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn no_vulkan_device() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let missing = tmp.path().join("no-such-icd.json");
    let missing = missing.to_str().unwrap();
    let no_driver = [("VK_ICD_FILENAMES", missing), ("VK_DRIVER_FILES", missing)];
    let run = |backend: &str, out: &std::path::Path| {
        sample_mips(out, &["--backend", backend], &no_driver)
    };
    // Vulkan asked for: exit 10, nothing written.
    let out = tmp.path().join("vulkan");
    let o = run("vulkan", &out);
    assert_eq!(o.status.code(), Some(10), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("no usable Vulkan device"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    // Auto: the CPU backend builds the chain.
    let out = tmp.path().join("auto");
    let o = run("auto", &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("on CPU backend"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(out.join("manifest.json").is_file());
}

#[test]
fn unknown_device_selector() {
    let o = matmip(&["info"], &[("MATMIP_DEVICE", "no-such-gpu")]);
    assert_eq!(o.status.code(), Some(10));
    assert!(
        stderr(&o).contains("MATMIP_DEVICE=no-such-gpu matches no device"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn eval_writes_the_report_and_figures() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (json, images) = (tmp.path().join("eval.json"), tmp.path().join("figures"));
    let o = matmip(
        &[
            "eval",
            sample_dir().to_str().unwrap(),
            sample_dir().to_str().unwrap(),
            "--filters",
            "box,toksvig,sggx-linear,mipnet",
            "--json",
            json.to_str().unwrap(),
            "--images",
            images.to_str().unwrap(),
            "--quiet",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("JSON report")).expect("valid JSON");
    assert_eq!(report["brdf"], "ggx");
    let filters = &report["materials"][0]["filters"];
    // Who wins: the filter of lowest mean FLIP, named per material and counted over both.
    let names = ["box", "toksvig", "sggx-linear", "mipnet"];
    let lowest = names
        .into_iter()
        .min_by(|a, b| {
            filters[*a]["flip"]
                .as_f64()
                .unwrap()
                .total_cmp(&filters[*b]["flip"].as_f64().unwrap())
        })
        .unwrap();
    assert_eq!(report["materials"][0]["best"], lowest);
    assert_eq!(report["lowest_flip_count"][lowest], 2);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains(&format!("lowest FLIP on bricks: {lowest}"))
            && text.contains("all 2 materials"),
        "{text}"
    );
    for f in ["box", "toksvig", "sggx-linear", "mipnet"] {
        let levels = filters[f]["levels"].as_array().expect("levels");
        assert_eq!(levels.len(), 5);
        let flip = filters[f]["flip"].as_f64().expect("flip");
        assert!(flip > 0.0 && flip < 1.0, "{f}: FLIP {flip}");
        assert!(report["mean"][f]["mse"].as_f64().is_some());
    }
    for k in 1..=5 {
        assert!(images.join(format!("bricks_level{k}.png")).exists());
    }
    let plot = image::open(images.join("bricks_flip.png")).expect("plot PNG");
    assert_eq!((plot.width(), plot.height()), (720, 480));
}

#[test]
fn unusable_model_files() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let weights = tmp.path().join("broken.safetensors");
    std::fs::write(&weights, b"not a model").unwrap();
    let out = tmp.path().join("out");
    let run = || sample_mips(&out, &["--model", weights.to_str().unwrap()], &[]);
    // The metadata beside the weights is missing: not found.
    let o = run();
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("broken.json"), "{}", stderr(&o));
    // Metadata present, weights corrupt: a model error naming the file.
    let meta = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../sdk/models/mipnet-ggx.json"
    ))
    .unwrap();
    std::fs::write(tmp.path().join("broken.json"), meta).unwrap();
    let o = run();
    assert_eq!(o.status.code(), Some(13), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("broken.safetensors") && stderr(&o).contains("not a safetensors file"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "no output for a failed run");
    // A model for another BRDF than asked for.
    let ggx = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../sdk/models/mipnet-ggx.safetensors"
    );
    let o = sample_mips(&out, &["--model", ggx, "--brdf", "beckmann"], &[]);
    assert_eq!(o.status.code(), Some(13), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("trained for the ggx BRDF, not beckmann"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn eval_rejects_unknown_filters() {
    let o = matmip(
        &[
            "eval",
            sample_dir().to_str().unwrap(),
            "--filters",
            "box,blur",
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown filter \"blur\""),
        "{}",
        stderr(&o)
    );
}

#[test]
fn eval_runs_a_model_file_beside_the_analytic_filters() {
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../sdk/models/mipnet-ggx.safetensors"
    );
    let eval = |filters: &str| {
        matmip(
            &[
                "eval",
                sample_dir().to_str().unwrap(),
                "--filters",
                filters,
                "--model",
                model,
                "--quiet",
            ],
            &[],
        )
    };
    let o = eval("box,mipnet");
    assert!(o.status.success(), "{}", stderr(&o));
    // A model that no named method would run is refused, not ignored.
    let o = eval("box,toksvig");
    assert_eq!(o.status.code(), Some(12), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("mipnet-ggx.safetensors") && stderr(&o).contains("--filters"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn render_writes_images_and_a_report() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("render");
    let o = matmip(
        &[
            "render",
            sample_dir().to_str().unwrap(),
            "--filters",
            "box,lean",
            "--out",
            out.to_str().unwrap(),
            "--size",
            "96x54",
            "--spp-side",
            "4",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("render.json")).expect("render.json"))
            .expect("JSON");
    assert_eq!(report["truth_rays_per_pixel"], 16);
    assert_eq!(report["lights"].as_array().map(|l| l.len()), Some(9));
    for f in ["box", "lean"] {
        let flip = report["filters"][f]["flip"].as_f64().expect("flip");
        assert!(flip > 0.0 && flip < 1.0, "{f}: {flip}");
    }
    assert!(report["convergence"]["flip"]
        .as_f64()
        .is_some_and(|c| c < report["filters"]["box"]["flip"].as_f64().unwrap()));
    let sheet = image::open(out.join("light0.png")).expect("side-by-side PNG");
    assert!(sheet.width() > 3 * 96);
}

/// Writes a procedural sample of `pattern` into `dir`.
fn sample_of(dir: &Path, pattern: &str, seed: &str) {
    let o = matmip(
        &[
            "sample",
            "--out",
            dir.to_str().unwrap(),
            "--pattern",
            pattern,
            "--size",
            "96",
            "--seed",
            seed,
        ],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn warpgrid_and_morph_write_the_grid_every_ratio_and_the_contact_sheet() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    sample_of(&a, "tiles", "1");
    sample_of(&b, "bricks", "2");
    let grid = tmp.path().join("pair.grid");
    let o = matmip(
        &[
            "warpgrid",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--out",
            grid.to_str().unwrap(),
            "--n",
            "17",
            "--debug-images",
            tmp.path().join("dbg").to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("contour points")
            && grid.exists()
            && tmp.path().join("dbg/contours-a.png").exists()
    );
    let out = tmp.path().join("morph");
    let o = matmip(
        &[
            "morph",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--grid",
            grid.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--steps",
            "0,0.5,1",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for step in ["alpha-0.00", "alpha-0.50", "alpha-1.00"] {
        for map in ["basecolor", "normal", "roughness", "metallic", "height"] {
            assert!(
                out.join(step).join(format!("morph_{map}.png")).exists(),
                "{step} {map}"
            );
        }
    }
    assert!(out.join("contact-sheet.png").exists());
}

#[test]
fn morph_errors_name_the_material_or_the_grid_file() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (flat, b) = (tmp.path().join("flat"), tmp.path().join("b"));
    sample_of(&b, "bricks", "2");
    std::fs::create_dir(&flat).unwrap();
    image::GrayImage::from_pixel(32, 32, image::Luma([128]))
        .save(flat.join("flat_height.png"))
        .unwrap();
    let out = tmp.path().join("out");
    let o = matmip(
        &[
            "morph",
            flat.to_str().unwrap(),
            b.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(14), "{err}");
    assert!(
        err.contains("flat") && err.contains("no contour") && err.contains("--channels"),
        "{err}"
    );
    let bad = tmp.path().join("bad.grid");
    std::fs::write(&bad, "9\n0 0\n").unwrap();
    let o = matmip(
        &[
            "morph",
            b.to_str().unwrap(),
            b.to_str().unwrap(),
            "--grid",
            bad.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(15), "{err}");
    assert!(err.contains("bad.grid") && err.contains("nodes"), "{err}");
    assert!(!out.exists(), "an output folder was left behind");
}

#[test]
fn ktx2_output_holds_each_map_s_chain_with_its_vulkan_format() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("ktx2");
    let o = sample_mips(
        &out,
        &["--filter", "box", "--format", "ktx2", "--zstd"],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for (map, vk_format) in [
        ("basecolor", 43),
        ("normal", 97),
        ("tensor", 97),
        ("roughness", 70),
        ("metallic", 9),
        ("height", 70),
        ("anisotropy", 37),
        ("anisotropy-roughness", 70),
    ] {
        let bytes =
            std::fs::read(out.join(format!("{map}.ktx2"))).unwrap_or_else(|e| panic!("{map}: {e}"));
        let reader = ktx2::Reader::new(&bytes[..]).unwrap_or_else(|e| panic!("{map}: {e:?}"));
        let header = reader.header();
        assert_eq!(header.format.map(|f| f.value()), Some(vk_format), "{map}");
        assert_eq!(
            (header.pixel_width, header.pixel_height, header.level_count),
            (384, 256, 9),
            "{map}"
        );
        assert_eq!(
            header.supercompression_scheme,
            Some(ktx2::SupercompressionScheme::Zstandard),
            "{map}"
        );
    }
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).expect("manifest"))
            .expect("JSON");
    assert_eq!(manifest["format"], "ktx2");
    assert_eq!(manifest["supercompression"], "zstd");
    let o = sample_mips(&tmp.path().join("png"), &["--zstd"], &[]);
    assert_eq!(
        o.status.code(),
        Some(12),
        "--zstd without ktx2: {}",
        stderr(&o)
    );
    let o = sample_mips(&tmp.path().join("png"), &["--uastc"], &[]);
    assert_eq!(
        o.status.code(),
        Some(12),
        "--uastc without ktx2: {}",
        stderr(&o)
    );
}

/// `--uastc`: every map's KTX2 holds UASTC blocks of its own 9 levels
/// (VK_FORMAT_UNDEFINED, the UASTC colour model, 16-byte 4x4 blocks), as
/// KHR_texture_basisu asks; the SDK's tests decode them.
#[test]
fn uastc_ktx2_output_holds_every_level_as_uastc_blocks() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("uastc");
    let o = sample_mips(
        &out,
        &["--filter", "box", "--format", "ktx2", "--uastc"],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for map in ["basecolor", "normal", "roughness", "anisotropy"] {
        let bytes = std::fs::read(out.join(format!("{map}.ktx2"))).expect("a KTX2 file");
        let reader = ktx2::Reader::new(&bytes[..]).unwrap_or_else(|e| panic!("{map}: {e:?}"));
        let header = reader.header();
        assert_eq!(header.format, None, "{map}");
        assert_eq!(header.level_count, 9, "{map}");
        let dfd = reader.basic_dfd().expect("basic DFD");
        assert_eq!(dfd.color_model, Some(ktx2::ColorModel::UASTC), "{map}");
        let srgb = dfd.transfer_function == Some(ktx2::TransferFunction::SRGB);
        assert_eq!(srgb, map == "basecolor", "{map}");
        for (k, level) in reader.levels().enumerate() {
            let (w, h) = ((384u32 >> k).max(1), (256u32 >> k).max(1));
            let blocks = w.div_ceil(4) * h.div_ceil(4);
            assert_eq!(level.data.len(), blocks as usize * 16, "{map} level {k}");
        }
    }
}

#[test]
fn a_texel_budget_refuses_larger_maps_before_decoding() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("out");
    // The sample is 384x256 = 98 304 texels.
    let o = sample_mips(&out, &["--max-texels", "98303"], &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(8), "{err}");
    assert!(
        err.contains("98304 texels, more than the 98303 allowed"),
        "{err}"
    );
    assert!(!out.exists(), "an output folder was left behind");
    let o = sample_mips(&out, &["--max-texels", "98304", "--filter", "box"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// Exit 11, "the input exceeds a device limit": the perspective renderer
/// binds a whole pyramid, so a material whose pyramid needs more than the
/// device's maxStorageBufferRange is refused with the limit named (on
/// lavapipe's 128 MiB: a 2 600^2 material). Skipped where that side would
/// exceed 4 096.
#[test]
fn a_material_beyond_a_device_limit_gives_11() {
    let info = matmip(&["info", "--json"], &[]);
    assert!(info.status.success(), "{}", stderr(&info));
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).expect("JSON");
    let range = info["device"]["max_storage_buffer_range"]
        .as_f64()
        .expect("the limit");
    // 16 bytes per texel of every plane; a pyramid holds 4/3 of level 0.
    let side = ((range / 16.0 * 0.75).sqrt() as u32 + 40).next_multiple_of(8);
    if side > 4096 {
        eprintln!("skipped: maxStorageBufferRange {range} needs a {side}^2 material");
        return;
    }
    let tmp = tempfile::tempdir().expect("temp dir");
    let material = tmp.path().join("large");
    std::fs::create_dir(&material).expect("folder");
    image::GrayImage::from_pixel(side, side, image::Luma([128]))
        .save(material.join("large_basecolor.png"))
        .expect("a PNG");
    let out = tmp.path().join("render");
    let o = matmip(
        &[
            "render",
            material.to_str().unwrap(),
            "--filters",
            "box",
            "--out",
            out.to_str().unwrap(),
            "--size",
            "32x18",
            "--spp-side",
            "2",
        ],
        &[],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(11), "{err}");
    assert!(err.contains("maxStorageBufferRange"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// `--memory-budget` below the whole build's needs: the sample is built in
/// bands of rows (said in the JSON and the manifest) into byte-identical
/// files on the CPU backend. EXR output needs whole levels: it is built
/// whole, with a notice. A budget that is not a byte count is exit 2.
#[test]
fn a_memory_budget_builds_in_bands_with_the_same_files() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (whole, bands) = (tmp.path().join("whole"), tmp.path().join("bands"));
    let cpu = ["--backend", "cpu", "--json"];
    let o = sample_mips(&whole, &cpu, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert!(summary["bands"].is_null(), "{summary}");
    let o = sample_mips(
        &bands,
        &[&cpu[..], &["--memory-budget", "2M"]].concat(),
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert!(summary["bands"]["bands"].as_u64() > Some(1), "{summary}");
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(bands.join("manifest.json")).expect("manifest"))
            .expect("JSON");
    assert_eq!(manifest["bands"], summary["bands"]);
    let files = summary["files"].as_array().expect("files");
    assert_eq!(files.len(), 9 * 8);
    for file in files {
        let name = Path::new(file["path"].as_str().expect("path"))
            .file_name()
            .unwrap();
        let (a, b) = (
            std::fs::read(whole.join(name)),
            std::fs::read(bands.join(name)),
        );
        assert!(a.expect("whole") == b.expect("bands"), "{name:?} differs");
    }
    let o = sample_mips(
        &tmp.path().join("exr"),
        &["--format", "exr", "--memory-budget", "2M"],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("writes whole levels"), "{}", stderr(&o));
    let o = sample_mips(&tmp.path().join("bad"), &["--memory-budget", "lots"], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}
