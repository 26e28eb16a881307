//! Shared helpers of the headless Vulkan integration tests: every test runs
//! on a context with the validation layer required, and fails on any
//! validation message, including leak reports at teardown.

use matmip::{Context, ContextOptions, Material, Validation};

/// Options of a test context: validation required.
pub fn test_options() -> ContextOptions {
    ContextOptions {
        validation: Validation::Required,
        ..ContextOptions::default()
    }
}

/// Runs `f` on a fresh validated context, then tears it down and fails if
/// the validation layer reported anything.
pub fn with_context<T>(options: ContextOptions, f: impl FnOnce(&Context) -> T) -> T {
    let ctx = Context::new(&options).expect("a Vulkan device (lavapipe) with the validation layer");
    assert!(
        ctx.validation_enabled(),
        "the validation layer must be active in tests"
    );
    let log = ctx.validation_log();
    let out = f(&ctx);
    drop(ctx);
    let messages = log.messages();
    assert!(
        messages.is_empty(),
        "validation reported {} message(s):\n{}",
        messages.len(),
        messages.join("\n")
    );
    out
}

/// Largest absolute difference between two materials over every channel.
pub fn max_difference(a: &Material, b: &Material) -> f32 {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "level sizes differ"
    );
    let mut d = 0.0f32;
    for i in 0..a.texels() {
        for k in 0..3 {
            d = d.max((a.base_color[i][k] - b.base_color[i][k]).abs());
            d = d.max((a.normal[i][k] - b.normal[i][k]).abs());
        }
        let (s, t) = (a.roughness[i], b.roughness[i]);
        d = d
            .max((s.a - t.a).abs())
            .max((s.b - t.b).abs())
            .max((s.c - t.c).abs());
        d = d.max((a.metallic[i] - b.metallic[i]).abs());
        d = d.max((a.height_map[i] - b.height_map[i]).abs());
    }
    d
}
