//! Banded builds (`matmip::banded`): a material read, filtered and written
//! in bands of rows gives the files of the whole build. On the CPU backend
//! every file decodes to exactly the same values; on Vulkan (lavapipe, the
//! validation layer required) the levels past the bands run on the CPU
//! backend's code, so values agree to the GPU/CPU tolerance of 1e-4 plus
//! one code of the file's bit depth (the anisotropy direction aside).

use std::path::Path;

use matmip::banded::{build_banded, BandPlan};
use matmip::material::procedural::{generate, Pattern};
use matmip::material::{
    load_folder, read_map, write_levels, write_material, FolderReader, LevelMap, LoadOptions,
    NormalConvention, OutputFormat, OutputSet, PngCompression, PngDepth, WriteOptions, WrittenFile,
};
use matmip::mip::Method;
use matmip::{Backend, BackendKind, Context};
use matmip_tests::test_options;

fn write_options() -> WriteOptions {
    WriteOptions {
        format: OutputFormat::Png,
        png_depth: PngDepth::Auto,
        png_compression: PngCompression::Fast,
        normal_convention: NormalConvention::Gl,
        pack_orm: false,
    }
}

/// A scan-like material with an odd height (the last band takes a remainder).
fn material_folder(dir: &Path) {
    let m = generate(Pattern::Rock, 200, 139, 3);
    let mut out = OutputSet::begin(dir).unwrap();
    write_material(&m, &mut out, "rock", &write_options()).unwrap();
    out.commit().unwrap();
}

fn whole(input: &Path, out: &Path, backend: &Backend, method: &Method) -> Vec<WrittenFile> {
    let (m, _) = load_folder(input, &LoadOptions::default()).unwrap();
    let pyramid = backend.pyramid(method, m, &mut |_, _| {}).unwrap();
    let mut set = OutputSet::begin(out).unwrap();
    let files = write_levels(&pyramid.levels, &mut set, &write_options(), &mut |_, _| {}).unwrap();
    set.commit().unwrap();
    files
}

fn banded(
    input: &Path,
    out: &Path,
    backend: &Backend,
    method: &Method,
    band_levels: usize,
) -> Vec<WrittenFile> {
    let mut reader = FolderReader::open(input, &LoadOptions::default(), &mut |_, _| true).unwrap();
    let plan = BandPlan::new(reader.size().1, band_levels);
    assert!(plan.bands > 1, "{plan:?}");
    let mut set = OutputSet::begin(out).unwrap();
    let build = build_banded(
        &mut reader,
        backend,
        method,
        &plan,
        &mut set,
        &write_options(),
        &mut |_, _| {},
    )
    .unwrap();
    set.commit().unwrap();
    build.files
}

/// Largest difference between the decoded values of the two runs' files,
/// in codes of each file's bit depth; `directions`: compare the anisotropy
/// map's direction (RG) too, which is ill-conditioned where the tensor is
/// nearly isotropic (a 1e-7 change can turn it by 90 degrees).
fn largest_difference(
    a: &[WrittenFile],
    b: &[WrittenFile],
    tolerance: f32,
    directions: bool,
) -> f32 {
    let names = |files: &[WrittenFile]| -> Vec<String> {
        files
            .iter()
            .map(|f| f.path.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    };
    assert_eq!(names(a), names(b));
    let mut largest = 0.0f32;
    for (fa, fb) in a.iter().zip(b) {
        let (ra, rb) = (read_map(&fa.path).unwrap(), read_map(&fb.path).unwrap());
        let (ha, hb) = (&ra.header, &rb.header);
        assert_eq!(
            (ha.width, ha.height, ha.channels, ha.bits),
            (hb.width, hb.height, hb.channels, hb.bits)
        );
        let code = 1.0 / ((1u32 << ha.bits) - 1) as f32;
        let skip = |i: usize| !directions && fa.map == LevelMap::Anisotropy && i % 3 < 2;
        let pairs = ra.data.iter().zip(&rb.data).enumerate();
        for (_, (x, y)) in pairs.filter(|(i, _)| !skip(*i)) {
            let d = (x - y).abs();
            assert!(
                d <= tolerance + code * 1.01,
                "{}: {x} against {y}",
                fb.path.display()
            );
            largest = largest.max(d / code);
        }
    }
    largest
}

fn methods() -> Vec<Method> {
    let brdf = matmip::brdf::BrdfModel::Ggx;
    ["box", "toksvig", "lean", "sggx-linear", "mipnet"]
        .iter()
        .map(|name| Method::from_name(name, None, brdf).unwrap())
        .collect()
}

#[test]
fn bands_give_the_whole_build_exactly_on_the_cpu_backend() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("rock");
    material_folder(&input);
    let backend = Backend::open(BackendKind::Cpu, &Default::default()).unwrap();
    for method in methods() {
        let reference = whole(&input, &dir.path().join("whole"), &backend, &method);
        assert_eq!(reference.len(), 8 * LevelMap::ALL.len());
        for band_levels in [1, 3] {
            let out = dir.path().join(format!("bands-{band_levels}"));
            let files = banded(&input, &out, &backend, &method, band_levels);
            let d = largest_difference(&reference, &files, 0.0, true);
            assert_eq!(d, 0.0, "{} in bands of 2^{band_levels} rows", method.name());
        }
    }
}

#[test]
fn bands_on_vulkan_agree_with_the_whole_build() {
    let ctx = Context::new(&test_options()).expect("lavapipe with the validation layer");
    let log = ctx.validation_log();
    let backend = Backend::Vulkan(ctx);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("rock");
    material_folder(&input);
    for method in methods() {
        let reference = whole(&input, &dir.path().join("whole"), &backend, &method);
        let files = banded(&input, &dir.path().join("bands"), &backend, &method, 2);
        largest_difference(&reference, &files, 1e-4, false);
    }
    drop(backend);
    let messages = log.messages();
    assert!(messages.is_empty(), "validation: {}", messages.join("\n"));
}
