//! AFL++ entry point of the `capi_material` fuzz target (tests/fuzz/src/lib.rs).
fn main() {
    afl::fuzz!(|data: &[u8]| matmip_fuzz::capi_material(data));
}
