//! The C ABI from several threads: separate contexts in parallel, and one
//! context shared by two threads (calls are serialised by the context), on
//! contexts that require the validation layer. Results must equal a
//! single-thread run bit for bit. And the CPU backend's context, which
//! must give the Vulkan result within the backends' tolerance.

use std::ffi::c_void;

use matmip::capi::*;

const SIZE: u32 = 64;

fn ok(status: MatmipStatus, what: &str) {
    // SAFETY: the last error is a valid C string.
    let message = unsafe { std::ffi::CStr::from_ptr(matmip_last_error_message()) }
        .to_string_lossy()
        .into_owned();
    assert_eq!(status, MatmipStatus::Success, "{what}: {message}");
}

/// A Vulkan context that requires the validation layer.
fn context() -> usize {
    context_on(1)
}

/// A context on `backend` (1: Vulkan, 2: the CPU backend).
fn context_on(backend: u32) -> usize {
    let options = MatmipContextOptions {
        validation: 1,
        device: std::ptr::null(),
        backend,
    };
    let mut ctx = std::ptr::null_mut();
    // SAFETY: valid options and out pointer.
    ok(
        unsafe { matmip_context_create(&options, &mut ctx) },
        "context",
    );
    ctx as usize
}

/// A material from memory, MIPNet mips, and the tensors of levels 1-4 as floats.
fn run(ctx: usize, seed: u8) -> Vec<f32> {
    let normal: Vec<u8> = (0..SIZE * SIZE)
        .flat_map(|i| [(i as u8).wrapping_mul(seed), 128, 220])
        .collect();
    let none = MatmipImage {
        data: std::ptr::null(),
        row_stride: 0,
        format: 0,
    };
    let desc = MatmipMaterialDesc {
        width: SIZE,
        height: SIZE,
        base_color: none,
        normal: MatmipImage {
            data: normal.as_ptr().cast(),
            row_stride: SIZE as usize * 3,
            format: MatmipPixelFormat::Rgb8Unorm as u32,
        },
        roughness: none,
        metallic: none,
        height_map: none,
        normal_convention: 0,
    };
    let (mut material, mut pyramid) = (std::ptr::null_mut(), std::ptr::null_mut());
    // SAFETY: the descriptor's image holds SIZE rows of its stride; out pointers are valid.
    unsafe {
        ok(matmip_material_create(&desc, &mut material), "material");
        ok(
            matmip_pyramid_generate(
                ctx as *const MatmipContext,
                material,
                MatmipFilter::Mipnet as u32,
                MatmipBrdf::Ggx as u32,
                std::ptr::null(),
                None,
                std::ptr::null_mut::<c_void>(),
                &mut pyramid,
            ),
            "pyramid",
        );
    }
    let mut tensors = vec![];
    for level in 1..=4 {
        let side = (SIZE >> level) as usize;
        let mut tensor = vec![0.0f32; side * side * 3];
        // SAFETY: `tensor` holds side * side * 12 bytes.
        ok(
            unsafe {
                matmip_pyramid_read(
                    pyramid,
                    level,
                    MatmipMap::Tensor as u32,
                    MatmipPixelFormat::Rgb32Float as u32,
                    tensor.as_mut_ptr().cast(),
                    side * 12,
                    tensor.len() * 4,
                )
            },
            "read",
        );
        tensors.extend(tensor);
    }
    ok(matmip_pyramid_destroy(pyramid), "destroy pyramid");
    ok(matmip_material_destroy(material), "destroy material");
    tensors
}

#[test]
fn separate_and_shared_contexts_across_threads() {
    let ctx = context();
    let expected: Vec<Vec<f32>> = (1..=2).map(|s| run(ctx, s)).collect();
    // Separate contexts, in parallel.
    let separate: Vec<Vec<f32>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (1..=2u8)
            .map(|s| {
                scope.spawn(move || {
                    let own = context();
                    let out = run(own, s);
                    ok(
                        matmip_context_destroy(own as *mut MatmipContext),
                        "destroy context",
                    );
                    out
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("thread"))
            .collect()
    });
    assert_eq!(separate, expected, "separate contexts on two threads");
    // One context shared by two threads.
    let shared: Vec<Vec<f32>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (1..=2u8)
            .map(|s| scope.spawn(move || run(ctx, s)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("thread"))
            .collect()
    });
    assert_eq!(shared, expected, "one context shared by two threads");
    ok(
        matmip_context_destroy(ctx as *mut MatmipContext),
        "destroy context",
    );
    assert_eq!(
        matmip_context_destroy(ctx as *mut MatmipContext),
        MatmipStatus::InvalidHandle
    );
}

#[test]
fn recording_into_an_image_needs_an_engines_context() {
    let ctx = context();
    let normal = vec![128u8; (SIZE * SIZE * 3) as usize];
    let none = MatmipImage {
        data: std::ptr::null(),
        row_stride: 0,
        format: 0,
    };
    let image = MatmipImage {
        data: normal.as_ptr().cast(),
        row_stride: SIZE as usize * 3,
        format: MatmipPixelFormat::Rgb8Unorm as u32,
    };
    let desc = MatmipMaterialDesc {
        width: SIZE,
        height: SIZE,
        base_color: none,
        normal: image,
        roughness: none,
        metallic: none,
        height_map: none,
        normal_convention: 0,
    };
    let (mut material, mut pyramid, mut upload) = (
        std::ptr::null_mut(),
        std::ptr::null_mut(),
        std::ptr::null_mut(),
    );
    // SAFETY: valid descriptor and out pointers; the command buffer and image
    // are dangling on purpose: the call must refuse before touching them.
    unsafe {
        ok(matmip_material_create(&desc, &mut material), "material");
        ok(
            matmip_pyramid_generate(
                ctx as *const MatmipContext,
                material,
                MatmipFilter::Box as u32,
                MatmipBrdf::Ggx as u32,
                std::ptr::null(),
                None,
                std::ptr::null_mut::<c_void>(),
                &mut pyramid,
            ),
            "pyramid",
        );
        let mut format = 0;
        ok(
            matmip_map_vk_format(MatmipMap::Roughness as u32, &mut format),
            "format",
        );
        let status = matmip_pyramid_record_image(
            ctx as *const MatmipContext,
            pyramid,
            MatmipMap::Roughness as u32,
            0,
            1,
            format,
            0x10 as *mut c_void,
            0x20,
            &mut upload,
        );
        assert_eq!(status, MatmipStatus::InvalidArgument);
    }
    ok(matmip_pyramid_destroy(pyramid), "destroy pyramid");
    ok(matmip_material_destroy(material), "destroy material");
    ok(
        matmip_context_destroy(ctx as *mut MatmipContext),
        "destroy context",
    );
}

#[test]
fn the_cpu_backend_gives_the_vulkan_result() {
    let (vulkan, cpu) = (context(), context_on(2));
    for seed in 1..=2 {
        let (a, b) = (run(vulkan, seed), run(cpu, seed));
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max);
        // The backends' tolerance (tests/tests/mipnet.rs): the same f32 maths, summed in other orders.
        assert!(worst <= 1e-4, "seed {seed}: max difference {worst}");
    }
    let options = MatmipContextOptions {
        validation: 0,
        device: std::ptr::null(),
        backend: 3,
    };
    let mut ctx = std::ptr::null_mut();
    // SAFETY: valid options and out pointer.
    let status = unsafe { matmip_context_create(&options, &mut ctx) };
    assert_eq!(status, MatmipStatus::InvalidArgument, "unknown backend 3");
    for c in [vulkan, cpu] {
        ok(
            matmip_context_destroy(c as *mut MatmipContext),
            "destroy context",
        );
    }
}
