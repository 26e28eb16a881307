//! AFL++ entry point of the `gltf` fuzz target (tests/fuzz/src/lib.rs).
fn main() {
    afl::fuzz!(|data: &[u8]| matmip_fuzz::gltf(data));
}
