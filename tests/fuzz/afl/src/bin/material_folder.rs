//! AFL++ entry point of the `material_folder` fuzz target (tests/fuzz/src/lib.rs).
fn main() {
    afl::fuzz!(|data: &[u8]| matmip_fuzz::material_folder(data));
}
