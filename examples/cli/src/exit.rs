//! The CLI's exit codes: one table, the only place they are defined. The
//! README's table is checked against it by a test; the CLI tests exercise
//! every row but 1 (a bug, which no input should reach), 11 through a
//! device limit.

use matmip::ErrorKind;

/// An exit code, what it means, and the error kinds that give it.
pub struct ExitCode {
    pub code: u8,
    pub meaning: &'static str,
    pub kinds: &'static [ErrorKind],
}

/// Every exit code of `matmip`.
pub const EXIT_CODES: [ExitCode; 17] = [
    row(0, "success", &[]),
    row(1, "internal error (a bug in matmip; please report it)", &[ErrorKind::Internal]),
    row(2, "usage: an unknown option or a value out of its range (clap's message)", &[]),
    row(
        3,
        "an input path does not exist, or is a file where a folder is needed or the other way round",
        &[ErrorKind::NotFound, ErrorKind::NotAFolder, ErrorKind::NotAFile],
    ),
    row(4, "the folder holds no recognisable material map", &[ErrorKind::NoMaps]),
    row(5, "a file cannot be decoded (corrupt, truncated, unsupported)", &[ErrorKind::Decode]),
    row(
        6,
        "a map holds values matmip cannot use (NaN, Inf, a normal map that is not one)",
        &[ErrorKind::InvalidData],
    ),
    row(7, "the maps of a material differ in size", &[ErrorKind::SizeMismatch]),
    row(8, "a map's size is outside 1..=16384 per side", &[ErrorKind::BadSize]),
    row(9, "an output cannot be written (the previous output is kept whole)", &[ErrorKind::Output]),
    row(10, "no usable Vulkan device", &[ErrorKind::NoDevice]),
    row(
        11,
        "a Vulkan call failed, GPU memory ran out or the input exceeds a device limit",
        &[ErrorKind::Vulkan, ErrorKind::OutOfMemory, ErrorKind::DeviceLimit],
    ),
    row(12, "an argument is invalid for this input", &[ErrorKind::InvalidArgument]),
    row(13, "a MIPNet model file is unusable (the message names the file)", &[ErrorKind::Model]),
    row(14, "no contour found for a morph (the message suggests other channels)", &[ErrorKind::NoContours]),
    row(15, "a transport grid file is unusable", &[ErrorKind::Grid]),
    row(
        BATCH_FAILURES,
        "`matmip batch`: some materials failed (each is reported; all others were built or skipped)",
        &[],
    ),
];

/// The exit code of a batch in which some materials failed.
pub const BATCH_FAILURES: u8 = 16;

const fn row(code: u8, meaning: &'static str, kinds: &'static [ErrorKind]) -> ExitCode {
    ExitCode {
        code,
        meaning,
        kinds,
    }
}

/// The exit code of an error of `kind`.
pub fn code_of(kind: ErrorKind) -> u8 {
    EXIT_CODES
        .iter()
        .find(|row| row.kinds.contains(&kind))
        .map_or(1, |row| row.code)
}

/// The table as Markdown rows, as the README prints it.
pub fn markdown() -> String {
    let mut text = String::from("| code | meaning |\n|---|---|\n");
    for row in &EXIT_CODES {
        text.push_str(&format!("| {} | {} |\n", row.code, row.meaning));
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_error_kind_has_one_code() {
        for kind in ErrorKind::ALL {
            let rows = EXIT_CODES
                .iter()
                .filter(|r| r.kinds.contains(&kind))
                .count();
            assert_eq!(rows, 1, "{kind:?} is in {rows} rows");
        }
        for (i, row) in EXIT_CODES.iter().enumerate() {
            assert_eq!(row.code as usize, i, "codes are 0.. in order");
        }
    }

    #[test]
    fn the_readme_prints_this_table() {
        let readme = include_str!("../../../README.md");
        assert!(
            readme.contains(&markdown()),
            "README.md must hold the exit-code table exactly as `matmip exit-codes` prints it:\n{}",
            markdown()
        );
    }
}
