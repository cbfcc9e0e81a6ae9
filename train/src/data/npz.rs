//! `.npz` archives: a zip of `.npy` arrays named `<key>.npy` (stored or deflated).

use std::io::{Read, Seek};

use nsr_sdf::Vec3;
use zip::ZipArchive;
use zip::result::ZipError;

use super::{DataErrorKind, npy};

/// The (N, 3) array under `key` in an npz archive.
pub fn read_points<R: Read + Seek>(reader: R, key: &str) -> Result<Vec<Vec3>, DataErrorKind> {
    let mut zip = ZipArchive::new(reader).map_err(zip_error)?;
    let name = format!("{key}.npy");
    if zip.index_for_name(&name).is_none() {
        let mut keys: Vec<String> =
            zip.file_names().filter_map(|n| n.ok()).map(|n| n.strip_suffix(".npy").unwrap_or(&n).to_string()).collect();
        keys.sort();
        let available = if keys.is_empty() { "nothing".to_string() } else { keys.join(", ") };
        return Err(DataErrorKind::MissingKey { key: key.to_string(), available });
    }
    let mut entry = zip.by_name(&name).map_err(zip_error)?;
    // Neither the archive's record of the size nor the array's header is trusted with an allocation: bytes are
    // read as they come (a deflate stream can unpack to 1000x its size), first the header, then no further than
    // one byte past the end the header implies, so trailing data is still reported.
    let cut = |e: std::io::Error| DataErrorKind::Truncated(format!("array '{key}' cannot be read whole: {e}"));
    let mut bytes = Vec::new();
    let mut read_to = |bytes: &mut Vec<u8>, len: u64| {
        (&mut entry).take(len.saturating_sub(bytes.len() as u64)).read_to_end(bytes).map(drop).map_err(cut)
    };
    read_to(&mut bytes, 12)?;
    let Some(header_end) = npy::header_end(&bytes)? else { return npy::parse_points(&bytes) };
    read_to(&mut bytes, header_end as u64)?;
    let total = npy::file_len(&bytes)?;
    read_to(&mut bytes, total.saturating_add(1))?;
    npy::parse_points(&bytes)
}

fn zip_error(e: ZipError) -> DataErrorKind {
    match e {
        ZipError::Io(io) => DataErrorKind::Io(io),
        // A cut-off archive loses its central directory, which is at the end.
        other => DataErrorKind::Malformed(format!("not an npz (zip) archive, or truncated: {other}")),
    }
}
