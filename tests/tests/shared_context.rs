//! One context shared by many threads, as an engine's job system uses it:
//! box and MIPNet pyramids recorded and submitted at the same time, under the
//! validation layer (whose thread-safety checks report any Vulkan object two
//! threads use at once). There must be no message, and every result must be
//! what a single thread computes, bit for bit.

use matmip::brdf::BrdfModel;
use matmip::material::procedural::{generate, Pattern};
use matmip::mip::{pyramid_gpu, Filter};
use matmip::mipnet::{self, GpuOptions, Model};
use matmip::{Context, Material};
use matmip_tests::{test_options, with_context};

const THREADS: u32 = 6;
const RUNS_PER_THREAD: u32 = 30;
const SIZE: u32 = 32;

/// Run `i` of any thread: alternately a box and a MIPNet chain of one of
/// four materials.
fn run(ctx: &Context, model: &Model, materials: &[Material], i: u32) -> Vec<Material> {
    let material = &materials[i as usize % materials.len()];
    if i.is_multiple_of(2) {
        pyramid_gpu(ctx, Filter::Box, material)
            .expect("box pyramid")
            .levels
    } else {
        mipnet::pyramid_gpu(ctx, model, material, &GpuOptions::default(), &mut |_, _| {})
            .expect("MIPNet pyramid")
            .levels
    }
}

#[test]
fn many_threads_share_one_context_without_a_validation_message() {
    let model = Model::builtin(BrdfModel::Ggx).expect("built-in model");
    let materials: Vec<Material> = [
        Pattern::Bricks,
        Pattern::Grooves,
        Pattern::Rock,
        Pattern::Noise,
    ]
    .iter()
    .map(|&p| generate(p, SIZE, SIZE, 7))
    .collect();
    with_context(test_options(), |ctx| {
        let expected: Vec<Vec<Material>> =
            (0..8).map(|i| run(ctx, &model, &materials, i)).collect();
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..THREADS)
                .map(|t| {
                    let (model, materials, expected) = (&model, &materials, &expected);
                    scope.spawn(move || {
                        for r in 0..RUNS_PER_THREAD {
                            let i = (t + r) % 8;
                            let levels = run(ctx, model, materials, i);
                            assert!(
                                levels == expected[i as usize],
                                "thread {t}, run {r}: differs from the single-thread result"
                            );
                        }
                    })
                })
                .collect();
            for h in handles {
                h.join().expect("worker thread");
            }
        });
    });
}
