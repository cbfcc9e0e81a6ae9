use crate::{Aabb, Points, Sdf, Vec3};

/// A sphere: `|p - c| - r`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: Vec3,
    /// Radius (> 0).
    pub radius: f32,
}

impl Sphere {
    /// A sphere of `radius` around `center`.
    pub fn new(center: Vec3, radius: f32) -> Self {
        Self { center, radius }
    }
}

#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn sphere_batch(c: [f32; 3], r: f32, x: &[f32], y: &[f32], z: &[f32], out: &mut [f32]) {
    let n = out.len();
    let (x, y, z) = (&x[..n], &y[..n], &z[..n]);
    for i in 0..n {
        let (dx, dy, dz) = (x[i] - c[0], y[i] - c[1], z[i] - c[2]);
        out[i] = (dx * dx + dy * dy + dz * dz).sqrt() - r;
    }
}

impl Sdf for Sphere {
    fn distance(&self, p: Vec3) -> f32 {
        (p - self.center).norm() - self.radius
    }

    /// `(p - c) / |p - c|`; at the centre, where every direction is a gradient, +x.
    fn gradient(&self, p: Vec3) -> Vec3 {
        let d = p - self.center;
        let n = d.norm();
        if n > 0.0 { d / n } else { Vec3::x() }
    }

    fn bounds(&self) -> Aabb {
        Aabb::new(self.center.add_scalar(-self.radius), self.center.add_scalar(self.radius))
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        assert_eq!(p.len(), out.len(), "distance_batch: output length differs from the batch");
        sphere_batch(self.center.into(), self.radius, p.x, p.y, p.z, out);
    }
}
