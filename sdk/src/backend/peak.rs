//! The CPU's measured f32 ceiling: a large SGEMM on every core with the same
//! GEMM the CPU backend uses, the yardstick for its GFLOP/s (as
//! [`crate::gpu::measure_fma_peak`] is for a Vulkan device).

use std::time::Instant;

use rayon::prelude::*;

/// GFLOP/s of `n x n x n` SGEMMs, one per rayon thread (each on its own
/// matrices, so the threads do not share cache lines), best of `runs`.
pub fn measure_cpu_peak(n: usize, runs: usize) -> f64 {
    let threads = rayon::current_num_threads();
    let mut work: Vec<[Vec<f32>; 3]> = (0..threads)
        .map(|t| {
            let fill = |s: usize| {
                (0..n * n)
                    .map(|i| ((i * 7 + s + t) % 13) as f32 * 0.01)
                    .collect()
            };
            [fill(1), fill(2), vec![0.0; n * n]]
        })
        .collect();
    let mut best = f64::INFINITY;
    for _ in 0..runs.max(1) {
        let clock = Instant::now();
        work.par_iter_mut().for_each(|[a, b, c]| {
            // SAFETY: three distinct n x n row-major matrices.
            unsafe {
                gemm::gemm(
                    n,
                    n,
                    n,
                    c.as_mut_ptr(),
                    1,
                    n as isize,
                    false,
                    a.as_ptr(),
                    1,
                    n as isize,
                    b.as_ptr(),
                    1,
                    n as isize,
                    0.0,
                    1.0,
                    false,
                    false,
                    false,
                    gemm::Parallelism::None,
                );
            }
        });
        best = best.min(clock.elapsed().as_secs_f64());
    }
    std::hint::black_box(&work);
    2.0 * (n * n * n * threads) as f64 / best / 1e9
}
