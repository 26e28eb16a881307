//! Fuzz targets: each takes arbitrary bytes, feeds them to one of matmip's
//! parsers or to an encoder whose output is read back, and panics only on a
//! defect (an error is the right answer to bad bytes). AFL++ runs them
//! through the binaries of `tests/fuzz/afl` (`scripts/fuzz run`); the tests
//! of this crate replay the committed corpora (`corpus/<target>/`) in CI.

use std::io::Read;
use std::os::raw::c_void;

use matmip::capi::{
    matmip_material_create, matmip_material_destroy, MatmipImage, MatmipMaterial,
    MatmipMaterialDesc, MatmipPixelFormat, MatmipStatus,
};
use matmip::gltf::rebuild::{rebuild, RebuildOptions};
use matmip::gltf::GltfFile;
use matmip::material::ktx2::{encode_ktx2, Ktx2Format, UastcLevel};
use matmip::material::{load_folder, LevelMap, LoadOptions, NormalConvention};
use matmip::mip::{pyramid_cpu, Filter};
use matmip::mipnet::Model;
use matmip::morph::Grid;
use matmip::{Backend, Material, RoughnessTensor};

/// A fuzz target: its name (the corpus folder) and its entry point.
pub type Target = (&'static str, fn(&[u8]));

/// Every target.
pub const TARGETS: [Target; 6] = [
    ("material_folder", material_folder),
    ("model", model),
    ("grid", grid),
    ("ktx2_round_trip", ktx2_round_trip),
    ("capi_material", capi_material),
    ("gltf", gltf),
];

/// File names a fuzzed material folder may use (one per map kind and
/// naming scheme, and one that is no map).
pub const FILE_STEMS: [&str; 12] = [
    "rock_basecolor",
    "Rock_1K_Color",
    "rock_normal",
    "Rock_1K_NormalDX",
    "rock_nor_gl",
    "rock_roughness",
    "rock_gloss",
    "rock_metallic",
    "rock_height",
    "rock_ORM",
    "rock_ao",
    "notes",
];
const EXTENSIONS: [&str; 4] = ["png", "jpg", "exr", "jpeg"];

/// Splits `data` into up to 6 files `(stem, extension, bytes)`: per file one
/// byte picks the name, one the extension, two give the length (LE).
pub fn folder_files(data: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut files = vec![];
    let mut rest = data;
    while files.len() < 6 && rest.len() >= 4 {
        let (stem, ext) = (
            FILE_STEMS[rest[0] as usize % 12],
            EXTENSIONS[rest[1] as usize % 4],
        );
        let len = (u16::from_le_bytes([rest[2], rest[3]]) as usize).min(rest.len() - 4);
        files.push((format!("{stem}.{ext}"), rest[4..4 + len].to_vec()));
        rest = &rest[4 + len..];
    }
    files
}

/// The inverse of [`folder_files`], for seeds: `(name index, extension index, bytes)`.
pub fn folder_bytes(files: &[(u8, u8, &[u8])]) -> Vec<u8> {
    let mut out = vec![];
    for (stem, ext, bytes) in files {
        out.extend_from_slice(&[*stem, *ext]);
        out.extend_from_slice(&(bytes.len() as u16).to_le_bytes());
        out.extend_from_slice(bytes);
    }
    out
}

/// The texel budget of fuzzed folders: a few bytes of header can declare a
/// 16384^2 map, which a loader rightly decodes in gigabytes; the fuzzer
/// looks for defects, not for that.
const FUZZ_MAX_TEXELS: u64 = 1 << 22;

/// A folder of fuzzed map files, loaded as `matmip mips --max-texels` loads one.
pub fn material_folder(data: &[u8]) {
    let dir = tempfile::tempdir().expect("a temporary folder");
    for (name, bytes) in folder_files(data) {
        std::fs::write(dir.path().join(name), bytes).expect("a temporary file");
    }
    let options = LoadOptions {
        max_texels: Some(FUZZ_MAX_TEXELS),
        ..LoadOptions::default()
    };
    if let Ok((m, _)) = load_folder(dir.path(), &options) {
        let n = m.texels();
        assert!(m.base_color.len() == n && m.normal.len() == n && m.roughness.len() == n);
        assert!(m.normal.iter().all(|v| {
            let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            (len - 1.0).abs() < 1e-3
        }));
        assert!(m
            .base_color
            .iter()
            .flatten()
            .all(|c| (0.0..=1.0).contains(c)));
    }
}

/// A model: the metadata JSON up to the first 0 byte, the safetensors after it.
pub fn model(data: &[u8]) {
    let split = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    let metadata = String::from_utf8_lossy(&data[..split]);
    let weights = data.get(split + 1..).unwrap_or(&[]);
    if let Ok(m) = Model::from_bytes(weights, &metadata, "fuzz.safetensors") {
        assert!(!m.bases.is_empty());
        // A model that loads must run: one 4x4 material through its chain.
        let level0 = Material::flat(4, 4);
        let levels = matmip::mipnet::pyramid_cpu(&m, &level0);
        assert_eq!(levels.len(), 3);
    }
}

/// A transport grid file (binary or the reference viewer's text form): one
/// that parses evaluates to finite points and survives a round trip.
pub fn grid(data: &[u8]) {
    if let Ok(g) = Grid::from_bytes(data) {
        for p in [(0.0, 0.0), (0.5, 0.25), (0.999, 0.999)] {
            let q = g.eval(p.into());
            assert!(q.x.is_finite() && q.y.is_finite(), "{q:?}");
        }
        let again = Grid::from_bytes(&g.to_bytes()).expect("a written grid reads back");
        assert_eq!(again.nodes, g.nodes);
    }
}

/// A small material from the bytes: a side each from the first two, then
/// texel values; its box pyramid is written as KTX2 for every map, with and
/// without Zstandard, and read back with the `ktx2` crate.
pub fn ktx2_round_trip(data: &[u8]) {
    let (Some(&wb), Some(&hb), Some(&flags)) = (data.first(), data.get(1), data.get(2)) else {
        return;
    };
    let (w, h) = (1 + wb as u32 % 24, 1 + hb as u32 % 24);
    let value = |i: usize| {
        data.get(3 + i % data.len().max(1))
            .map_or(0.5, |&b| b as f32 / 255.0)
    };
    let mut m = Material::flat(w, h);
    for i in 0..m.texels() {
        m.base_color[i] = [value(7 * i), value(7 * i + 1), value(7 * i + 2)];
        let (x, y) = (2.0 * value(7 * i + 3) - 1.0, 2.0 * value(7 * i + 4) - 1.0);
        let z = (1.0 - (x * x + y * y).min(0.99)).sqrt();
        let len = (x * x + y * y + z * z).sqrt();
        m.normal[i] = [x / len, y / len, z / len];
        m.roughness[i] = RoughnessTensor::from_perceptual(value(7 * i + 5));
        m.height_map[i] = value(7 * i + 6);
    }
    let levels = pyramid_cpu(Filter::Box, &m);
    let zstd = flags & 1 == 1;
    for map in LevelMap::ALL {
        let bytes = encode_ktx2(&levels, map, NormalConvention::Gl, zstd);
        let reader = ktx2::Reader::new(&bytes[..]).expect("a written KTX2 file parses");
        let format = Ktx2Format::of_map(map);
        assert_eq!(
            reader.header().format.map(|f| f.value()),
            Some(format.vk_format())
        );
        let read: Vec<_> = reader.levels().collect();
        assert_eq!(read.len(), levels.len(), "{map}");
        for (level, stored) in levels.iter().zip(read) {
            let mut raw = stored.data.to_vec();
            if zstd {
                raw.clear();
                ruzstd::decoding::StreamingDecoder::new(stored.data)
                    .expect("a zstd frame")
                    .read_to_end(&mut raw)
                    .expect("the frame inflates");
            }
            assert_eq!(raw.len(), level.texels() * format.texel_bytes(), "{map}");
        }
    }
}

/// The pixel formats of the C ABI, in their numbering.
const PIXEL_FORMATS: [MatmipPixelFormat; 9] = [
    MatmipPixelFormat::R8Unorm,
    MatmipPixelFormat::R16Unorm,
    MatmipPixelFormat::R32Float,
    MatmipPixelFormat::Rgb8Unorm,
    MatmipPixelFormat::Rgba8Unorm,
    MatmipPixelFormat::Rgb16Unorm,
    MatmipPixelFormat::Rgba16Unorm,
    MatmipPixelFormat::Rgb32Float,
    MatmipPixelFormat::Rgba32Float,
];

/// `matmip_material_create` on fuzzed sizes, formats and strides: the
/// caller's buffers hold exactly what the header says they must, so any
/// read outside them is matmip's. Strides whose span overflows get a small
/// buffer, which matmip must refuse before reading it.
pub fn capi_material(data: &[u8]) {
    let word = |i: usize| {
        let b: Vec<u8> = (0..8)
            .map(|k| data.get(8 * i + k).copied().unwrap_or(0))
            .collect();
        u64::from_le_bytes(b.try_into().expect("8 bytes"))
    };
    let (width, height) = ((word(0) % 70) as u32, (word(1) % 70) as u32);
    let mut buffers: Vec<Vec<u8>> = vec![];
    let mut images = [MatmipImage {
        data: std::ptr::null(),
        row_stride: 0,
        format: 0,
    }; 5];
    for (k, image) in images.iter_mut().enumerate() {
        let control = word(2 + 2 * k);
        if control & 1 == 0 {
            continue; // a NULL image: the default map
        }
        // Index 9 is no format at all (one byte per pixel for the buffer).
        let format = ((control >> 1) % 10) as u32;
        let pixel = PIXEL_FORMATS
            .get(format as usize)
            .map_or(1, |f| f.pixel_bytes());
        let stride = match (control >> 8) % 4 {
            0 => width as usize * pixel,
            1 => word(3 + 2 * k) as usize,
            2 => usize::MAX / 2 + 1,
            _ => (width as usize * pixel).saturating_sub(1),
        };
        let row = width as usize * pixel;
        let span = stride
            .checked_mul((height as usize).saturating_sub(1))
            .and_then(|s| s.checked_add(row));
        let len = match span {
            Some(n) if n <= 1 << 20 => n,
            Some(_) => continue,
            None => 16,
        };
        let fill: Vec<u8> = (0..len)
            .map(|i| data.get(88 + i % 64).copied().unwrap_or(7))
            .collect();
        buffers.push(fill);
        *image = MatmipImage {
            data: buffers.last().expect("just pushed").as_ptr() as *const c_void,
            row_stride: stride,
            format,
        };
    }
    let [base_color, normal, roughness, metallic, height_map] = images;
    let desc = MatmipMaterialDesc {
        width,
        height,
        base_color,
        normal,
        roughness,
        metallic,
        height_map,
        normal_convention: (word(12) % 3) as u32,
    };
    let mut out: *mut MatmipMaterial = std::ptr::null_mut();
    // SAFETY: every non-NULL image points at a buffer of the size the header
    // requires for its stride and height (or matmip must reject the stride).
    let status = unsafe { matmip_material_create(&desc, &mut out) };
    assert_ne!(status, MatmipStatus::Panic, "a panic reached the C ABI");
    if status == MatmipStatus::Success {
        assert_eq!(matmip_material_destroy(out), MatmipStatus::Success);
    }
}

/// A glTF file (GLB or JSON, told apart by the first bytes, its images in
/// data URIs or buffer views): one that reads gives each image's bytes or
/// an error, and its materials rebuild (box, the CPU backend, fastest
/// UASTC) or fail with an error. Images past the texel budget are left
/// out of the rebuild, as in `material_folder`.
pub fn gltf(data: &[u8]) {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("fuzz.glb");
    std::fs::write(&path, data).expect("a temporary file");
    let Ok(file) = GltfFile::read(&path) else {
        return;
    };
    let mut small = true;
    for i in 0..file.array("images").len() {
        if let Ok(bytes) = file.image_bytes(i) {
            let size = image::ImageReader::new(std::io::Cursor::new(&bytes))
                .with_guessed_format()
                .ok()
                .and_then(|r| r.into_dimensions().ok());
            small &= size.is_none_or(|(w, h)| w as u64 * h as u64 <= FUZZ_MAX_TEXELS);
        }
    }
    if small {
        let options = RebuildOptions {
            zstd: false,
            uastc_level: UastcLevel::Fastest,
            fallback_png: false,
        };
        let method = matmip::mip::Method::Filter(Filter::Box);
        if let Ok(rebuilt) = rebuild(&file, &Backend::Cpu, &method, &options, &mut |_, _, _| {}) {
            let glb = rebuilt.document.to_glb();
            std::fs::write(&path, glb).expect("a temporary file");
            GltfFile::read(&path).expect("a rebuilt glTF reads back");
        }
    }
}
