//! The device's measured FMA throughput (`shaders/fma_peak.comp`), the
//! yardstick for the GFLOP/s that kernels such as MIPNet reach.

use super::{push_words, spirv, Batch, Buffer, BufferRange, Context, KernelSpec};
use crate::error::Result;

/// `shaders/fma_peak.comp`.
pub static FMA_PEAK: KernelSpec = KernelSpec::linear("fma_peak", spirv::FMA_PEAK, 1, 12);

/// Independent FMA chains per invocation.
const CHAINS: u64 = 12;

/// Per-invocation sums of `shaders/fma_peak.comp` (its CPU reference).
pub fn fma_peak_cpu(invocations: u32, iterations: u32, scale: f32, offset: f32) -> Vec<f32> {
    (0..invocations)
        .map(|id| {
            let start = (id % 1024) as f32 * (1.0 / 1024.0);
            let mut v: [f32; 12] =
                std::array::from_fn(|j| start + (j % 4) as f32 * 0.1 + (j / 4) as f32 * 0.4);
            for _ in 0..iterations {
                v.iter_mut().for_each(|x| *x = x.mul_add(scale, offset));
            }
            let t: [f32; 4] = std::array::from_fn(|j| v[j] + v[4 + j] + v[8 + j]);
            (t[0] + t[1]) + (t[2] + t[3])
        })
        .collect()
}

/// Runs the kernel over `invocations` (a multiple of 64) and returns the
/// sums and the GPU milliseconds of the dispatch.
pub fn fma_peak_gpu(
    ctx: &Context,
    invocations: u32,
    iterations: u32,
    scale: f32,
    offset: f32,
) -> Result<(Vec<f32>, f64)> {
    let kernel = ctx.kernel(&FMA_PEAK)?;
    let mut out = Buffer::upload(ctx, "fma sums", &vec![0.0f32; invocations as usize])?;
    let mut batch = Batch::new(ctx, 2)?;
    batch.mark("start");
    let push = push_words(&[iterations, scale.to_bits(), offset.to_bits()]);
    batch.dispatch(
        &kernel,
        &[BufferRange::whole(&out)],
        &push,
        [invocations.div_ceil(64), 1, 1],
    )?;
    batch.mark("fma");
    let clock = std::time::Instant::now();
    let spans = batch.submit_and_wait()?;
    // Without timestamps, the wall clock of the submission.
    let ms = if spans.is_empty() {
        clock.elapsed().as_secs_f64() * 1e3
    } else {
        spans.iter().map(|s| s.milliseconds).sum()
    };
    Ok((out.download(ctx, invocations as usize)?, ms))
}

/// Measured peak in GFLOP/s (an FMA counts 2): the best of three runs of a
/// dispatch of `invocations` x `iterations` steps.
pub fn measure_fma_peak(ctx: &Context, invocations: u32, iterations: u32) -> Result<f64> {
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        best = best.min(fma_peak_gpu(ctx, invocations, iterations, 0.999, 1e-3)?.1);
    }
    Ok(invocations as f64 * iterations as f64 * CHAINS as f64 * 2.0 / (best * 1e-3) / 1e9)
}
