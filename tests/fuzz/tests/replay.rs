//! Replays every committed corpus input (`corpus/<target>/`, seeds and what
//! AFL++ kept) through its target: none may panic. CI runs this; fuzzing
//! itself is `scripts/fuzz run`.

use std::path::Path;

#[test]
fn every_corpus_input_runs_through_its_target() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus");
    for (name, target) in matmip_fuzz::TARGETS {
        let dir = root.join(name);
        let mut inputs: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.expect("a corpus entry").path())
            .collect();
        inputs.sort();
        assert!(!inputs.is_empty(), "{} has no inputs", dir.display());
        for input in &inputs {
            let bytes = std::fs::read(input).expect("a corpus file");
            let outcome = std::panic::catch_unwind(|| target(&bytes));
            assert!(outcome.is_ok(), "{name}: {} panicked", input.display());
        }
        println!("{name}: {} inputs", inputs.len());
    }
}
