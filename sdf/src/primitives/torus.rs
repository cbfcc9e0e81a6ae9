use crate::error::{finite, positive};
use crate::kernel::{GradKernel, Kernel, hypot2, kernel_batch, kernel_normal, len2, normal_kernel_batch, unit_or};
use crate::{Aabb, Error, Mat3, Points, Result, Sdf, Vec3};

/// A torus around the z axis: `|(|p.xy| - R, p.z)| - r` for major radius R and minor radius r. Exact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Torus {
    /// Centre.
    pub center: Vec3,
    /// Distance from the centre to the tube's centre line (> 0).
    pub major: f32,
    /// Radius of the tube (> 0). Below `major` the field is exact; above it (a self-intersecting
    /// "spindle" torus) it stays exact outside and is a conservative 1-Lipschitz bound inside.
    pub minor: f32,
}

impl Torus {
    /// A torus around the z axis through `center`; panics on bad radii (see [`Torus::try_new`]).
    pub fn new(center: Vec3, major: f32, minor: f32) -> Self {
        Self::try_new(center, major, minor).unwrap_or_else(|e| panic!("Torus::new: {e}"))
    }

    /// A torus, or an error naming the bad parameter.
    pub fn try_new(center: Vec3, major: f32, minor: f32) -> Result<Self> {
        let t = Self {
            center: finite("center", center)?,
            major: positive("major radius", major)?,
            minor: positive("minor radius", minor)?,
        };
        if !(t.major + t.minor).is_finite() {
            return Err(Error::InvalidParameter {
                name: "major radius",
                requirement: "finite with minor radius",
                value: major,
            });
        }
        Ok(t)
    }

    /// Exact box after the rotation `m`: the centre circle (normal `n = m e_z`) reaches
    /// `R sqrt(1 - n_i^2)` along axis i, and the tube adds `r`.
    pub(crate) fn rotated_bounds(&self, m: &Mat3) -> Aabb {
        let n = m.column(2);
        let half = Vec3::from_fn(|i, _| self.major * (1.0 - n[i] * n[i]).max(0.0).sqrt() + self.minor);
        Aabb::around(m * self.center, half)
    }
}

impl Kernel for Torus {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        let (dx, dy, dz) = (x - self.center.x, y - self.center.y, z - self.center.z);
        len2(len2(dx, dy) - self.major, dz) - self.minor
    }
}

impl Sdf for Torus {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }

    /// The unit vector from the nearest point of the tube's centre line to `p`.
    fn gradient(&self, p: Vec3) -> Vec3 {
        let d = p - self.center;
        let rho = hypot2(d.x, d.y); // no overflow for huge coordinates
        // On the z axis every radial direction is nearest; pick +x.
        let (ux, uy) = if rho > 0.0 { (d.x / rho, d.y / rho) } else { (1.0, 0.0) };
        let q = rho - self.major;
        unit_or(Vec3::new(q * ux, q * uy, d.z), Vec3::z())
    }

    fn bounds(&self) -> Aabb {
        let e = Vec3::new(self.major + self.minor, self.major + self.minor, self.minor);
        Aabb::around(self.center, e)
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        kernel_batch(self, p, out);
    }

    fn normal(&self, p: Vec3) -> Vec3 {
        kernel_normal(self, p)
    }

    fn normal_batch(&self, p: Points<'_>, out: &mut [Vec3]) {
        normal_kernel_batch(self, p, out);
    }
}

impl GradKernel for Torus {
    /// `(q x / rho, q y / rho, z)` with `rho = |p.xy|`, `q = rho - R`: NaN on the z axis, where the scalar
    /// path picks a direction.
    #[inline(always)]
    fn grad(&self, x: f32, y: f32, z: f32) -> [f32; 3] {
        let (dx, dy, dz) = (x - self.center.x, y - self.center.y, z - self.center.z);
        let rho = (dx * dx + dy * dy).sqrt();
        let s = (rho - self.major) / rho;
        [dx * s, dy * s, dz]
    }
}
