use nsr_sdf::Vec3;
use rand::Rng;

use super::{MeshError, Result};

/// An indexed triangle mesh: shared vertices, one unit normal per vertex, triangles wound
/// counter-clockwise seen from outside (the right-hand normal points out of the solid).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub vertices: Vec<Vec3>,
    /// Unit normal per vertex (same length as `vertices`).
    pub normals: Vec<Vec3>,
    /// Vertex indices of each triangle.
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// A mesh from parts, checked: normals match vertices one to one, indices are in range and
    /// every coordinate is finite.
    pub fn new(vertices: Vec<Vec3>, normals: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<Self> {
        if normals.len() != vertices.len() {
            return Err(MeshError::Invalid(format!("{} normals for {} vertices", normals.len(), vertices.len())));
        }
        if let Some(t) = triangles.iter().position(|t| t.iter().any(|&i| i as usize >= vertices.len())) {
            return Err(MeshError::Invalid(format!(
                "triangle {t} {:?} names a vertex past {}",
                triangles[t],
                vertices.len()
            )));
        }
        if let Some(v) = vertices.iter().chain(&normals).position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(MeshError::Invalid(format!("non-finite coordinate in vertex or normal {v}")));
        }
        Ok(Self { vertices, normals, triangles })
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// True when the mesh has no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The three corners of triangle `t`.
    pub fn corners(&self, t: usize) -> [Vec3; 3] {
        self.triangles[t].map(|i| self.vertices[i as usize])
    }

    /// Area of triangle `t`.
    pub fn triangle_area(&self, t: usize) -> f32 {
        let [a, b, c] = self.corners(t);
        0.5 * (b - a).cross(&(c - a)).norm()
    }

    /// Total surface area, summed in f64 so a million small triangles lose nothing.
    pub fn area(&self) -> f64 {
        (0..self.len()).map(|t| self.triangle_area(t) as f64).sum()
    }

    /// Signed enclosed volume (divergence theorem: sum of `a . (b x c) / 6`). Positive for a closed
    /// mesh wound outward; only meaningful when the mesh is closed.
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize].cast::<f64>());
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// `n` points drawn uniformly by area on the surface: a triangle is chosen with probability
    /// proportional to its area, then a point uniformly inside it. Deterministic for a given rng state.
    pub fn sample_surface<R: Rng + ?Sized>(&self, n: usize, rng: &mut R) -> Result<Vec<Vec3>> {
        let mut cdf = Vec::with_capacity(self.len());
        let mut total = 0.0f64;
        for t in 0..self.len() {
            total += self.triangle_area(t) as f64;
            cdf.push(total);
        }
        if total <= 0.0 || !total.is_finite() {
            return Err(MeshError::ZeroArea { triangles: self.len() });
        }
        Ok((0..n)
            .map(|_| {
                let r = rng.random::<f64>() * total;
                // First triangle whose cumulative area exceeds r; zero-area triangles are never chosen.
                let t = cdf.partition_point(|&c| c <= r).min(cdf.len() - 1);
                let [a, b, c] = self.corners(t);
                let (mut u, mut v) = (rng.random::<f32>(), rng.random::<f32>());
                // Reflect the unit square's upper half onto the lower triangle: uniform barycentrics.
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                a + (b - a) * u + (c - a) * v
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    /// Two triangles: a unit right triangle in z = 0 and one three times as large in z = 1.
    fn two() -> Mesh {
        let v = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(3.0, 0.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        ];
        Mesh::new(v, vec![Vec3::z(); 6], vec![[0, 1, 2], [3, 4, 5]]).unwrap()
    }

    #[test]
    fn area_and_validation() {
        let m = two();
        assert!((m.area() - 2.0).abs() < 1e-12);
        assert!(Mesh::new(vec![Vec3::zeros()], vec![], vec![]).is_err());
        assert!(Mesh::new(vec![Vec3::zeros()], vec![Vec3::z()], vec![[0, 0, 1]]).is_err());
        assert!(Mesh::new(vec![Vec3::new(f32::NAN, 0.0, 0.0)], vec![Vec3::z()], vec![]).is_err());
    }

    #[test]
    fn sampling_is_area_weighted_inside_triangles_and_seeded() {
        let m = two();
        let n = 20_000;
        let s = m.sample_surface(n, &mut StdRng::seed_from_u64(7)).unwrap();
        assert_eq!(s, m.sample_surface(n, &mut StdRng::seed_from_u64(7)).unwrap());
        let upper = s.iter().filter(|p| p.z == 1.0).count();
        assert!(s.iter().all(|p| p.x >= 0.0 && p.y >= 0.0 && (p.z == 0.0 || p.z == 1.0)));
        assert!(s.iter().all(|p| if p.z == 0.0 { p.x + p.y <= 1.0 + 1e-6 } else { p.x / 3.0 + p.y <= 1.0 + 1e-6 }));
        // Upper triangle holds 3/4 of the area: binomial sd = sqrt(n p (1-p)) ~ 61; allow 5 sd.
        let expect = 0.75 * n as f64;
        assert!((upper as f64 - expect).abs() < 5.0 * (n as f64 * 0.75 * 0.25).sqrt(), "{upper}");
        // Uniform within the lower triangle: mean at the centroid (1/3, 1/3); sd of x is
        // sqrt(1/18) ~ 0.236, so 5 standard errors over ~5000 samples is ~0.017.
        let lower: Vec<_> = s.iter().filter(|p| p.z == 0.0).collect();
        let mx = lower.iter().map(|p| p.x as f64).sum::<f64>() / lower.len() as f64;
        assert!((mx - 1.0 / 3.0).abs() < 5.0 * 0.236 / (lower.len() as f64).sqrt(), "{mx}");
    }

    #[test]
    fn zero_area_mesh_cannot_be_sampled() {
        let m = Mesh::new(vec![Vec3::zeros(); 3], vec![Vec3::z(); 3], vec![[0, 1, 2]]).unwrap();
        assert!(matches!(m.sample_surface(3, &mut StdRng::seed_from_u64(1)), Err(MeshError::ZeroArea { .. })));
    }
}
