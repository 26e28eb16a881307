//! `matmip_pyramid_write_ktx2`: a pyramid's map as one KTX2 file through the
//! C ABI, plain texels or UASTC (KHR_texture_basisu), read back with the
//! `ktx2` crate; bad arguments give their statuses and leave no file.

use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};

use matmip::capi::*;

fn message() -> String {
    // SAFETY: the last error is a valid C string.
    unsafe { CStr::from_ptr(matmip_last_error_message()) }
        .to_string_lossy()
        .into_owned()
}

fn ok(status: MatmipStatus) {
    assert_eq!(status, MatmipStatus::Success, "{}", message());
}

#[test]
fn a_pyramid_s_maps_as_raw_and_uastc_ktx2_files() {
    let dir = tempfile::tempdir().unwrap();
    let sample = CString::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/data/bricks"
    ))
    .unwrap();
    let options = MatmipContextOptions {
        validation: 1,
        device: null(),
        backend: 2,
    };
    let (mut ctx, mut material, mut pyramid) = (null_mut(), null_mut(), null_mut());
    // SAFETY: valid pointers throughout; the handles are destroyed at the end.
    unsafe {
        ok(matmip_context_create(&options, &mut ctx));
        ok(matmip_material_load_folder(sample.as_ptr(), &mut material));
        ok(matmip_pyramid_generate(
            ctx,
            material,
            MatmipFilter::Box as u32,
            MatmipBrdf::Ggx as u32,
            null(),
            None,
            null_mut(),
            &mut pyramid,
        ));
        for (encoding, format) in [
            (MatmipKtx2Encoding::Raw, Some(43)),
            (MatmipKtx2Encoding::Uastc, None),
        ] {
            for zstd in [0, 1] {
                let path = dir
                    .path()
                    .join(format!("basecolor-{encoding:?}-{zstd}.ktx2"));
                let c_path = CString::new(path.to_str().unwrap()).unwrap();
                ok(matmip_pyramid_write_ktx2(
                    pyramid,
                    MatmipMap::BaseColor as u32,
                    c_path.as_ptr(),
                    encoding as u32,
                    zstd,
                ));
                let bytes = std::fs::read(&path).unwrap();
                let reader = ktx2::Reader::new(&bytes[..]).unwrap();
                let header = reader.header();
                assert_eq!(header.format.map(|f| f.value()), format, "{encoding:?}");
                assert_eq!((header.pixel_width, header.level_count), (384, 9));
                assert_eq!(header.supercompression_scheme.is_some(), zstd == 1);
            }
        }
        let path = CString::new(dir.path().join("x.ktx2").to_str().unwrap()).unwrap();
        let map = MatmipMap::Normal as u32;
        let bad = [
            (
                matmip_pyramid_write_ktx2(pyramid, map, path.as_ptr(), 7, 0),
                MatmipStatus::InvalidArgument,
            ),
            (
                matmip_pyramid_write_ktx2(pyramid, 99, path.as_ptr(), 0, 0),
                MatmipStatus::InvalidArgument,
            ),
            (
                matmip_pyramid_write_ktx2(pyramid, map, null(), 0, 0),
                MatmipStatus::NullPointer,
            ),
            (
                matmip_pyramid_write_ktx2(null(), map, path.as_ptr(), 0, 0),
                MatmipStatus::InvalidHandle,
            ),
        ];
        for (i, (status, expected)) in bad.into_iter().enumerate() {
            assert_eq!(status, expected, "case {i}: {}", message());
        }
        assert!(!dir.path().join("x.ktx2").exists());
        let missing =
            CString::new(dir.path().join("no/such/folder.ktx2").to_str().unwrap()).unwrap();
        let status = matmip_pyramid_write_ktx2(pyramid, map, missing.as_ptr(), 1, 0);
        assert_eq!(status, MatmipStatus::Output, "{}", message());
        assert!(message().contains("folder.ktx2"), "{}", message());
        ok(matmip_pyramid_destroy(pyramid));
        ok(matmip_material_destroy(material));
        ok(matmip_context_destroy(ctx));
    }
}
