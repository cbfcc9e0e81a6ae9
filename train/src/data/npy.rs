//! The `.npy` array format (numpy's `format.py`): magic, version, a Python-dict header, raw data.

use nsr_sdf::Vec3;

use super::DataErrorKind;

/// An (N, 3) float array from `.npy` bytes as points; f4 and f8 in either byte order and C or
/// Fortran order are accepted, anything else is a dtype or shape error.
pub fn parse_points(bytes: &[u8]) -> Result<Vec<Vec3>, DataErrorKind> {
    let (header, data) = split_header(bytes)?;
    let layout = Layout::of(&header)?;
    let need = layout.data_bytes();
    if (data.len() as u64) < need {
        return Err(DataErrorKind::Truncated(format!(
            "{} data bytes of the {need} that shape {} needs",
            data.len(),
            layout.shape
        )));
    }
    if data.len() as u64 > need {
        return Err(malformed(&format!("{} bytes after the data of shape {}", data.len() as u64 - need, layout.shape)));
    }
    let Layout { big, width, fortran, n, .. } = layout;
    let value = |k: usize| -> f32 {
        let b = &data[k * width..(k + 1) * width];
        match (width, big) {
            (4, false) => f32::from_le_bytes(b.try_into().unwrap()),
            (4, true) => f32::from_be_bytes(b.try_into().unwrap()),
            (_, false) => f64::from_le_bytes(b.try_into().unwrap()) as f32,
            (_, true) => f64::from_be_bytes(b.try_into().unwrap()) as f32,
        }
    };
    // C order stores row i at 3i..3i+3; Fortran order stores column c at c n..(c + 1) n.
    let at = |i: usize, c: usize| if fortran { value(c * n + i) } else { value(i * 3 + c) };
    Ok((0..n).map(|i| Vec3::new(at(i, 0), at(i, 1), at(i, 2))).collect())
}

/// How long the file whose first bytes are `prefix` (its whole header, at least) is in total, from the header
/// alone: its own length, then the dtype and shape. A streaming reader (the npz archive's) reads no further than
/// this, whatever the container claims; a prefix that is no header gives the error [`parse_points`] would.
pub(crate) fn file_len(prefix: &[u8]) -> Result<u64, DataErrorKind> {
    let (header, data) = split_header(prefix)?;
    Ok((prefix.len() - data.len()) as u64 + Layout::of(&header)?.data_bytes())
}

fn malformed(what: &str) -> DataErrorKind {
    DataErrorKind::Malformed(format!("npy {what}"))
}

/// Where the header dict of a file starting with `prefix` ends, or `None` while the length field is cut off.
pub(crate) fn header_end(prefix: &[u8]) -> Result<Option<usize>, DataErrorKind> {
    const MAGIC: &[u8] = b"\x93NUMPY";
    let known = prefix.len().min(MAGIC.len());
    if prefix[..known] != MAGIC[..known] {
        return Err(malformed("magic string missing (not an .npy array)"));
    }
    let (len, start) = match prefix.get(6) {
        None => return Ok(None),
        Some(1) if prefix.len() >= 10 => (u16::from_le_bytes([prefix[8], prefix[9]]) as usize, 10),
        Some(2 | 3) if prefix.len() >= 12 => (u32::from_le_bytes(prefix[8..12].try_into().unwrap()) as usize, 12),
        Some(1..=3) => return Ok(None),
        Some(v) => return Err(malformed(&format!("version {v} is not 1, 2 or 3"))),
    };
    // numpy itself refuses headers over 10 000 bytes unless told otherwise; 1 MiB is past any real one.
    if len > MAX_HEADER_BYTES {
        return Err(malformed(&format!("header claims {len} bytes (at most {MAX_HEADER_BYTES})")));
    }
    Ok(Some(start + len))
}

/// The longest header dict read.
const MAX_HEADER_BYTES: usize = 1 << 20;

/// The header dict text and the data after it.
fn split_header(bytes: &[u8]) -> Result<(String, &[u8]), DataErrorKind> {
    let Some(end) = header_end(bytes)? else {
        return Err(DataErrorKind::Truncated(format!("{} bytes, too short for an npy header", bytes.len())));
    };
    let start = if bytes[6] == 1 { 10 } else { 12 };
    if bytes.len() < end {
        return Err(DataErrorKind::Truncated(format!(
            "npy header of {} bytes cut off at {}",
            end - start,
            bytes.len() - start
        )));
    }
    let header = std::str::from_utf8(&bytes[start..end]).map_err(|_| malformed("header is not text"))?;
    Ok((header.to_string(), &bytes[end..]))
}

/// What the header dict says about the data: byte order, element width, order and the number of rows.
struct Layout {
    big: bool,
    width: usize,
    fortran: bool,
    n: usize,
    /// The shape as written, for messages.
    shape: String,
}

impl Layout {
    fn of(header: &str) -> Result<Self, DataErrorKind> {
        let descr = field(header, "descr").ok_or_else(|| malformed("header has no 'descr'"))?;
        let descr = descr.trim_matches(|c| c == '\'' || c == '"');
        let (big, width) = match descr {
            "<f4" | "=f4" => (false, 4),
            ">f4" => (true, 4),
            "<f8" | "=f8" => (false, 8),
            ">f8" => (true, 8),
            other => return Err(DataErrorKind::Dtype(format!("'{other}' (expected float32 or float64)"))),
        };
        let fortran = match field(header, "fortran_order").as_deref() {
            Some("False") => false,
            Some("True") => true,
            _ => return Err(malformed("header has no boolean 'fortran_order'")),
        };
        let shape = field(header, "shape").ok_or_else(|| malformed("header has no 'shape'"))?;
        let dims: Vec<usize> = shape
            .trim_matches(|c| c == '(' || c == ')')
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<usize>().map_err(|_| malformed(&format!("shape {shape} is not a tuple of integers"))))
            .collect::<Result<_, _>>()?;
        let n = match dims[..] {
            [n, 3] => n,
            _ => return Err(DataErrorKind::Shape(format!("{shape} (expected (N, 3))"))),
        };
        Ok(Self { big, width, fortran, n, shape })
    }

    /// The data's length in bytes (u64 so that a shape of 1e18 rows is a length to compare, not an overflow).
    fn data_bytes(&self) -> u64 {
        (self.n as u64).saturating_mul(3 * self.width as u64)
    }
}

/// The value text of `key` in a header like `{'descr': '<f4', 'fortran_order': False, 'shape': (3, 3), }`.
fn field(header: &str, key: &str) -> Option<String> {
    let pat = format!("'{key}':");
    let rest = header[header.find(&pat)? + pat.len()..].trim_start();
    let end = if rest.starts_with('(') {
        rest.find(')')? + 1
    } else if let Some(q) = rest.strip_prefix('\'') {
        q.find('\'')? + 2
    } else {
        rest.find([',', '}']).unwrap_or(rest.len())
    };
    Some(rest[..end].trim().to_string())
}

/// The bytes of a version-1 `.npy` file holding `rows` as a little-endian float32 (N, 3) array
/// (what `numpy.save` writes); used to write test fixtures and point-cloud exports.
pub fn encode_points(rows: &[Vec3]) -> Vec<u8> {
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, 3), }}", rows.len());
    // Pad with spaces so magic + version + length + header + newline is a multiple of 64 bytes.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    for p in rows {
        p.iter().for_each(|c| out.extend(c.to_le_bytes()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_header_fields() {
        let pts = vec![Vec3::new(1.0, -2.0, 3.5), Vec3::new(0.25, 0.0, -1e-3)];
        assert_eq!(parse_points(&encode_points(&pts)).unwrap(), pts);
        assert_eq!(field("{'descr': '<f4', 'fortran_order': False, 'shape': (7, 3), }", "shape").unwrap(), "(7, 3)");
    }

    /// Hand-built header for other dtypes and orders.
    fn npy(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
        let f = if fortran { "True" } else { "False" };
        let h = format!("{{'descr': '{descr}', 'fortran_order': {f}, 'shape': {shape}, }}\n");
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend((h.len() as u16).to_le_bytes());
        out.extend(h.as_bytes());
        out.extend(data);
        out
    }

    #[test]
    fn big_endian_f8_in_fortran_order() {
        // Columns x = (1, 2), y = (3, 4), z = (5, 6) stored column after column.
        let data: Vec<u8> = [1.0f64, 2.0, 3.0, 4.0, 5.0, 6.0].iter().flat_map(|v| v.to_be_bytes()).collect();
        let pts = parse_points(&npy(">f8", true, "(2, 3)", &data)).unwrap();
        assert_eq!(pts, vec![Vec3::new(1.0, 3.0, 5.0), Vec3::new(2.0, 4.0, 6.0)]);
    }

    #[test]
    fn bad_arrays_say_why() {
        let f4 = |n: usize| vec![0u8; n * 12];
        assert!(matches!(parse_points(&npy("<i4", false, "(2, 3)", &f4(2))), Err(DataErrorKind::Dtype(_))));
        assert!(matches!(parse_points(&npy("<f4", false, "(2, 2)", &f4(2))), Err(DataErrorKind::Shape(_))));
        assert!(matches!(parse_points(&npy("<f4", false, "(6,)", &f4(2))), Err(DataErrorKind::Shape(_))));
        assert!(matches!(parse_points(&npy("<f4", false, "(2, 3)", &f4(1))), Err(DataErrorKind::Truncated(_))));
        assert!(matches!(parse_points(b"PK\x03\x04 not npy"), Err(DataErrorKind::Malformed(_))));
        let full = encode_points(&[Vec3::zeros()]);
        assert!(matches!(parse_points(&full[..20]), Err(DataErrorKind::Truncated(_))));
    }
}
