use nsr_render::mesh::Mesh;
use nsr_sdf::Vec3;
use rayon::prelude::*;

use super::KdTree;

/// Distances from points to a triangle mesh, without the floor of a point sampling of it: the nearest vertex by
/// a k-d tree, then the exact distance to each triangle around that vertex and around the vertices of those
/// triangles (two rings). That is exact wherever the nearest triangle has a vertex within two rings of the
/// nearest vertex, which holds on marching-cubes meshes at the distances they are measured at (a grid cell or
/// less); anywhere else it is an upper bound.
pub struct MeshDistance<'a> {
    mesh: &'a Mesh,
    tree: KdTree,
    /// The triangles around each vertex.
    around: Vec<Vec<u32>>,
}

impl<'a> MeshDistance<'a> {
    /// The distance queries of `mesh`.
    pub fn new(mesh: &'a Mesh) -> Self {
        let mut around = vec![Vec::new(); mesh.vertices.len()];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for &v in tri {
                around[v as usize].push(t as u32);
            }
        }
        Self { mesh, tree: KdTree::new(&mesh.vertices), around }
    }

    /// The distance from `q` to the mesh (infinite for a mesh without vertices).
    pub fn distance(&self, q: Vec3) -> f32 {
        let Some((v, _)) = self.tree.nearest(q) else { return f32::INFINITY };
        let mut best = f32::INFINITY;
        for &t in &self.around[v] {
            for &w in &self.mesh.triangles[t as usize] {
                for &s in &self.around[w as usize] {
                    let [a, b, c] = self.mesh.corners(s as usize);
                    best = best.min(point_triangle(q, a, b, c));
                }
            }
        }
        best
    }

    /// The mean distance from `points` to the mesh, summed in f64 in order (the same for any thread count).
    pub fn mean(&self, points: &[Vec3]) -> f64 {
        let d: Vec<f32> = points.par_iter().map(|&q| self.distance(q)).collect();
        d.iter().map(|&v| v as f64).sum::<f64>() / d.len().max(1) as f64
    }
}

/// The distance from `p` to the triangle `(a, b, c)`: its closest point found by the Voronoi regions of the
/// corners, edges and face (Ericson, *Real-Time Collision Detection*, 5.1.5).
pub fn point_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f32 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.norm();
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return bp.norm();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (p - (a + ab * (d1 / (d1 - d3)))).norm();
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return cp.norm();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (p - (a + ac * (d2 / (d2 - d6)))).norm();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return (p - (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))))).norm();
    }
    let denom = va + vb + vc;
    if denom.abs() < f32::MIN_POSITIVE {
        // A degenerate (zero-area) triangle: its corners bound the distance.
        return ap.norm().min(bp.norm()).min(cp.norm());
    }
    let (v, w) = (vb / denom, vc / denom);
    (p - (a + ab * v + ac * w)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_region_of_a_triangle_gives_its_distance() {
        let (a, b, c) = (Vec3::zeros(), Vec3::x(), Vec3::y());
        // Above the face, beyond a corner, beyond each edge (worked by hand).
        let cases = [
            (Vec3::new(0.25, 0.25, 2.0), 2.0),
            (Vec3::new(-1.0, -1.0, 0.0), 2f32.sqrt()),
            (Vec3::new(2.0, 0.0, 0.0), 1.0),
            (Vec3::new(0.5, -1.0, 1.0), 2f32.sqrt()),
            (Vec3::new(-3.0, 0.5, 0.0), 3.0),
            (Vec3::new(1.0, 1.0, 0.0), 0.5f32.sqrt()),
        ];
        for (p, want) in cases {
            let got = point_triangle(p, a, b, c);
            assert!((got - want).abs() < 1e-6, "{p:?}: {got} vs {want}");
        }
    }

    #[test]
    fn a_point_on_the_mesh_is_at_zero_and_off_it_at_its_height() {
        // Two triangles of the unit square in z = 0.
        let mesh = Mesh::new(
            vec![Vec3::zeros(), Vec3::x(), Vec3::new(1.0, 1.0, 0.0), Vec3::y()],
            vec![Vec3::z(); 4],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let m = MeshDistance::new(&mesh);
        assert!(m.distance(Vec3::new(0.3, 0.6, 0.0)) < 1e-7);
        assert!((m.distance(Vec3::new(0.7, 0.2, -0.4)) - 0.4).abs() < 1e-6);
        assert!((m.mean(&[Vec3::new(0.5, 0.5, 1.0), Vec3::new(2.0, 0.5, 0.0)]) - 1.0).abs() < 1e-6);
    }
}
