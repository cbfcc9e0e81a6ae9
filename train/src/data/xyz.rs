//! `.xyz` text: one point per line, `x y z` or `x y z nx ny nz`, whitespace separated;
//! blank lines and lines starting with `#` are skipped.

use nsr_sdf::Vec3;

use super::{DataErrorKind, PointCloud};

/// Parse `.xyz` text into a checked cloud.
pub fn parse(text: &str) -> Result<PointCloud, DataErrorKind> {
    let (mut points, mut normals) = (Vec::new(), Vec::new());
    let mut columns = None;
    for (no, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let vals: Vec<f32> = line
            .split_whitespace()
            .map(|t| {
                t.parse::<f32>()
                    .map_err(|_| DataErrorKind::Malformed(format!("line {}: '{t}' is not a number", no + 1)))
            })
            .collect::<Result<_, _>>()?;
        if vals.len() != 3 && vals.len() != 6 {
            return Err(DataErrorKind::Malformed(format!("line {}: {} numbers (expected 3 or 6)", no + 1, vals.len())));
        }
        match columns {
            None => columns = Some(vals.len()),
            Some(c) if c != vals.len() => {
                return Err(DataErrorKind::Malformed(format!(
                    "line {}: {} numbers where earlier lines have {c}",
                    no + 1,
                    vals.len()
                )));
            }
            _ => {}
        }
        points.push(Vec3::new(vals[0], vals[1], vals[2]));
        if vals.len() == 6 {
            normals.push(Vec3::new(vals[3], vals[4], vals[5]));
        }
    }
    PointCloud::new(points, (columns == Some(6)).then_some(normals))
}
