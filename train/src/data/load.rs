use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use super::{DataErrorKind, PointCloud, Result, npy, npz, ply, xyz};

/// How to read a point-cloud file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoadOptions {
    /// The array holding the points in an `.npz` archive (the assignment's is `verts`).
    pub npz_key: String,
    /// An array of per-point normals in an `.npz` archive, if the cloud has one.
    pub npz_normals_key: Option<String>,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self { npz_key: "verts".into(), npz_normals_key: None }
    }
}

/// Read a point cloud, choosing the format by extension (`.npz`, `.npy`, `.ply`, `.xyz`), and
/// validate it: nonempty, finite, normals one per point. Errors name the file and the problem in one line.
pub fn load_point_cloud(path: &Path, options: &LoadOptions) -> Result<PointCloud> {
    read(path, options).map_err(|k| k.at(path))
}

fn read(path: &Path, options: &LoadOptions) -> std::result::Result<PointCloud, DataErrorKind> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("npz") => {
            let open = || File::open(path).map(BufReader::new);
            let points = npz::read_points(open()?, &options.npz_key)?;
            let normals = match &options.npz_normals_key {
                Some(k) => Some(npz::read_points(open()?, k)?),
                None => None,
            };
            PointCloud::new(points, normals)
        }
        Some("npy") => PointCloud::new(npy::parse_points(&std::fs::read(path)?)?, None),
        Some("ply") => ply::parse(&std::fs::read(path)?),
        Some("xyz") => {
            let bytes = std::fs::read(path)?;
            let text =
                std::str::from_utf8(&bytes).map_err(|_| DataErrorKind::Malformed("xyz file is not text".into()))?;
            xyz::parse(text)
        }
        _ => Err(DataErrorKind::UnknownFormat),
    }
}
