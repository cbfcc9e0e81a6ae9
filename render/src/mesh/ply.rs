use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use super::{Mesh, MeshError, Result};

/// PLY encoding. Binary is about a third of the size and what large meshes should use; ASCII is
/// for reading by eye and for tools that only parse text.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PlyFormat {
    /// `binary_little_endian 1.0`.
    #[default]
    BinaryLittleEndian,
    /// `ascii 1.0`.
    Ascii,
}

/// Write `mesh` as PLY: vertices with `x y z nx ny nz` floats, faces as `list uchar int
/// vertex_indices` (the layout MeshLab, Blender and trimesh read).
pub fn write_ply<W: Write>(mesh: &Mesh, mut w: W, format: PlyFormat) -> std::io::Result<()> {
    if mesh.vertices.len() > i32::MAX as usize {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, "too many vertices for PLY int indices"));
    }
    let name = match format {
        PlyFormat::BinaryLittleEndian => "binary_little_endian",
        PlyFormat::Ascii => "ascii",
    };
    write!(
        w,
        "ply\nformat {name} 1.0\ncomment written by nsr\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        mesh.vertices.len(),
        mesh.triangles.len()
    )?;
    let vn = mesh.vertices.iter().zip(&mesh.normals);
    match format {
        PlyFormat::BinaryLittleEndian => {
            for (p, n) in vn {
                for c in p.iter().chain(n.iter()) {
                    w.write_all(&c.to_le_bytes())?;
                }
            }
            for t in &mesh.triangles {
                w.write_all(&[3u8])?;
                for &i in t {
                    w.write_all(&(i as i32).to_le_bytes())?;
                }
            }
        }
        PlyFormat::Ascii => {
            // `{}` prints the shortest decimal that reads back to the same f32.
            for (p, n) in vn {
                writeln!(w, "{} {} {} {} {} {}", p.x, p.y, p.z, n.x, n.y, n.z)?;
            }
            for t in &mesh.triangles {
                writeln!(w, "3 {} {} {}", t[0], t[1], t[2])?;
            }
        }
    }
    w.flush()
}

/// Write `mesh` to the file at `path` (created or replaced).
pub fn save_ply(mesh: &Mesh, path: &Path, format: PlyFormat) -> Result<()> {
    let io = |source| MeshError::Io { path: path.to_path_buf(), source };
    let file = File::create(path).map_err(io)?;
    write_ply(mesh, BufWriter::new(file), format).map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_sdf::Vec3;

    fn tri() -> Mesh {
        let v = vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.5, 0.0, 0.0), Vec3::new(0.0, -2.25, 0.1)];
        Mesh::new(v, vec![Vec3::z(); 3], vec![[0, 1, 2]]).unwrap()
    }

    #[test]
    fn ascii_layout() {
        let mut buf = Vec::new();
        write_ply(&tri(), &mut buf, PlyFormat::Ascii).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let body: Vec<&str> = text.split("end_header\n").nth(1).unwrap().lines().collect();
        assert!(text.starts_with("ply\nformat ascii 1.0\n"));
        assert!(text.contains("element vertex 3\n") && text.contains("element face 1\n"));
        assert_eq!(body, ["0 0 0 0 0 1", "1.5 0 0 0 0 1", "0 -2.25 0.1 0 0 1", "3 0 1 2"]);
    }

    #[test]
    fn binary_layout() {
        let mut buf = Vec::new();
        write_ply(&tri(), &mut buf, PlyFormat::BinaryLittleEndian).unwrap();
        let split = buf.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        let body = &buf[split..];
        // 3 vertices x 6 floats x 4 bytes, then one face: a count byte and three 4-byte ints.
        assert_eq!(body.len(), 3 * 6 * 4 + 1 + 3 * 4);
        assert_eq!(f32::from_le_bytes(body[24..28].try_into().unwrap()), 1.5);
        assert_eq!(body[72], 3);
        assert_eq!(i32::from_le_bytes(body[81..85].try_into().unwrap()), 2);
    }
}
