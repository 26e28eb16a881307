//! The pipeline cache on disk: the driver's blob behind a header of our own
//! (magic, length, CRC-32), so that a damaged file is dropped before the
//! driver sees it, saved with [`write_atomically`], whose temporary names
//! are unique to each writer, so that processes and contexts saving the
//! same cache side by side never write into one file.

use std::path::Path;

use crate::material::write_atomically;

const MAGIC: &[u8; 8] = b"MMPCACHE";
const HEADER: usize = MAGIC.len() + 8 + 4;

/// The driver's blob in `path`, or nothing when the file is missing, of
/// another format, or does not match its length and checksum.
pub(crate) fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path)
        .ok()
        .and_then(|bytes| unwrap(&bytes).map(<[u8]>::to_vec))
        .unwrap_or_default()
}

/// Saves `blob` to `path` (best effort: a cache that cannot be written is
/// rebuilt next time).
pub(crate) fn write(path: &Path, blob: &[u8]) {
    let _ = write_atomically(path, &wrap(blob));
}

fn wrap(blob: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + blob.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(blob.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(blob).to_le_bytes());
    out.extend_from_slice(blob);
    out
}

fn unwrap(bytes: &[u8]) -> Option<&[u8]> {
    let (header, blob) = bytes.split_at_checked(HEADER)?;
    let (magic, rest) = header.split_at(MAGIC.len());
    let (length, crc) = rest.split_at(8);
    let length = u64::from_le_bytes(length.try_into().ok()?);
    let crc = u32::from_le_bytes(crc.try_into().ok()?);
    (magic == MAGIC && length == blob.len() as u64 && crc == crc32fast::hash(blob)).then_some(blob)
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::{AtomicBool, Ordering};

    use super::*;

    #[test]
    fn a_saved_blob_reads_back_and_a_damaged_one_is_dropped() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("pipelines.bin");
        let blob: Vec<u8> = (0..5000u32).map(|i| (i * 7 % 251) as u8).collect();
        write(&path, &blob);
        assert_eq!(read(&path), blob);
        let saved = std::fs::read(&path).expect("the file");
        // Torn (a shorter write over a longer one), flipped, or the bare blob of an older build.
        let mut flipped = saved.clone();
        flipped[HEADER + 100] ^= 1;
        for damaged in [&saved[..saved.len() - 1], &flipped[..], &blob[..]] {
            std::fs::write(&path, damaged).expect("write");
            assert!(read(&path).is_empty());
        }
        assert!(read(&dir.path().join("missing.bin")).is_empty());
        // Only the cache itself is left: no temporaries.
        write(&path, &blob);
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("dir")
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(names, ["pipelines.bin"]);
    }

    #[test]
    fn writers_side_by_side_never_leave_a_torn_cache() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("pipelines.bin");
        let blobs: Vec<Vec<u8>> = (1..=8u8).map(|k| vec![k; 100_000 * k as usize]).collect();
        let done = AtomicBool::new(false);
        let (mut reads, mut torn) = (0, 0);
        std::thread::scope(|s| {
            let writers: Vec<_> = blobs
                .iter()
                .map(|blob| {
                    let path = &path;
                    s.spawn(move || (0..16).for_each(|_| write(path, blob)))
                })
                .collect();
            let reader = s.spawn(|| {
                // Once a cache exists, every read must find one writer's whole blob.
                while !done.load(Ordering::Relaxed) {
                    if path.exists() {
                        reads += 1;
                        torn += usize::from(!blobs.contains(&read(&path)));
                    }
                }
            });
            writers.into_iter().for_each(|w| w.join().expect("writer"));
            done.store(true, Ordering::Relaxed);
            reader.join().expect("reader");
        });
        assert!(
            reads > 0 && torn == 0,
            "{torn} of {reads} reads found a torn cache"
        );
    }
}
