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
        let (mut s0, mut s1) = (Vec::new(), Vec::new());
        let mut bottom = Layer::new(n);
        let mut top = Layer::new(n);
        let mut ze = vec![NONE; n * n];

        eval(0, &mut v0)?;
        signs(&v0, &mut s0);
        bottom.fill(&v0, &s0, n, coord(2, 0), &xs, &ys, &mut vertices);
        for k in 0..n - 1 {
            eval(k + 1, &mut v1)?;
            signs(&v1, &mut s1);
            top.fill(&v1, &s1, n, coord(2, k + 1), &xs, &ys, &mut vertices);
            // Vertical edges between the two slabs.
            let (z0, z1) = (coord(2, k), coord(2, k + 1));
            let found = crossings_by_row(n, n, |j, i| {
                let p = j * n + i;
                (s0[p] != s1[p]).then(|| (p, Vec3::new(xs[p], ys[p], z0 + at(v0[p], v1[p]) * (z1 - z0))))
            });
            ze.fill(NONE);
            number(found, &mut ze, &mut vertices);
            let rows: Vec<Vec<[u32; 3]>> =
                (0..n - 1).into_par_iter().map(|j| cell_row(j, n, [&s0, &s1], [&bottom, &top], &ze)).collect();
            rows.into_iter().for_each(|r| triangles.extend(r));
            std::mem::swap(&mut v0, &mut v1);
            std::mem::swap(&mut s0, &mut s1);
            std::mem::swap(&mut bottom, &mut top);
        }

        let normals = vertex_normals(sdf, &vertices, &triangles);
        Mesh::new(vertices, normals, triangles)
    }
}

/// 1 where a sample is inside (strictly below the level), else 0.
fn signs(v: &[f32], out: &mut Vec<u8>) {
    out.clear();
    out.extend(v.iter().map(|&x| (x < 0.0) as u8));
}

/// Where along an edge from value `a` to `b` (relative to the level, on opposite sides) the
/// linear interpolant crosses zero. One value is < 0 <= the other, so `a - b` is nonzero.
fn at(a: f32, b: f32) -> f32 {
    (a / (a - b)).clamp(0.0, 1.0)
}

/// `found(j, i)` over `rows` x `cols`, rows in parallel, kept in row-major order.
fn crossings_by_row<F>(rows: usize, cols: usize, found: F) -> Vec<Vec<(usize, Vec3)>>
where
    F: Fn(usize, usize) -> Option<(usize, Vec3)> + Sync,
{
    (0..rows).into_par_iter().map(|j| (0..cols).filter_map(|i| found(j, i)).collect()).collect()
}

/// Give the found vertices consecutive indices in that order, so the mesh does not depend on the
/// thread count.
fn number(found: Vec<Vec<(usize, Vec3)>>, slots: &mut [u32], vertices: &mut Vec<Vec3>) {
    for (e, pos) in found.into_iter().flatten() {
        slots[e] = vertices.len() as u32;
        vertices.push(pos);
    }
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

    /// Find this slab's in-plane crossings (rows in parallel) and number them.
    #[allow(clippy::too_many_arguments)]
    fn fill(&mut self, v: &[f32], s: &[u8], n: usize, z: f32, xs: &[f32], ys: &[f32], vertices: &mut Vec<Vec3>) {
        let xf = crossings_by_row(n, n - 1, |j, i| {
            let p = j * n + i;
            let pos = || Vec3::new(xs[p] + at(v[p], v[p + 1]) * (xs[p + 1] - xs[p]), ys[p], z);
            (s[p] != s[p + 1]).then(|| (j * (n - 1) + i, pos()))
        });
        let yf = crossings_by_row(n - 1, n, |j, i| {
            let p = j * n + i;
            (s[p] != s[p + n]).then(|| (p, Vec3::new(xs[p], ys[p] + at(v[p], v[p + n]) * (ys[p + n] - ys[p]), z)))
        });
        self.x.fill(NONE);
        self.y.fill(NONE);
        number(xf, &mut self.x, vertices);
        number(yf, &mut self.y, vertices);
    }
}

/// Triangles of the cells in row `j` between two slabs.
fn cell_row(j: usize, n: usize, s: [&[u8]; 2], layers: [&Layer; 2], ze: &[u32]) -> Vec<[u32; 3]> {
    let table = case_table();
    let mut out = Vec::new();
    let (r0, r1) = (j * n, (j + 1) * n);
    // Corner bits of the samples in column i (dx = 0: corners 0, 2, 4, 6); column i + 1 holds the
    // dx = 1 corners (1, 3, 5, 7), the same pattern shifted by one bit.
    let column = |i: usize| s[0][r0 + i] | (s[0][r1 + i] << 2) | (s[1][r0 + i] << 4) | (s[1][r1 + i] << 6);
    let mut left = column(0);
    for i in 0..n - 1 {
        let right = column(i + 1);
        let case = left | (right << 1);
        left = right;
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
