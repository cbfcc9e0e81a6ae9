use crate::kernel::{Kernel, kernel_batch};
use crate::{Aabb, Error, Mat3, Points, Result, Sdf, Vec3};

/// A half-space: `n . p - offset` for a unit normal `n`, so the solid is `n . p <= offset`. Exact.
/// Its bounds are infinite, except that an axis-aligned normal leaves one side finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit outward normal.
    pub normal: Vec3,
    /// Signed distance of the plane from the origin along the normal.
    pub offset: f32,
}

impl Plane {
    /// A plane (the normal is normalised); panics on a zero or non-finite normal (see [`Plane::try_new`]).
    pub fn new(normal: Vec3, offset: f32) -> Self {
        Self::try_new(normal, offset).unwrap_or_else(|e| panic!("Plane::new: {e}"))
    }

    /// A plane, or an error naming the bad parameter.
    pub fn try_new(normal: Vec3, offset: f32) -> Result<Self> {
        let l = normal.norm();
        if !(l.is_finite() && l > 0.0) {
            return Err(Error::InvalidParameter { name: "normal", requirement: "non-zero and finite", value: l });
        }
        if !offset.is_finite() {
            return Err(Error::InvalidParameter { name: "offset", requirement: "finite", value: offset });
        }
        Ok(Self { normal: normal / l, offset })
    }

    /// The half-space's box for normal `n`: finite on one side only when `n` is a coordinate axis.
    fn half_space_bounds(n: Vec3, offset: f32) -> Aabb {
        let mut b = Aabb::infinite();
        for i in 0..3 {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            if n[j] == 0.0 && n[k] == 0.0 {
                if n[i] > 0.0 {
                    b.max[i] = offset / n[i];
                } else {
                    b.min[i] = offset / n[i];
                }
            }
        }
        b
    }

    /// Box after the rotation `m` (the normal turns, the offset stays).
    pub(crate) fn rotated_bounds(&self, m: &Mat3) -> Aabb {
        Self::half_space_bounds(m * self.normal, self.offset)
    }
}

impl Kernel for Plane {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        let n = self.normal;
        n.x * x + n.y * y + n.z * z - self.offset
    }
}

impl Sdf for Plane {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        if p.iter().any(|c| c.is_nan()) { Vec3::repeat(f32::NAN) } else { self.normal }
    }

    fn bounds(&self) -> Aabb {
        Self::half_space_bounds(self.normal, self.offset)
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        kernel_batch(self, p, out);
    }
}
