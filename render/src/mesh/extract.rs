use nsr_sdf::{Aabb, Points, Sdf, Vec3};
use rayon::prelude::*;

use super::tables::{EDGES, case_table, corner_offset};
use super::{Mesh, MeshError, Result};

/// No vertex on this edge.
const NONE: u32 = u32::MAX;

/// Points per `distance_batch` call: large enough that a network's batched evaluation is
/// efficient, small enough that a slab splits across threads.
const BATCH: usize = 4096;

/// Marching-cubes settings: a regular grid of `resolution` samples per axis spanning `bounds`,
/// and the iso level whose surface is extracted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarchingCubes {
    /// Samples per axis (cells per axis is one fewer). At least 2.
    pub resolution: usize,
    /// The sampled box; the surface is cut open where it leaves it.
    pub bounds: Aabb,
    /// The iso value (0 for the zero level set of a signed distance).
    pub level: f32,
}

impl MarchingCubes {
    /// The zero level set sampled at `resolution` points per axis over `bounds`.
    pub fn new(resolution: usize, bounds: Aabb) -> Self {
        Self { resolution, bounds, level: 0.0 }
    }

    /// Extract the surface at another iso value.
    pub fn with_level(self, level: f32) -> Self {
        Self { level, ..self }
    }

    /// Grid spacing per axis.
    pub fn spacing(&self) -> Vec3 {
        (self.bounds.max - self.bounds.min) / (self.resolution.max(2) - 1) as f32
    }

    fn validate(&self) -> Result<()> {
        let n = self.resolution;
        if n < 2 {
            return Err(MeshError::Resolution(n));
        }
        // Up to 3 n^3 edge vertices must fit a 32-bit (and PLY int) index.
        if (n as u128).pow(3) * 3 >= i32::MAX as u128 {
            return Err(MeshError::TooLarge(n));
        }
        let b = self.bounds;
        if !b.is_finite() || (0..3).any(|i| b.min[i] >= b.max[i]) {
            return Err(MeshError::Bounds { min: b.min.into(), max: b.max.into() });
        }
        Ok(())
    }

    /// Extract the mesh of `sdf`'s level set.
    ///
    /// The field is evaluated one z-slab of `resolution^2` samples at a time with
    /// [`Sdf::distance_batch`] (in parallel), so memory is O(resolution^2) beside the output mesh.
    /// Each grid edge that the surface crosses gets one vertex, shared by the four cells around it,
    /// so the mesh is indexed and closed wherever the surface stays inside the bounds. Vertex normals
    /// are the field's normals at the vertices ([`Sdf::normal_batch`]).
    pub fn extract<S: Sdf + ?Sized>(&self, sdf: &S) -> Result<Mesh> {
        self.validate()?;
        let n = self.resolution;
        let (lo, h) = (self.bounds.min, self.spacing());
        let coord = |axis: usize, i: usize| {
            // The last sample lands exactly on max, not on min + (n-1) h with rounding error.
            if i + 1 == n { self.bounds.max[axis] } else { lo[axis] + h[axis] * i as f32 }
        };
        let xs: Vec<f32> = (0..n * n).map(|k| coord(0, k % n)).collect();
        let ys: Vec<f32> = (0..n * n).map(|k| coord(1, k / n)).collect();
        let mut zs = vec![0.0f32; n * n];

        let mut eval = |k: usize, out: &mut Vec<f32>| -> Result<()> {
            zs.fill(coord(2, k));
            out.resize(n * n, 0.0);
            out.par_chunks_mut(BATCH)
                .zip(xs.par_chunks(BATCH))
                .zip(ys.par_chunks(BATCH))
                .zip(zs.par_chunks(BATCH))
                .for_each(|(((o, x), y), z)| sdf.distance_batch(Points::new(x, y, z), o));
            if let Some(i) = out.iter().position(|v| !v.is_finite()) {
                return Err(MeshError::NonFinite { value: out[i], x: xs[i], y: ys[i], z: coord(2, k) });
            }
            out.iter_mut().for_each(|v| *v -= self.level);
            Ok(())
        };

        let mut vertices: Vec<Vec3> = Vec::new();
        let mut triangles: Vec<[u32; 3]> = Vec::new();
        let (mut v0, mut v1) = (Vec::new(), Vec::new());
        let mut bottom = Layer::new(n);
        let mut top = Layer::new(n);
        let mut ze = vec![NONE; n * n];

        eval(0, &mut v0)?;
        bottom.fill(&v0, n, coord(2, 0), &xs, &ys, &mut vertices);
        for k in 0..n - 1 {
            eval(k + 1, &mut v1)?;
            top.fill(&v1, n, coord(2, k + 1), &xs, &ys, &mut vertices);
            // Vertical edges between the two slabs.
            let (z0, z1) = (coord(2, k), coord(2, k + 1));
            let found: Vec<(usize, Vec3)> = (0..n * n)
                .into_par_iter()
                .filter_map(|p| crossing(v0[p], v1[p]).map(|t| (p, Vec3::new(xs[p], ys[p], z0 + t * (z1 - z0)))))
                .collect();
            ze.fill(NONE);
            for (p, pos) in found {
                ze[p] = vertices.len() as u32;
                vertices.push(pos);
            }
            let rows: Vec<Vec<[u32; 3]>> =
                (0..n - 1).into_par_iter().map(|j| cell_row(j, n, [&v0, &v1], [&bottom, &top], &ze)).collect();
            rows.into_iter().for_each(|r| triangles.extend(r));
            std::mem::swap(&mut v0, &mut v1);
            std::mem::swap(&mut bottom, &mut top);
        }

        let normals = vertex_normals(sdf, &vertices, &triangles);
        Mesh::new(vertices, normals, triangles)
    }
}

/// Where along an edge from value `a` to `b` (both relative to the level) the surface crosses, or
/// `None` when both ends are on the same side. "Inside" is strictly below the level.
fn crossing(a: f32, b: f32) -> Option<f32> {
    ((a < 0.0) != (b < 0.0)).then(|| {
        // One value < 0 <= the other, so a - b is nonzero and t lies in [0, 1].
        (a / (a - b)).clamp(0.0, 1.0)
    })
}

/// Vertex indices on the x- and y-directed edges of one z-slab.
struct Layer {
    /// `x[j * (n - 1) + i]`: edge from sample (i, j) to (i + 1, j).
    x: Vec<u32>,
    /// `y[j * n + i]`: edge from sample (i, j) to (i, j + 1).
    y: Vec<u32>,
}

impl Layer {
    fn new(n: usize) -> Self {
        Self { x: vec![NONE; (n - 1) * n], y: vec![NONE; n * (n - 1)] }
    }

    /// Find this slab's in-plane crossings (in parallel) and number them in a fixed order, so the
    /// mesh does not depend on the thread count.
    fn fill(&mut self, v: &[f32], n: usize, z: f32, xs: &[f32], ys: &[f32], vertices: &mut Vec<Vec3>) {
        let xf: Vec<(usize, Vec3)> = (0..(n - 1) * n)
            .into_par_iter()
            .filter_map(|e| {
                let p = (e / (n - 1)) * n + e % (n - 1);
                crossing(v[p], v[p + 1]).map(|t| (e, Vec3::new(xs[p] + t * (xs[p + 1] - xs[p]), ys[p], z)))
            })
            .collect();
        let yf: Vec<(usize, Vec3)> = (0..n * (n - 1))
            .into_par_iter()
            .filter_map(|p| crossing(v[p], v[p + n]).map(|t| (p, Vec3::new(xs[p], ys[p] + t * (ys[p + n] - ys[p]), z))))
            .collect();
        self.x.fill(NONE);
        self.y.fill(NONE);
        for (e, pos) in xf {
            self.x[e] = vertices.len() as u32;
            vertices.push(pos);
        }
        for (e, pos) in yf {
            self.y[e] = vertices.len() as u32;
            vertices.push(pos);
        }
    }
}

/// Triangles of the cells in row `j` between two slabs.
fn cell_row(j: usize, n: usize, v: [&[f32]; 2], layers: [&Layer; 2], ze: &[u32]) -> Vec<[u32; 3]> {
    let table = case_table();
    let mut out = Vec::new();
    for i in 0..n - 1 {
        let mut case = 0u8;
        for c in 0..8u8 {
            let [dx, dy, dz] = corner_offset(c);
            if v[dz][(j + dy) * n + i + dx] < 0.0 {
                case |= 1 << c;
            }
        }
        if case == 0 || case == 255 {
            continue;
        }
        let vertex = |e: u8| {
            let (s, axis) = EDGES[e as usize];
            let [dx, dy, dz] = corner_offset(s);
            let (ii, jj) = (i + dx, j + dy);
            let idx = match axis {
                0 => layers[dz].x[jj * (n - 1) + ii],
                1 => layers[dz].y[jj * n + ii],
                _ => ze[jj * n + ii],
            };
            debug_assert_ne!(idx, NONE, "a crossing edge of the case has a vertex");
            idx
        };
        out.extend(table.triangles(case).iter().map(|t| t.map(vertex)));
    }
    out
}

/// Unit normals from the field; where its gradient vanishes, the area-weighted normal of the
/// triangles around the vertex instead (and +z when even that is zero), so none is NaN.
fn vertex_normals<S: Sdf + ?Sized>(sdf: &S, vertices: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let (x, y, z): (Vec<f32>, Vec<f32>, Vec<f32>) = (
        vertices.iter().map(|p| p.x).collect(),
        vertices.iter().map(|p| p.y).collect(),
        vertices.iter().map(|p| p.z).collect(),
    );
    let mut normals = vec![Vec3::zeros(); vertices.len()];
    normals
        .par_chunks_mut(BATCH)
        .zip(x.par_chunks(BATCH))
        .zip(y.par_chunks(BATCH))
        .zip(z.par_chunks(BATCH))
        .for_each(|(((o, x), y), z)| sdf.normal_batch(Points::new(x, y, z), o));
    let bad = |n: &Vec3| !(n.norm() > 0.5 && n.iter().all(|c| c.is_finite()));
    if normals.iter().any(bad) {
        let mut face = vec![Vec3::zeros(); vertices.len()];
        for t in triangles {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let area_n = (b - a).cross(&(c - a));
            t.iter().for_each(|&i| face[i as usize] += area_n);
        }
        for (n, f) in normals.iter_mut().zip(face) {
            if bad(n) {
                let len = f.norm();
                *n = if len > 0.0 && len.is_finite() { f / len } else { Vec3::z() };
            }
        }
    }
    normals
}
