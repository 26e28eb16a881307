//! The FMA micro-benchmark kernel computes what its CPU reference computes.

use matmip::gpu::{fma_peak_cpu, fma_peak_gpu};
use matmip_tests::{test_options, with_context};

#[test]
fn fma_peak_matches_its_cpu_reference() {
    let (invocations, iterations) = (64 * 64, 500);
    let cpu = fma_peak_cpu(invocations, iterations, 0.999, 1e-3);
    let (gpu, _) = with_context(test_options(), |ctx| {
        fma_peak_gpu(ctx, invocations, iterations, 0.999, 1e-3).expect("FMA kernel")
    });
    // The same 500-step chains in f32; the GPU may evaluate fma() as a
    // multiply and an add (GLSL allows it), so rounding drifts: relative 1e-4.
    for (i, (g, c)) in gpu.iter().zip(&cpu).enumerate() {
        assert!(
            (g - c).abs() <= 1e-4 * c.abs().max(1.0),
            "invocation {i}: GPU {g} vs CPU {c}"
        );
    }
}
