//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The shared data directory: `$NSR_DATA`, else `<repo>/../shared/data`. `None` (after saying so
/// on stderr, so a skipped test is visible with `--nocapture`) when it is absent.
pub fn data_dir(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("NSR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("SKIPPED {test}: data directory {} not found (set NSR_DATA)", dir.display());
        None
    }
}

/// `png` with its IHDR claiming `w x h` (and the chunk's CRC recomputed, so the decoder reads the header).
pub fn claim_size(png: &mut [u8], w: u32, h: u32) {
    png[16..20].copy_from_slice(&w.to_be_bytes());
    png[20..24].copy_from_slice(&h.to_be_bytes());
    // CRC-32 (IEEE, reflected, polynomial 0xEDB88320) over the chunk type and data, bytes 12..29.
    let mut crc = !0u32;
    for &b in &png[12..29] {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    png[29..33].copy_from_slice(&(!crc).to_be_bytes());
}
