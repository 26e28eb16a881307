//! `matmip-train` refuses arguments that cannot train, with exit 2 and a
//! message naming the argument, before it loads any data.

use std::process::Command;

fn refused(args: &[&str], names: &str) {
    let out = std::env::temp_dir().join(format!("matmip-train-cli-{}", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_matmip-train"))
        .arg("--out")
        .arg(&out)
        // One step, should a refusal go missing: the test then fails after that
        // step and its validation instead of running a default 10 000-step job.
        .args(["--steps", "1", "--per-pattern", "1", "--size", "64"])
        .args(args)
        .output()
        .expect("run matmip-train");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(stderr.contains(names), "{args:?}: {stderr}");
    assert!(!out.exists(), "{args:?} wrote {}", out.display());
}

#[test]
fn arguments_that_cannot_train_are_exit_2() {
    refused(&["--loss-levels", "0"], "--loss-levels");
    // A second side, appended to the first: not a multiple of 32.
    refused(&["--size", "48"], "--size 48");
    refused(&["--adam-epsilon", "0"], "--adam-epsilon");
    refused(&["--adam-epsilon=-1e-8"], "--adam-epsilon");
    refused(&["--weight-decay=-0.1"], "--weight-decay");
    refused(&["--weight-decay", "inf"], "--weight-decay");
    refused(&["--relief", "0.5"], "--relief");
    refused(&["--roughness-scale", "0.5"], "--roughness-scale");
    refused(
        &["--roughness-scale", "2", "--distill-tiles", "4"],
        "--distill-tiles",
    );
    refused(
        &["--relative-to-box", "0.02", "--relative-terms", "0.1"],
        "--relative-terms",
    );
}
