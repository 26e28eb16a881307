//! Writes the seed inputs of every fuzz target into `corpus/<target>/seed-*`:
//! small valid inputs AFL++ mutates from (`scripts/fuzz seeds`).

use std::path::Path;

use matmip::material::procedural::{generate, Pattern};
use matmip::material::{
    write_material, NormalConvention, OutputFormat, OutputSet, PngCompression, PngDepth,
    WriteOptions,
};
use matmip::mipnet::Model;
use matmip::morph::Grid;

/// Writes one seed. Each seed is a valid input, checked here, so that the
/// fuzzer starts from the success path of its target.
fn write(target: &str, name: &str, bytes: &[u8]) {
    let valid = match target {
        "material_folder" => {
            let dir = tempfile::tempdir().expect("a temporary folder");
            for (file, data) in matmip_fuzz::folder_files(bytes) {
                std::fs::write(dir.path().join(file), data).expect("a temporary file");
            }
            matmip::material::load_folder(dir.path(), &Default::default()).is_ok()
        }
        "model" => {
            let split = bytes.iter().position(|&b| b == 0).expect("a 0 byte");
            let meta = std::str::from_utf8(&bytes[..split]).expect("UTF-8");
            Model::from_bytes(&bytes[split + 1..], meta, "seed").is_ok()
        }
        "grid" => Grid::from_bytes(bytes).is_ok(),
        "gltf" => {
            let dir = tempfile::tempdir().expect("a temporary folder");
            let path = dir.path().join("seed.glb");
            std::fs::write(&path, bytes).expect("a temporary file");
            matmip::gltf::GltfFile::read(&path).is_ok()
        }
        _ => true,
    };
    assert!(valid, "seed {target}/{name} is not a valid input");
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("corpus")
        .join(target);
    std::fs::create_dir_all(&dir).expect("the corpus folder");
    std::fs::write(dir.join(format!("seed-{name}")), bytes).expect("a seed file");
}

/// A small material's maps as files, in `format`.
fn material_files(format: OutputFormat) -> Vec<(String, Vec<u8>)> {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = dir.path().join("m");
    let mut set = OutputSet::begin(&out).expect("an output set");
    let options = WriteOptions {
        format,
        png_depth: PngDepth::Auto,
        png_compression: PngCompression::Fast,
        normal_convention: NormalConvention::Gl,
        pack_orm: false,
    };
    write_material(
        &generate(Pattern::Cellular, 8, 8, 1),
        &mut set,
        "rock",
        &options,
    )
    .expect("written maps");
    set.commit().expect("committed");
    let mut files: Vec<_> = std::fs::read_dir(&out)
        .expect("the written folder")
        .map(|e| e.expect("an entry").path())
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let name = p
                .file_name()
                .expect("a name")
                .to_string_lossy()
                .into_owned();
            (name, std::fs::read(&p).expect("a written file"))
        })
        .collect()
}

/// The fuzz-folder encoding of written files: each file's stem is found
/// among the target's stems (the last one, no map, if absent).
fn folder_seed(files: &[(String, Vec<u8>)], ext: u8) -> Vec<u8> {
    let stem = |name: &str| -> u8 {
        let file_stem = name.split('.').next().unwrap_or(name);
        let at = matmip_fuzz::FILE_STEMS.iter().position(|s| *s == file_stem);
        at.unwrap_or(matmip_fuzz::FILE_STEMS.len() - 1) as u8
    };
    let parts: Vec<(u8, u8, &[u8])> = files
        .iter()
        .map(|(name, bytes)| (stem(name), ext, &bytes[..]))
        .collect();
    matmip_fuzz::folder_bytes(&parts)
}

/// An exporter-like glTF of a small material (level 0 as PNG): as GLB, and
/// as `.gltf` JSON with the buffer in a data URI.
fn gltf_seeds() -> (Vec<u8>, Vec<u8>) {
    use base64::Engine;
    use matmip::gltf::{material_planes, PlaneImages, PlaneOptions};
    let material = generate(Pattern::Cellular, 8, 8, 1);
    let options = PlaneOptions {
        repeats: 2.0,
        images: PlaneImages::Png,
        zstd: false,
        uastc_level: matmip::material::ktx2::UastcLevel::Fastest,
    };
    let document = material_planes(&[("rock".into(), vec![material])], &options).expect("a plane");
    let mut json = document.json.clone();
    let data = base64::engine::general_purpose::STANDARD.encode(&document.bin);
    json["buffers"][0]["uri"] = format!("data:application/octet-stream;base64,{data}").into();
    (document.to_glb(), serde_json::to_vec(&json).expect("JSON"))
}

fn main() {
    let (glb, gltf) = gltf_seeds();
    write("gltf", "glb", &glb);
    write("gltf", "gltf", &gltf);
    write(
        "material_folder",
        "png",
        &folder_seed(&material_files(OutputFormat::Png), 0),
    );
    write(
        "material_folder",
        "exr",
        &folder_seed(&material_files(OutputFormat::Exr), 2),
    );
    let mut jpeg = vec![];
    image::RgbImage::from_fn(8, 8, |x, y| {
        image::Rgb([(x * 30) as u8, (y * 30) as u8, 128])
    })
    .write_to(
        &mut std::io::Cursor::new(&mut jpeg),
        image::ImageFormat::Jpeg,
    )
    .expect("a JPEG");
    write(
        "material_folder",
        "jpeg",
        &matmip_fuzz::folder_bytes(&[(1, 1, &jpeg)]),
    );

    // The smallest model of the format: widths 1, the built-in metadata.
    let builtin = Model::builtin(matmip::brdf::BrdfModel::Ggx).expect("the built-in model");
    let mut meta = builtin.metadata.clone();
    meta["width_a"] = 1.into();
    meta["width_b"] = 1.into();
    meta.as_object_mut()
        .expect("an object")
        .remove("validation");
    meta.as_object_mut().expect("an object").remove("data");
    let k = builtin.bases.len();
    let shapes = [
        ("a", vec![24 + 6 * k, 1, 1, 5 + k]),
        ("b", vec![126 + 6 * k, 1, 1, 1, 5 + k]),
    ];
    let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> = vec![];
    for (net, dims) in shapes {
        for (i, d) in dims.windows(2).enumerate() {
            let weight: Vec<u8> = (0..d[0] * d[1])
                .flat_map(|j| (0.01 * (j % 7) as f32).to_le_bytes())
                .collect();
            tensors.push((format!("{net}.layers.{i}.weight"), vec![d[0], d[1]], weight));
            tensors.push((
                format!("{net}.layers.{i}.bias"),
                vec![d[1]],
                vec![0; 4 * d[1]],
            ));
        }
    }
    let views: Vec<(String, safetensors::tensor::TensorView)> = tensors
        .iter()
        .map(|(name, shape, data)| {
            let view =
                safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), data)
                    .expect("a tensor view");
            (name.clone(), view)
        })
        .collect();
    let weights = safetensors::serialize(views, None).expect("a safetensors file");
    let mut model = serde_json::to_vec(&meta).expect("JSON");
    model.push(0);
    model.extend_from_slice(&weights);
    write("model", "widths-1", &model);

    let mut grid = Grid::identity(3);
    grid.nodes[4].x += 0.05;
    write("grid", "binary", &grid.to_bytes());
    write(
        "grid",
        "text",
        b"9\n0 0\n0.5 0\n1 0\n0 0.5\n0.55 0.5\n1 0.5\n0 1\n0.5 1\n1 1\n",
    );

    write(
        "ktx2_round_trip",
        "small",
        &(0..64).map(|i| (i * 37 % 256) as u8).collect::<Vec<_>>(),
    );
    write(
        "ktx2_round_trip",
        "zstd",
        &[5, 3, 1, 200, 10, 90, 128, 128, 255, 0, 77],
    );

    let mut capi = vec![0u8; 152];
    capi[0] = 16;
    capi[8] = 12;
    for k in 0..5 {
        capi[16 + 16 * k] = 1 | (3 << 1); // RGB8, packed rows
    }
    write("capi_material", "rgb8", &capi);
    capi[16] = 1 | (3 << 1) | 2; // an overflowing stride on the color image
    capi[17] = 2;
    write("capi_material", "overflow", &capi);
}
