//! AFL++ entry point of the `grid` fuzz target (tests/fuzz/src/lib.rs).
fn main() {
    afl::fuzz!(|data: &[u8]| matmip_fuzz::grid(data));
}
