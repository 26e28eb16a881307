//! Ambient occlusion through `matmip mips`: its own map or a packed ORM's R
//! is read, box filtered beside every chain (whatever the filter, backend
//! or banding) and written per level, alone and packed with `--pack orm`.

mod common;

use std::path::Path;

use common::{matmip, sample_copy, stderr};

/// 16-bit grey values of a PNG.
fn grey16(path: &Path) -> (u32, u32, Vec<u16>) {
    let image = image::open(path).expect("readable PNG").into_luma16();
    (image.width(), image.height(), image.into_raw())
}

/// 16-bit RGB values of a PNG.
fn rgb16(path: &Path) -> Vec<[u16; 3]> {
    let image = image::open(path).expect("readable PNG").into_rgb16();
    image.pixels().map(|p| p.0).collect()
}

/// Writes an 8-bit grey occlusion map of the sample's size whose texels differ.
fn write_occlusion(path: &Path) {
    let (w, h) = (384, 256);
    let image = image::GrayImage::from_fn(w, h, |x, y| {
        image::Luma([((x * 7 + y * 13) % 251 + 4) as u8])
    });
    image.save(path).expect("occlusion PNG written");
}

/// `mips` of `material` into `out` with `extra` arguments; the JSON summary.
fn mips(material: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "mips",
        material.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
        "--png-depth",
        "16",
    ];
    args.extend_from_slice(extra);
    let o = matmip(&args, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).expect("JSON summary")
}

fn close(a: u16, b: f32, what: &str) {
    assert!(
        (a as f32 - b).abs() <= 1.0,
        "{what}: {a} against {b} (16-bit codes)"
    );
}

#[test]
fn an_occlusion_map_is_box_filtered_beside_every_chain_and_packed_into_orm() {
    let material = sample_copy();
    write_occlusion(&material.path().join("bricks_ao.png"));
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = |name: &str| tmp.path().join(name);
    let cpu = ["--backend", "cpu"];
    let summary = mips(
        material.path(),
        &out("box"),
        &[&cpu[..], &["--filter", "box", "--pack", "orm"]].concat(),
    );
    let maps: Vec<&str> = summary["material"]["maps"]
        .as_array()
        .expect("maps")
        .iter()
        .filter_map(|m| m["kind"].as_str())
        .collect();
    assert!(maps.contains(&"Occlusion"), "{maps:?}");
    // 9 levels of the 8 maps every output has, occlusion and ORM.
    assert_eq!(summary["files"].as_array().map(Vec::len), Some(9 * 10));

    // Level 1 is the 2x2 mean of level 0 (8 bits read, 16 bits written).
    let (w0, _, level0) = grey16(&out("box").join("occlusion_mip0.png"));
    let (w1, h1, level1) = grey16(&out("box").join("occlusion_mip1.png"));
    assert_eq!((w1, h1), (192, 128));
    for (x, y) in [(0, 0), (17, 5), (191, 127)] {
        let at = |sx: u32, sy: u32| level0[(sy * w0 + sx) as usize] as f32;
        let mean = (at(2 * x, 2 * y)
            + at(2 * x + 1, 2 * y)
            + at(2 * x, 2 * y + 1)
            + at(2 * x + 1, 2 * y + 1))
            / 4.0;
        close(level1[(y * w1 + x) as usize], mean, "level 1 occlusion");
    }

    // ORM: R occlusion, G roughness, B metallic of the same level.
    let orm = rgb16(&out("box").join("orm_mip2.png"));
    let (_, _, occlusion) = grey16(&out("box").join("occlusion_mip2.png"));
    let (_, _, roughness) = grey16(&out("box").join("roughness_mip2.png"));
    let (_, _, metallic) = grey16(&out("box").join("metallic_mip2.png"));
    for (i, t) in orm.iter().enumerate().step_by(97) {
        close(t[0], occlusion[i] as f32, "ORM R");
        close(t[1], roughness[i] as f32, "ORM G");
        close(t[2], metallic[i] as f32, "ORM B");
    }

    // The same occlusion files from MIPNet on both backends and in bands.
    let runs: [(&str, Vec<&str>); 3] = [
        ("mipnet-cpu", cpu.to_vec()),
        ("mipnet-vulkan", vec!["--backend", "vulkan"]),
        (
            "mipnet-bands",
            [&cpu[..], &["--memory-budget", "2M"]].concat(),
        ),
    ];
    for (name, args) in &runs {
        let summary = mips(material.path(), &out(name), args);
        if *name == "mipnet-bands" {
            assert!(summary["bands"]["bands"].as_u64() > Some(1), "{summary}");
        }
        for k in 0..9 {
            let file = format!("occlusion_mip{k}.png");
            let (a, b) = (
                std::fs::read(out("box").join(&file)).expect("box file"),
                std::fs::read(out(name).join(&file)).expect("file"),
            );
            assert!(a == b, "{name}: {file} differs from box's");
        }
    }
}

#[test]
fn a_packed_orm_map_gives_the_occlusion_and_no_occlusion_packs_as_one() {
    let material = sample_copy();
    let dir = material.path();
    // Occlusion-roughness-metallic in one file instead of the two maps.
    let roughness = image::open(dir.join("bricks_roughness.png"))
        .expect("roughness")
        .into_luma8();
    let orm = image::RgbImage::from_fn(roughness.width(), roughness.height(), |x, y| {
        image::Rgb([
            ((x + 3 * y) % 200 + 30) as u8,
            roughness.get_pixel(x, y).0[0],
            0,
        ])
    });
    std::fs::remove_file(dir.join("bricks_roughness.png")).expect("remove");
    std::fs::remove_file(dir.join("bricks_metallic.png")).expect("remove");
    orm.save(dir.join("bricks_orm.png")).expect("ORM written");
    let tmp = tempfile::tempdir().expect("temp dir");
    let summary = mips(
        dir,
        &tmp.path().join("a"),
        &["--filter", "box", "--backend", "cpu"],
    );
    let notices = summary["material"]["notices"].to_string();
    assert!(
        notices.contains("ambient occlusion read from the R channel"),
        "{notices}"
    );
    let (_, _, occlusion) = grey16(&tmp.path().join("a/occlusion_mip0.png"));
    for (i, t) in orm.pixels().enumerate().step_by(101) {
        close(occlusion[i], t.0[0] as f32 * 257.0, "occlusion from ORM R");
    }

    // Without any occlusion: no occlusion files, and ORM's R is 1.
    let plain = tmp.path().join("plain");
    let summary = mips(
        &common::sample_dir(),
        &plain,
        &["--filter", "box", "--backend", "cpu", "--pack", "orm"],
    );
    assert_eq!(summary["files"].as_array().map(Vec::len), Some(9 * 9));
    assert!(!plain.join("occlusion_mip0.png").exists());
    assert!(rgb16(&plain.join("orm_mip3.png"))
        .iter()
        .all(|t| t[0] == 65535));
}
