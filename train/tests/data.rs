//! Point-cloud loading on the real bunny and on small files written here, good and malformed.
mod common;

use std::io::Write;
use std::path::{Path, PathBuf};

use nsr_render::mesh::{MarchingCubes, PlyFormat, save_ply};
use nsr_sdf::{Aabb, Vec3, primitives::Sphere};
use nsr_train::data::{DataErrorKind, LoadOptions, PointCloud, load_point_cloud, npy::encode_points};
use zip::write::SimpleFileOptions;

fn load(path: &Path) -> nsr_train::data::Result<PointCloud> {
    load_point_cloud(path, &LoadOptions::default())
}

/// Write an npz holding `arrays` (name, npy bytes) with the given compression.
fn write_npz(path: &Path, arrays: &[(&str, Vec<u8>)], method: zip::CompressionMethod) {
    let mut z = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    for (name, bytes) in arrays {
        z.start_file(format!("{name}.npy"), SimpleFileOptions::default().compression_method(method)).unwrap();
        z.write_all(bytes).unwrap();
    }
    z.finish().unwrap();
}

fn pts(n: usize) -> Vec<Vec3> {
    (0..n).map(|i| Vec3::new(i as f32, 2.0 * i as f32 - 1.0, 0.5)).collect()
}

/// An npy header with any descr and shape, followed by `data`.
fn raw_npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    let h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}\n");
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((h.len() as u16).to_le_bytes());
    out.extend(h.as_bytes());
    out.extend(data);
    out
}

/// Asserts the error is one line that names the file, and returns its kind.
fn fails(path: &Path, opts: &LoadOptions) -> DataErrorKind {
    let err = load_point_cloud(path, opts).unwrap_err();
    let msg = err.to_string();
    assert!(!msg.contains('\n'), "one line: {msg}");
    assert!(msg.starts_with(&path.display().to_string()), "names the file: {msg}");
    err.kind
}

#[test]
fn bunny_loads_splits_and_centres() {
    let Some(dir) = common::data_dir("bunny_loads_splits_and_centres") else { return };
    let cloud = load(&dir.join("bunny_pointcloud.npz")).unwrap();
    // SPEC section 3: key verts, 10000 x 3 float32.
    assert_eq!(cloud.len(), 10_000);
    assert!(cloud.normals.is_none());
    let (mut train, held) = cloud.split_even_odd();
    assert_eq!((train.len(), held.len()), (5000, 5000));
    assert_eq!((train.points[1], held.points[1]), (cloud.points[2], cloud.points[3]));
    let mean = train.centre();
    // The mean after centring is zero to f32 rounding of coordinates of size ~0.1 (ulp ~1e-8).
    assert!(train.mean().norm() < 1e-6 && mean.norm() > 0.0);
    assert!((train.points[0] + mean - cloud.points[0]).norm() < 1e-6);
    let e = fails(&dir.join("bunny_pointcloud.npz"), &LoadOptions { npz_key: "points".into(), npz_normals_key: None });
    assert!(matches!(&e, DataErrorKind::MissingKey { available, .. } if available == "verts"), "{e}");
}

#[test]
fn npz_stored_and_deflated_with_normals() {
    let dir = tempfile::tempdir().unwrap();
    for (name, method) in [("s.npz", zip::CompressionMethod::Stored), ("d.npz", zip::CompressionMethod::Deflated)] {
        let path = dir.path().join(name);
        let normals: Vec<Vec3> = (0..5).map(|_| Vec3::new(0.0, 0.0, 2.0)).collect();
        write_npz(&path, &[("verts", encode_points(&pts(5))), ("normals", encode_points(&normals))], method);
        assert_eq!(load(&path).unwrap().points, pts(5));
        let opts = LoadOptions { npz_key: "verts".into(), npz_normals_key: Some("normals".into()) };
        let c = load_point_cloud(&path, &opts).unwrap();
        assert_eq!(c.normals.unwrap()[3], Vec3::z(), "normals are made unit length");
    }
}

#[test]
fn malformed_npz_files_say_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let stored = zip::CompressionMethod::Stored;
    let path = |n: &str| dir.path().join(n);
    let opts = LoadOptions::default();

    write_npz(&path("key.npz"), &[("points", encode_points(&pts(3)))], stored);
    assert!(matches!(fails(&path("key.npz"), &opts), DataErrorKind::MissingKey { .. }));

    write_npz(&path("empty.npz"), &[("verts", encode_points(&[]))], stored);
    assert!(matches!(fails(&path("empty.npz"), &opts), DataErrorKind::Empty));

    let mut bad = pts(4);
    bad[2].y = f32::INFINITY;
    write_npz(&path("inf.npz"), &[("verts", encode_points(&bad))], stored);
    assert!(matches!(fails(&path("inf.npz"), &opts), DataErrorKind::NonFinite { index: 2, .. }));

    write_npz(&path("int.npz"), &[("verts", raw_npy("<i8", "(2, 3)", &[0; 48]))], stored);
    assert!(matches!(fails(&path("int.npz"), &opts), DataErrorKind::Dtype(_)));

    write_npz(&path("shape.npz"), &[("verts", raw_npy("<f4", "(3, 2)", &[0; 24]))], stored);
    assert!(matches!(fails(&path("shape.npz"), &opts), DataErrorKind::Shape(_)));

    // The array inside is shorter than its header says.
    write_npz(&path("short.npz"), &[("verts", raw_npy("<f4", "(10, 3)", &[0; 24]))], stored);
    assert!(matches!(fails(&path("short.npz"), &opts), DataErrorKind::Truncated(_)));

    // The archive itself cut in half loses its directory.
    let full = std::fs::read(path("key.npz")).unwrap();
    std::fs::write(path("cut.npz"), &full[..full.len() / 2]).unwrap();
    assert!(matches!(fails(&path("cut.npz"), &opts), DataErrorKind::Malformed(m) if m.contains("truncated")));

    assert!(matches!(fails(&path("absent.npz"), &opts), DataErrorKind::Io(_)));
    std::fs::write(path("cloud.obj"), "v 0 0 0\n").unwrap();
    assert!(matches!(fails(&path("cloud.obj"), &opts), DataErrorKind::UnknownFormat));
}

/// A PLY with a `camera` element before the vertices (skipped), `x y z nx ny nz` plus an extra
/// `uchar red`, and a face list after.
fn ply_bytes(format: &str, points: &[Vec3], normals: &[Vec3]) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment test\nelement camera 1\nproperty float view\nproperty list uchar int ids\n\
         element vertex {}\nproperty float x\nproperty double y\nproperty float z\nproperty uchar red\n\
         property float nx\nproperty float ny\nproperty float nz\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
        points.len()
    )
    .into_bytes();
    let big = format == "binary_big_endian";
    let f = |v: f32| if big { v.to_be_bytes() } else { v.to_le_bytes() };
    let d = |v: f64| if big { v.to_be_bytes() } else { v.to_le_bytes() };
    let i = |v: i32| if big { v.to_be_bytes() } else { v.to_le_bytes() };
    if format == "ascii" {
        out.extend(b"1.5 2 7 8\n");
        for (p, n) in points.iter().zip(normals) {
            out.extend(format!("{} {} {} 255 {} {} {}\n", p.x, p.y as f64, p.z, n.x, n.y, n.z).as_bytes());
        }
        out.extend(b"3 0 1 2\n");
    } else {
        out.extend(f(1.5));
        out.push(2);
        out.extend(i(7));
        out.extend(i(8));
        for (p, n) in points.iter().zip(normals) {
            out.extend(f(p.x));
            out.extend(d(p.y as f64));
            out.extend(f(p.z));
            out.push(255);
            n.iter().for_each(|c| out.extend(f(*c)));
        }
        out.push(3);
        [0, 1, 2].iter().for_each(|&v| out.extend(i(v)));
    }
    out
}

#[test]
fn ply_ascii_and_binary_both_endians() {
    let dir = tempfile::tempdir().unwrap();
    let p = pts(3);
    let n = vec![Vec3::x(), Vec3::y(), Vec3::new(0.0, 0.0, -1.0)];
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        let path = dir.path().join(format!("{format}.ply"));
        std::fs::write(&path, ply_bytes(format, &p, &n)).unwrap();
        let c = load(&path).unwrap();
        assert_eq!((c.points.clone(), c.normals.unwrap()), (p.clone(), n.clone()), "{format}");

        // Cut inside the last vertex.
        let full = ply_bytes(format, &p, &n);
        let cut = if format == "ascii" { full.len() - 20 } else { full.len() - 30 };
        std::fs::write(&path, &full[..cut]).unwrap();
        assert!(matches!(fails(&path, &LoadOptions::default()), DataErrorKind::Truncated(_)), "{format}");
    }
    let path = dir.path().join("noheader.ply");
    std::fs::write(&path, b"ply\nformat ascii 1.0\nelement vertex 1\n").unwrap();
    assert!(matches!(fails(&path, &LoadOptions::default()), DataErrorKind::Truncated(_)));
    std::fs::write(&path, b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n").unwrap();
    assert!(matches!(fails(&path, &LoadOptions::default()), DataErrorKind::Malformed(_)));
    std::fs::write(
        &path,
        b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
    )
    .unwrap();
    assert!(matches!(fails(&path, &LoadOptions::default()), DataErrorKind::Empty));
}

#[test]
fn mesh_ply_from_the_renderer_reads_back_as_its_vertices() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = MarchingCubes::new(12, Aabb::new(Vec3::repeat(-1.5), Vec3::repeat(1.5)))
        .extract(&Sphere::new(Vec3::zeros(), 1.0))
        .unwrap();
    for (name, fmt) in [("b.ply", PlyFormat::BinaryLittleEndian), ("a.ply", PlyFormat::Ascii)] {
        let path: PathBuf = dir.path().join(name);
        save_ply(&mesh, &path, fmt).unwrap();
        let c = load(&path).unwrap();
        assert_eq!(c.points, mesh.vertices, "{name}: shortest round-trip decimals are exact");
        let worst = c.normals.unwrap().iter().zip(&mesh.normals).map(|(a, b)| (a - b).norm()).fold(0.0, f32::max);
        // Re-normalising an already unit f32 vector moves it by a few ulp.
        assert!(worst < 1e-6, "{name}: {worst}");
    }
}

#[test]
fn xyz_three_and_six_columns() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.xyz");
    std::fs::write(&path, "# comment\n0 1 2\n\n3 4 5\n").unwrap();
    assert_eq!(load(&path).unwrap().points, vec![Vec3::new(0.0, 1.0, 2.0), Vec3::new(3.0, 4.0, 5.0)]);
    std::fs::write(&path, "0 1 2 0 0 3\n3 4 5 0 -1 0\n").unwrap();
    assert_eq!(load(&path).unwrap().normals.unwrap(), vec![Vec3::z(), -Vec3::y()]);
    for bad in ["0 1\n", "0 1 2\n0 1 2 3 4 5\n", "0 x 2\n", "0 0 0 0 0 0\n"] {
        std::fs::write(&path, bad).unwrap();
        let kind = fails(&path, &LoadOptions::default());
        assert!(matches!(kind, DataErrorKind::Malformed(_) | DataErrorKind::Normals(_)), "{bad:?}: {kind}");
    }
    std::fs::write(&path, "# nothing\n").unwrap();
    assert!(matches!(fails(&path, &LoadOptions::default()), DataErrorKind::Empty));
}
