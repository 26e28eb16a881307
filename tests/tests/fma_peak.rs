//! The FMA micro-benchmark kernel computes what its CPU reference computes.

use matmip::gpu::{fma_peak_cpu, fma_peak_gpu};
use matmip_tests::{test_options, with_context};

#[test]
fn fma_peak_matches_its_cpu_reference() {
    let (invocations, iterations) = (64 * 64, 500);
    let cpu = fma_peak_cpu(invocations, iterations, 0.999, 1e-3);
    let (gpu, _) = with_context(test_options(), |ctx| fma_peak_gpu(ctx, invocations, iterations, 0.999, 1e-3).expect("FMA kernel"));
    // Both run the same fused multiply-adds in f32; the final sums may
    // associate differently: relative 1e-5.
    for (i, (g, c)) in gpu.iter().zip(&cpu).enumerate() {
        assert!((g - c).abs() <= 1e-5 * c.abs().max(1.0), "invocation {i}: GPU {g} vs CPU {c}");
    }
}
