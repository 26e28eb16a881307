//! Loading folders of maps: naming conventions, packed maps, bit depths,
//! color decoding, normal conventions, defaults; and writing levels back.

use std::path::Path;

use image::{ImageBuffer, Luma, Rgb};
use matmip::material::procedural::bricks;
use matmip::material::{
    load_folder, srgb_to_linear, write_levels, write_material, LoadOptions, MapKind,
    NormalConvention, OutputFormat, OutputSet, PngCompression, PngDepth, WriteOptions,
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
    // sRGB decode of the base color, exact curve.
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
fn gloss_and_exr_base_color() {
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
        "EXR color is linear: no sRGB decode"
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
        png_compression: PngCompression::Fast,
        normal_convention: NormalConvention::Dx,
        pack_orm: false,
    };
    let mut out = OutputSet::begin(p).unwrap();
    write_material(&m, &mut out, "wall", &opts).unwrap();
    out.commit().unwrap();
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
        png_compression: PngCompression::Fast,
        normal_convention: NormalConvention::Gl,
        pack_orm: false,
    };
    let mut out = OutputSet::begin(dir.path()).unwrap();
    let files = write_levels(&levels, &mut out, &opts, &mut |_, _| {}).unwrap();
    out.commit().unwrap();
    assert_eq!(
        files.len(),
        levels.len() * matmip::material::LevelMap::ALL.len()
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
fn jpeg_color_and_half_float_exr_height() {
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
    // JPEG is lossy: within a few code values of the sRGB-decoded color.
    assert!(
        (m.base_color[20][0] - srgb_to_linear(180.0 / 255.0)).abs() < 0.02,
        "{:?}",
        m.base_color[20]
    );
}

/// The rules for what a normal map can be (docs/materials.md).
mod normal_rules {
    use super::*;
    use matmip::Error;

    fn exr_normals(path: &Path, w: usize, h: usize, f: impl Fn(usize, usize) -> [f32; 3] + Sync) {
        exr::prelude::write_rgb_file(path, w, h, |x, y| {
            let v = f(x, y);
            (v[0], v[1], v[2])
        })
        .unwrap();
    }

    fn load_error(dir: &Path) -> String {
        match load_folder(dir, &LoadOptions::default()) {
            Err(e @ Error::InvalidData { .. }) => e.to_string(),
            other => panic!(
                "expected InvalidData, got {:?}",
                other.map(|(_, r)| r.notices)
            ),
        }
    }

    #[test]
    fn our_own_exr_normals_read_back_as_written() {
        let dir = tempfile::tempdir().unwrap();
        let mut m = bricks(16, 8, 3);
        let tilted = {
            let l = (0.3f32 * 0.3 + 0.2 * 0.2 + 1.0).sqrt();
            [0.3 / l, -0.2 / l, 1.0 / l]
        };
        for (i, n) in m.normal.iter_mut().enumerate() {
            *n = if i % 2 == 0 { [0.0, 0.0, 1.0] } else { tilted };
        }
        let opts = WriteOptions {
            format: OutputFormat::Exr,
            png_depth: PngDepth::Auto,
            png_compression: PngCompression::Fast,
            normal_convention: NormalConvention::Gl,
            pack_orm: false,
        };
        let mut out = OutputSet::begin(dir.path()).unwrap();
        write_material(&m, &mut out, "own", &opts).unwrap();
        out.commit().unwrap();
        let (back, _) = load_folder(
            dir.path(),
            &LoadOptions {
                normal_convention: Some(NormalConvention::Gl),
                ..LoadOptions::default()
            },
        )
        .unwrap();
        for (a, b) in m.normal.iter().zip(&back.normal) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-6, "{a:?} read back as {b:?}");
            }
        }
    }

    #[test]
    fn encoded_float_normals_and_huge_components() {
        let dir = tempfile::tempdir().unwrap();
        // 0.5 n + 0.5 in a float file: nearer unit length once decoded.
        exr_normals(&dir.path().join("a_normal.exr"), 4, 4, |_, _| {
            [0.5, 0.5, 1.0]
        });
        let (m, _) = load_folder(dir.path(), &LoadOptions::default()).unwrap();
        assert_eq!(m.normal[0], [0.0, 0.0, 1.0]);
        let dir = tempfile::tempdir().unwrap();
        exr_normals(&dir.path().join("a_normal.exr"), 4, 4, |_, _| {
            [1e30, 0.0, 1e30]
        });
        let (m, _) = load_folder(dir.path(), &LoadOptions::default()).unwrap();
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!(
            (m.normal[0][0] - h).abs() < 1e-6 && (m.normal[0][2] - h).abs() < 1e-6,
            "{:?}",
            m.normal[0]
        );
    }

    #[test]
    fn maps_that_cannot_be_normals_are_errors() {
        for (value, needle) in [
            ([0u8, 0, 0], "unit disc"),
            ([128, 128, 128], "shorter than unit length"),
            ([128, 128, 0], ""),
        ] {
            let dir = tempfile::tempdir().unwrap();
            rgb8(&dir.path().join("x_normal.png"), 8, 8, |_, _| value);
            if value == [128, 128, 0] {
                // Blue 0 everywhere with X, Y in the disc: a two-channel map, Z rebuilt.
                let (m, report) = load_folder(dir.path(), &LoadOptions::default()).unwrap();
                assert!(m.normal[0][2] > 0.99, "{:?}", m.normal[0]);
                assert!(report.notices.iter().any(|n| n.contains("two-channel")));
                continue;
            }
            let message = load_error(dir.path());
            assert!(
                message.contains("x_normal.png") && message.contains(needle),
                "{message}"
            );
        }
        let dir = tempfile::tempdir().unwrap();
        rgb8(&dir.path().join("x_normal.png"), 8, 8, |_, _| {
            [128, 128, 40]
        });
        assert!(load_error(dir.path()).contains("into the surface"));
    }

    #[test]
    fn layer_prefixed_exr_channels_keep_their_colors() {
        use exr::prelude::*;
        let dir = tempfile::tempdir().unwrap();
        let (w, h) = (4usize, 2usize);
        let plane = |v: f32| FlatSamples::F32(vec![v; w * h]);
        let channels = AnyChannels::sort(SmallVec::from_vec(vec![
            AnyChannel::new("diffuse.R", plane(0.9)),
            AnyChannel::new("diffuse.G", plane(0.5)),
            AnyChannel::new("diffuse.B", plane(0.1)),
        ]));
        Image::from_channels((w, h), channels)
            .write()
            .to_file(dir.path().join("m_basecolor.exr"))
            .unwrap();
        let (m, _) = load_folder(dir.path(), &LoadOptions::default()).unwrap();
        assert_eq!(m.base_color[0], [0.9, 0.5, 0.1]);
    }

    #[test]
    fn out_of_range_exr_color_is_clamped_with_a_notice() {
        let dir = tempfile::tempdir().unwrap();
        exr::prelude::write_rgb_file(dir.path().join("m_basecolor.exr"), 8, 8, |x, _| {
            (1e38f32 * (x % 2) as f32, 0.5f32, 0.25f32)
        })
        .unwrap();
        let (m, report) = load_folder(dir.path(), &LoadOptions::default()).unwrap();
        assert!(report.notices.iter().any(|n| n.contains("outside [0, 1]")));
        let levels = matmip::mip::pyramid_cpu(matmip::mip::Filter::Box, &m);
        assert!(levels.iter().all(|l| l
            .base_color
            .iter()
            .flatten()
            .all(|v| v.is_finite() && *v <= 1.0)));
    }
}

/// What a folder entry named like a map must be.
#[cfg(unix)]
#[test]
fn map_names_that_are_not_files_are_errors() {
    type Case = (&'static str, fn(&Path));
    let cases: [Case; 3] = [
        ("a folder", |p| std::fs::create_dir(p).unwrap()),
        ("a symbolic link to nothing", |p| {
            std::os::unix::fs::symlink(p.with_extension("missing"), p).unwrap()
        }),
        ("a FIFO", |p| {
            let c = std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
            // SAFETY: a valid path string.
            assert_eq!(unsafe { libc_mkfifo(c.as_ptr(), 0o600) }, 0);
        }),
    ];
    for (what, make) in cases {
        let dir = tempfile::tempdir().unwrap();
        rgb8(&dir.path().join("m_normal.png"), 4, 4, |_, _| {
            [128, 128, 255]
        });
        make(&dir.path().join("m_basecolor.png"));
        let e = load_folder(dir.path(), &LoadOptions::default()).expect_err(what);
        let message = e.to_string();
        assert!(
            message.contains("m_basecolor.png") && message.contains(what),
            "{message}"
        );
    }
}

#[cfg(unix)]
extern "C" {
    #[link_name = "mkfifo"]
    fn libc_mkfifo(path: *const std::ffi::c_char, mode: u32) -> i32;
}

#[test]
fn sizes_are_checked_from_the_headers_before_decoding() {
    let dir = tempfile::tempdir().unwrap();
    rgb8(&dir.path().join("m_normal.png"), 8, 8, |_, _| {
        [128, 128, 255]
    });
    grey16(&dir.path().join("m_roughness.png"), 8, 8, |_, _| 30000);
    // A large color map whose pixel data is missing: only its header is valid.
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(
            &vec![0u8; 64 * 64 * 3],
            64,
            64,
            image::ExtendedColorType::Rgb8,
        )
        .unwrap();
    bytes.truncate(bytes.len() / 2);
    std::fs::write(dir.path().join("m_basecolor.png"), bytes).unwrap();
    match load_folder(dir.path(), &LoadOptions::default()) {
        Err(matmip::Error::SizeMismatch { path, .. }) => assert!(path.ends_with("m_basecolor.png")),
        other => panic!(
            "expected a size mismatch before decoding, got {:?}",
            other.err()
        ),
    }
}
