use crate::error::{finite, positive};
use crate::kernel::{GradKernel, Kernel, kernel_batch, kernel_normal, len3, normal_kernel_batch, unit_or};
use crate::{Aabb, Mat3, Points, Result, Sdf, Vec3};

/// A sphere: `|p - c| - r`. Exact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: Vec3,
    /// Radius (> 0).
    pub radius: f32,
}

impl Sphere {
    /// A sphere of `radius` around `center`; panics on a radius that is not > 0 (see [`Sphere::try_new`]).
    pub fn new(center: Vec3, radius: f32) -> Self {
        Self::try_new(center, radius).unwrap_or_else(|e| panic!("Sphere::new: {e}"))
    }

    /// A sphere, or an error naming the bad parameter.
    pub fn try_new(center: Vec3, radius: f32) -> Result<Self> {
        Ok(Self { center: finite("center", center)?, radius: positive("radius", radius)? })
    }

    /// Exact box of the sphere after the rotation `m` about the origin.
    pub(crate) fn rotated_bounds(&self, m: &Mat3) -> Aabb {
        Aabb::around(m * self.center, Vec3::repeat(self.radius))
    }
}

impl Kernel for Sphere {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        len3(x - self.center.x, y - self.center.y, z - self.center.z) - self.radius
    }
}

impl Sdf for Sphere {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }

    /// `(p - c) / |p - c|`; at the centre, where every direction is a gradient, +x.
    fn gradient(&self, p: Vec3) -> Vec3 {
        unit_or(p - self.center, Vec3::x())
    }

    fn bounds(&self) -> Aabb {
        Aabb::around(self.center, Vec3::repeat(self.radius))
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

impl GradKernel for Sphere {
    /// `p - c` (zero at the centre, where the scalar path picks a direction).
    #[inline(always)]
    fn grad(&self, x: f32, y: f32, z: f32) -> [f32; 3] {
        [x - self.center.x, y - self.center.y, z - self.center.z]
    }
}
