//! Loading folders of maps: naming conventions, packed maps, bit depths,
//! colour decoding, normal conventions, defaults; and writing levels back.

use std::path::Path;

use image::{ImageBuffer, Luma, Rgb};
use matmip::material::procedural::bricks;
use matmip::material::{
    load_folder, srgb_to_linear, write_levels, LoadOptions, MapKind, NormalConvention,
    OutputFormat, PngDepth, WriteOptions,
};

fn rgb8(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) {
    ImageBuffer::<Rgb<u8>, _>::from_fn(w, h, |x, y| Rgb(f(x, y)))
        .save(path)
        .unwrap();
}

fn grey16(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> u16) {
    ImageBuffer::<Luma<u16>, _>::from_fn(w, h, |x, y| Luma([f(x, y)]))
        .save(path)
        .unwrap();
}

#[test]
fn poly_haven_folder_with_packed_arm_and_dx_normals() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    rgb8(&p.join("rock_diff_1k.png"), 8, 4, |_, _| [128, 64, 255]);
    // DX normal tilted towards -Y in the file = +Y in GL.
    rgb8(&p.join("rock_nor_dx_1k.png"), 8, 4, |_, _| [128, 64, 255]);
    // ARM: R occlusion, G roughness, B metallic.
    rgb8(&p.join("rock_arm_1k.png"), 8, 4, |_, _| [10, 153, 255]);
    let (m, report) = load_folder(p, &LoadOptions::default()).unwrap();
    assert_eq!(report.normal_convention, NormalConvention::Dx);
    assert_eq!(report.convention_source, "file name");
    let n = m.normal[0];
    assert!(n[1] > 0.4, "DX green below 0.5 must become +Y: {n:?}");
    assert!(
        (m.roughness[0].a - 0.36).abs() < 1e-3,
        "alpha = 0.6^2: {:?}",
        m.roughness[0]
    );
    assert!((m.metallic[0] - 1.0).abs() < 1e-6);
    // sRGB decode of the base colour, exact curve.
    assert!((m.base_color[0][0] - srgb_to_linear(128.0 / 255.0)).abs() < 1e-6);
    assert!(report.notices.iter().any(|n| n.contains("G channel")));
    assert!(report.notices.iter().any(|n| n.contains("no height map")));
}

#[test]
fn ambientcg_folder_prefers_gl_normals_and_reads_16_bit() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    rgb8(&p.join("Tiles_1K_Color.png"), 4, 4, |_, _| [200, 200, 200]);
    rgb8(&p.join("Tiles_1K_NormalGL.png"), 4, 4, |_, _| {
        [128, 200, 230]
    });
    rgb8(&p.join("Tiles_1K_NormalDX.png"), 4, 4, |_, _| {
        [128, 56, 230]
    });
    grey16(&p.join("Tiles_1K_Roughness.png"), 4, 4, |_, _| 12345);
    grey16(&p.join("Tiles_1K_Displacement.png"), 4, 4, |x, _| {
        1000 * x as u16
    });
    let (m, report) = load_folder(p, &LoadOptions::default()).unwrap();
    assert_eq!(report.normal_convention, NormalConvention::Gl);
    assert!(report
        .ignored
        .iter()
        .any(|i| i.ends_with("Tiles_1K_NormalDX.png")));
    let r = 12345.0f32 / 65535.0;
    assert!(
        (m.roughness[0].a - r * r).abs() < 1e-6,
        "16-bit precision kept"
    );
    assert!((m.height_map[3] - 3000.0 / 65535.0).abs() < 1e-6);
    assert!(report
        .maps
        .iter()
        .any(|f| f.kind == MapKind::Height && f.bits == 16));
}

#[test]
fn gloss_and_exr_base_colour() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    exr::prelude::write_rgb_file(p.join("m_albedo.exr"), 4, 2, |_, _| {
        (0.25f32, 0.5f32, 0.75f32)
    })
    .unwrap();
    grey16(&p.join("m_gloss.png"), 4, 2, |_, _| 65535 / 4);
    let (m, report) = load_folder(p, &LoadOptions::default()).unwrap();
    assert_eq!(
        m.base_color[0],
        [0.25, 0.5, 0.75],
        "EXR colour is linear: no sRGB decode"
    );
    let r = 1.0 - (65535 / 4) as f32 / 65535.0;
    assert!((m.roughness[0].a - r * r).abs() < 1e-6);
    assert!(report
        .notices
        .iter()
        .any(|n| n.contains("derived from gloss")));
    assert!(report.notices.iter().any(|n| n.contains("no normal map")));
}

#[test]
fn convention_detected_from_height_and_overridden_by_flag() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let m = bricks(128, 96, 4);
    let opts = WriteOptions {
        format: OutputFormat::Png,
        png_depth: PngDepth::Sixteen,
        normal_convention: NormalConvention::Dx,
    };
    matmip::material::write_material(&m, p, "wall", &opts).unwrap();
    let (loaded, report) = load_folder(p, &LoadOptions::default()).unwrap();
    assert_eq!(report.normal_convention, NormalConvention::Dx);
    assert_eq!(report.convention_source, "height map");
    let e = report.convention_evidence.unwrap();
    assert!(e.corr_x < -0.5 && e.corr_y < -0.5, "{e:?}");
    // Loaded back into GL, the normals match the generator's within 16-bit quantisation.
    let worst = m
        .normal
        .iter()
        .zip(&loaded.normal)
        .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max))
        .fold(0.0, f32::max);
    assert!(worst < 1e-4, "worst normal error {worst}");
    let (_, forced) = load_folder(
        p,
        &LoadOptions {
            normal_convention: Some(NormalConvention::Gl),
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(
        (forced.normal_convention, forced.convention_source),
        (NormalConvention::Gl, "flag")
    );
}

#[test]
fn undetectable_convention_is_announced() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    rgb8(&p.join("x_normal.png"), 8, 8, |_, _| [128, 128, 255]);
    let (_, report) = load_folder(p, &LoadOptions::default()).unwrap();
    assert_eq!(report.convention_source, "assumed");
    assert!(report.notices.iter().any(|n| n.contains("assumed GL")));
}

#[test]
fn levels_round_trip_through_exr() {
    let dir = tempfile::tempdir().unwrap();
    let m = bricks(33, 17, 9);
    let levels = matmip::mip::pyramid_cpu(matmip::mip::Filter::Box, &m);
    let opts = WriteOptions {
        format: OutputFormat::Exr,
        png_depth: PngDepth::Auto,
        normal_convention: NormalConvention::Gl,
    };
    let files = write_levels(&levels, dir.path(), &opts, &mut |_, _| {}).unwrap();
    assert_eq!(
        files.len(),
        levels.len() * matmip::material::LEVEL_MAP_NAMES.len()
    );
    let back =
        exr::prelude::read_first_flat_layer_from_file(dir.path().join("height_mip1.exr")).unwrap();
    let values: Vec<f32> = back.layer_data.channel_data.list[0]
        .sample_data
        .values_as_f32()
        .collect();
    assert_eq!(values, levels[1].height_map, "EXR keeps f32 exactly");
    // The tensor map holds (a, b, c) as R, G, B.
    let tensor =
        exr::prelude::read_first_flat_layer_from_file(dir.path().join("tensor_mip2.exr")).unwrap();
    let channel = |name: &str| -> Vec<f32> {
        let c = tensor
            .layer_data
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .expect("channel");
        c.sample_data.values_as_f32().collect()
    };
    let expected = |f: fn(&matmip::RoughnessTensor) -> f32| {
        levels[2].roughness.iter().map(f).collect::<Vec<f32>>()
    };
    assert_eq!(channel("R"), expected(|t| t.a));
    assert_eq!(channel("G"), expected(|t| t.b));
    assert_eq!(channel("B"), expected(|t| t.c));
}

#[test]
fn jpeg_colour_and_half_float_exr_height() {
    use exr::prelude::f16;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    image::RgbImage::from_pixel(16, 8, Rgb([180, 120, 60]))
        .save(p.join("stone_basecolor.jpg"))
        .unwrap();
    exr::prelude::write_rgb_file(p.join("stone_height.exr"), 16, 8, |x, _| {
        let v = f16::from_f32(x as f32 / 16.0);
        (v, v, v)
    })
    .unwrap();
    let (m, report) = load_folder(p, &LoadOptions::default()).unwrap();
    assert!(report
        .maps
        .iter()
        .any(|f| f.kind == MapKind::Height && f.bits == 16));
    assert_eq!(
        m.height_map[5],
        5.0 / 16.0,
        "half floats are exact for these values"
    );
    // JPEG is lossy: within a few code values of the sRGB-decoded colour.
    assert!(
        (m.base_color[20][0] - srgb_to_linear(180.0 / 255.0)).abs() < 0.02,
        "{:?}",
        m.base_color[20]
    );
}
