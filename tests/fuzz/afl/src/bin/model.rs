//! AFL++ entry point of the `model` fuzz target (tests/fuzz/src/lib.rs).
fn main() {
    afl::fuzz!(|data: &[u8]| matmip_fuzz::model(data));
}
