use crate::error::{finite, positive};
use crate::kernel::{Kernel, kernel_batch, len3, unit_or};
use crate::{Aabb, Mat3, Points, Result, Sdf, Vec3};

/// A capsule: every point within `radius` of the segment `a`-`b`. Exact (distance to a segment
/// minus the radius). `a == b` is allowed and gives a sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    /// One end of the axis segment.
    pub a: Vec3,
    /// The other end.
    pub b: Vec3,
    /// Radius (> 0).
    pub radius: f32,
}

impl Capsule {
    /// A capsule; panics on bad parameters (see [`Capsule::try_new`]).
    pub fn new(a: Vec3, b: Vec3, radius: f32) -> Self {
        Self::try_new(a, b, radius).unwrap_or_else(|e| panic!("Capsule::new: {e}"))
    }

    /// A capsule, or an error naming the bad parameter.
    pub fn try_new(a: Vec3, b: Vec3, radius: f32) -> Result<Self> {
        Ok(Self { a: finite("a", a)?, b: finite("b", b)?, radius: positive("radius", radius)? })
    }

    /// Exact box after the rotation `m`: the rotated end points grown by the radius.
    pub(crate) fn rotated_bounds(&self, m: &Mat3) -> Aabb {
        Aabb::from_points([m * self.a, m * self.b]).padded(self.radius)
    }

    /// Parameter in `[0, 1]` of the segment point nearest to the offset `(px, py, pz) = p - a`.
    #[inline(always)]
    fn nearest_t(&self, px: f32, py: f32, pz: f32) -> f32 {
        let (ex, ey, ez) = (self.b.x - self.a.x, self.b.y - self.a.y, self.b.z - self.a.z);
        let ee = ex * ex + ey * ey + ez * ez;
        let t = (px * ex + py * ey + pz * ez) / ee;
        // ee == 0 (a sphere) gives NaN or inf here; the select below sends that case to 0.
        let t = t.clamp(0.0, 1.0);
        if ee > 0.0 { t } else { 0.0 }
    }
}

impl Kernel for Capsule {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        let (px, py, pz) = (x - self.a.x, y - self.a.y, z - self.a.z);
        let t = self.nearest_t(px, py, pz);
        let (ex, ey, ez) = (self.b.x - self.a.x, self.b.y - self.a.y, self.b.z - self.a.z);
        len3(px - t * ex, py - t * ey, pz - t * ez) - self.radius
    }
}

impl Sdf for Capsule {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }

    /// The unit vector from the nearest axis point to `p`; on the axis, any direction
    /// perpendicular to it.
    fn gradient(&self, p: Vec3) -> Vec3 {
        let d = p - self.a;
        let e = self.b - self.a;
        let t = self.nearest_t(d.x, d.y, d.z);
        let perp = if e.x.abs() < 0.9 * e.norm() { Vec3::x() } else { Vec3::y() };
        let fallback = unit_or(perp - e * (perp.dot(&e) / e.norm_squared().max(f32::MIN_POSITIVE)), Vec3::x());
        unit_or(d - e * t, fallback)
    }

    fn bounds(&self) -> Aabb {
        Aabb::from_points([self.a, self.b]).padded(self.radius)
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        kernel_batch(self, p, out);
    }
}
