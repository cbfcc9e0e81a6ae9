use crate::{Aabb, Points, Sdf, Vec3};

/// A torus around the z axis: `|(|p.xy| - R, p.z)| - r` for major radius R and minor radius r.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Torus {
    /// Centre.
    pub center: Vec3,
    /// Distance from the centre to the tube's centre line.
    pub major: f32,
    /// Radius of the tube.
    pub minor: f32,
}

impl Torus {
    /// A torus around the z axis through `center`.
    pub fn new(center: Vec3, major: f32, minor: f32) -> Self {
        Self { center, major, minor }
    }
}

#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn torus_batch(c: [f32; 3], big_r: f32, r: f32, x: &[f32], y: &[f32], z: &[f32], out: &mut [f32]) {
    let n = out.len();
    let (x, y, z) = (&x[..n], &y[..n], &z[..n]);
    for i in 0..n {
        let (dx, dy, dz) = (x[i] - c[0], y[i] - c[1], z[i] - c[2]);
        let q = (dx * dx + dy * dy).sqrt() - big_r;
        out[i] = (q * q + dz * dz).sqrt() - r;
    }
}

impl Sdf for Torus {
    fn distance(&self, p: Vec3) -> f32 {
        let d = p - self.center;
        let q = d.xy().norm() - self.major;
        (q * q + d.z * d.z).sqrt() - self.minor
    }

    /// The unit vector from the nearest point of the tube's centre line to `p`.
    fn gradient(&self, p: Vec3) -> Vec3 {
        let d = p - self.center;
        let rho = d.xy().norm();
        // On the z axis every radial direction is nearest; pick +x.
        let (ux, uy) = if rho > 0.0 { (d.x / rho, d.y / rho) } else { (1.0, 0.0) };
        let q = rho - self.major;
        let len = (q * q + d.z * d.z).sqrt();
        if len > 0.0 { Vec3::new(q * ux, q * uy, d.z) / len } else { Vec3::z() }
    }

    fn bounds(&self) -> Aabb {
        let e = Vec3::new(self.major + self.minor, self.major + self.minor, self.minor);
        Aabb::new(self.center - e, self.center + e)
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        assert_eq!(p.len(), out.len(), "distance_batch: output length differs from the batch");
        torus_batch(self.center.into(), self.major, self.minor, p.x, p.y, p.z, out);
    }
}
