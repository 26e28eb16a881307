//! The validation layer is live in tests: a deliberate misuse is reported
//! with the name of the buffer involved, and a clean run reports nothing (no
//! leaks at teardown).

use matmip::gpu::{push_words, Batch, Buffer, BufferRange};
use matmip::mip::DOWNSAMPLE;
use matmip::Context;
use matmip_tests::test_options;

#[test]
fn a_deliberate_misuse_is_reported() {
    let ctx = Context::new(&test_options()).expect("context");
    let log = ctx.validation_log();
    let buffer = Buffer::upload(&ctx, "small probe", &[[0.0f32; 4]; 4]).expect("upload");
    let kernel = ctx.kernel(&DOWNSAMPLE).expect("kernel");
    // A descriptor range past the end of the buffer: invalid usage the layer must catch.
    let bad = BufferRange {
        buffer: &buffer,
        offset: 0,
        size: 1 << 20,
    };
    let mut batch = Batch::new(&ctx, 0).expect("batch");
    let push = push_words(&[2, 2, 1, 1, 0, 1, 0, 0, 0, 1]);
    batch
        .dispatch(&kernel, &[bad; 6], &push, [1, 1, 1])
        .expect("recording succeeds; validation reports");
    drop(batch);
    drop(kernel);
    drop(buffer);
    drop(ctx);
    let messages = log.messages();
    assert!(
        messages
            .iter()
            .any(|m| m.contains("VUID-VkDescriptorBufferInfo-range")),
        "expected a range VUID, got {messages:?}"
    );
    assert!(
        messages.iter().any(|m| m.contains("small probe")),
        "the message names the buffer: {messages:?}"
    );
}

#[test]
fn a_clean_run_reports_nothing() {
    matmip_tests::with_context(test_options(), |ctx| {
        let data: Vec<[f32; 4]> = (0..1000).map(|i| [i as f32; 4]).collect();
        let mut b = Buffer::upload(ctx, "round trip", &data).expect("upload");
        assert_eq!(b.download::<[f32; 4]>(ctx, 1000).expect("download"), data);
    });
}
