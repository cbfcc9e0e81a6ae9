//! The `transforms_<split>.json` of a NeRF-synthetic dataset: the horizontal field of view and, per frame, an image
//! path and a camera-to-world pose, checked before any image is touched so a bad pose is reported against its frame.

use std::path::Path;

use nalgebra::{Matrix3, Matrix4};
use nsr_render::Camera;
use serde::Deserialize;

use super::PosedOptions;
use crate::data::{DataErrorKind, Result as DataResult};

/// The parts of the file the loader uses, checked.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Transforms {
    /// Horizontal field of view in radians, in (0, pi).
    pub camera_angle_x: f32,
    /// The frames in file order.
    pub frames: Vec<Frame>,
}

/// One frame: where its image is (relative to the dataset folder, maybe without extension) and its pose.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Frame {
    /// `file_path` as written in the file (empty when absent and [`FilePaths::Optional`]).
    pub file_path: String,
    /// Camera-to-world, OpenGL convention (the camera looks along -z, y up, x right).
    pub c2w: Matrix4<f32>,
}

// Every key optional here so that an absent one gets its own message instead of serde's "missing field".
// Other keys (`rotation`, `fl_x`, ...) are ignored.
#[derive(Deserialize)]
struct RawFile {
    camera_angle_x: Option<f64>,
    frames: Option<Vec<RawFrame>>,
}

#[derive(Deserialize)]
struct RawFrame {
    file_path: Option<String>,
    transform_matrix: Option<Vec<Vec<f64>>>,
}

/// Whether every frame must name its image: to load the images, or only the poses (to render them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FilePaths {
    /// A frame without `file_path` is an error.
    Required,
    /// A frame may omit it.
    Optional,
}

impl Transforms {
    /// The camera of frame `frame` for a `width x height` image ([`Camera::from_nerf`]).
    pub(crate) fn camera(&self, frame: usize, width: usize, height: usize) -> Result<Camera, DataErrorKind> {
        Camera::from_nerf(&self.frames[frame].c2w, self.camera_angle_x, width, height)
            .map_err(|e| DataErrorKind::Frame { frame, problem: e.to_string() })
    }
}

/// The camera of every frame of the transforms file `json` at `image_size`, in file order, reading no image (a
/// frame's `file_path` may be absent): the poses [`super::PosedDataset::load`] would give its views. Errors name
/// `json`, as the loader's do.
pub fn load_cameras(json: &Path, image_size: [usize; 2]) -> DataResult<Vec<Camera>> {
    let at_json = |kind: DataErrorKind| kind.at(json);
    PosedOptions { image_size, ..PosedOptions::default() }.check().map_err(at_json)?;
    let bytes = std::fs::read(json).map_err(|e| at_json(e.into()))?;
    let transforms = parse(&bytes, FilePaths::Optional).map_err(at_json)?;
    let [width, height] = image_size;
    (0..transforms.frames.len()).map(|i| transforms.camera(i, width, height).map_err(at_json)).collect()
}

/// Parse and check the JSON text of a transforms file.
pub(crate) fn parse(bytes: &[u8], file_paths: FilePaths) -> Result<Transforms, DataErrorKind> {
    let raw: RawFile = serde_json::from_slice(bytes).map_err(|e| DataErrorKind::Json(e.to_string()))?;
    let angle = raw.camera_angle_x.ok_or(DataErrorKind::MissingField("camera_angle_x"))?;
    // Checked as the f32 the camera will use: an f64 just below pi can round up to pi.
    let camera_angle_x = angle as f32;
    if !(camera_angle_x.is_finite() && camera_angle_x > 0.0 && camera_angle_x < std::f32::consts::PI) {
        return Err(DataErrorKind::CameraAngle(angle));
    }
    let raw_frames = raw.frames.ok_or(DataErrorKind::MissingField("frames"))?;
    if raw_frames.is_empty() {
        return Err(DataErrorKind::NoFrames);
    }
    let frames = raw_frames
        .into_iter()
        .enumerate()
        .map(|(frame, f)| {
            let problem = |problem: String| DataErrorKind::Frame { frame, problem };
            let file_path = match (f.file_path, file_paths) {
                (Some(p), _) => p,
                (None, FilePaths::Optional) => String::new(),
                (None, FilePaths::Required) => return Err(problem("missing `file_path`".into())),
            };
            let rows = f.transform_matrix.ok_or_else(|| problem("missing `transform_matrix`".into()))?;
            let c2w = pose(&rows).map_err(|p| problem(format!("transform_matrix {p}")))?;
            Ok(Frame { file_path, c2w })
        })
        .collect::<Result<_, DataErrorKind>>()?;
    Ok(Transforms { camera_angle_x, frames })
}

/// Tolerance on the last row `0 0 0 1`: the files store f32 poses printed in decimal, so exact values are expected,
/// and 1e-4 forgives a writer that rounded to four or five places without accepting a projective matrix.
const LAST_ROW_TOLERANCE: f32 = 1e-4;

/// A 4x4 rigid-ish pose from rows, or what is wrong with it (the text follows "transform_matrix ").
fn pose(rows: &[Vec<f64>]) -> Result<Matrix4<f32>, String> {
    let cols = rows.first().map_or(0, Vec::len);
    if rows.len() != 4 || rows.iter().any(|r| r.len() != 4) {
        let shape = if rows.iter().all(|r| r.len() == cols) {
            format!("{}x{cols}", rows.len())
        } else {
            format!("{} rows of lengths {:?}", rows.len(), rows.iter().map(Vec::len).collect::<Vec<_>>())
        };
        return Err(format!("is {shape}, expected 4x4"));
    }
    let m = Matrix4::from_fn(|r, c| rows[r][c] as f32);
    if let Some(k) = m.transpose().iter().position(|v| !v.is_finite()) {
        let (r, c) = (k / 4, k % 4);
        return Err(format!("entry ({r}, {c}) = {:e} is not finite as f32", rows[r][c]));
    }
    let last = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)]];
    if last.iter().zip([0.0, 0.0, 0.0, 1.0]).any(|(v, e)| (v - e).abs() > LAST_ROW_TOLERANCE) {
        return Err(format!("last row is {last:?}, expected [0, 0, 0, 1]"));
    }
    // The same threshold as `Camera::from_nerf`, so a pose accepted here is accepted there; a rotation has |det| = 1.
    let det = Matrix3::from_fn(|r, c| m[(r, c)]).determinant();
    if det.abs() < 1e-6 {
        return Err(format!("rotation part is not invertible (determinant {det})"));
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    const POSE: &str = "[[1,0,0,0],[0,1,0,0],[0,0,1,4],[0,0,0,1]]";

    #[test]
    fn reads_poses_row_major_and_ignores_other_keys() {
        let json = format!(
            r#"{{"camera_angle_x": 0.5, "extra": 1, "frames": [{{"file_path": "./train/r_0", "rotation": 0.1,
                "transform_matrix": [[0,0,1,4],[1,0,0,5],[0,1,0,6],[0,0,0,1]]}}, {{"file_path": "b", "transform_matrix": {POSE}}}]}}"#
        );
        let t = parse(json.as_bytes(), FilePaths::Required).unwrap();
        assert_eq!(t.camera_angle_x, 0.5);
        assert_eq!(t.frames.len(), 2);
        assert_eq!(t.frames[0].file_path, "./train/r_0");
        // Row-major in the file: the translation is the last column.
        assert_eq!((t.frames[0].c2w[(0, 3)], t.frames[0].c2w[(1, 3)], t.frames[0].c2w[(2, 3)]), (4.0, 5.0, 6.0));
        assert_eq!(t.frames[0].c2w[(1, 0)], 1.0);
    }

    #[test]
    fn last_row_within_tolerance_is_accepted() {
        // A writer that rounded to five places: inside the 1e-4 tolerance.
        let json = br#"{"camera_angle_x": 0.7, "frames": [{"file_path": "a",
            "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,4],[0.00005,0,0,0.99995]]}]}"#;
        assert!(parse(json, FilePaths::Required).is_ok());
    }
}
