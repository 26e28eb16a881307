//! AFL++ entry point of the `ktx2_round_trip` fuzz target (tests/fuzz/src/lib.rs).
fn main() {
    afl::fuzz!(|data: &[u8]| matmip_fuzz::ktx2_round_trip(data));
}
