use super::cuboid::{box_eval, box_gradient};
use crate::error::{finite, positive, positive_vec};
use crate::kernel::{Kernel, kernel_batch};
use crate::{Aabb, Error, Mat3, Points, Result, Sdf, Vec3};

/// A box with rounded edges and corners: the box `center ± (half_extents - radius)` grown by
/// `radius`, so the outer size is still `half_extents`. Exact (an offset of an exact field).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoundedBox {
    /// Centre.
    pub center: Vec3,
    /// Half the outer side lengths (each > 0).
    pub half_extents: Vec3,
    /// Rounding radius, `0 < radius <= min(half_extents)`.
    pub radius: f32,
}

impl RoundedBox {
    /// A rounded box; panics on bad parameters (see [`RoundedBox::try_new`]).
    pub fn new(center: Vec3, half_extents: Vec3, radius: f32) -> Self {
        Self::try_new(center, half_extents, radius).unwrap_or_else(|e| panic!("RoundedBox::new: {e}"))
    }

    /// A rounded box, or an error naming the bad parameter.
    pub fn try_new(center: Vec3, half_extents: Vec3, radius: f32) -> Result<Self> {
        let half_extents = positive_vec("half_extents", half_extents)?;
        let radius = positive("radius", radius)?;
        if radius > half_extents.min() {
            return Err(Error::InvalidParameter {
                name: "radius",
                requirement: "<= the smallest half extent",
                value: radius,
            });
        }
        Ok(Self { center: finite("center", center)?, half_extents, radius })
    }

    fn inner(&self) -> Vec3 {
        self.half_extents.add_scalar(-self.radius)
    }

    /// Exact box after the rotation `m`: the rotated inner box grown by the radius.
    pub(crate) fn rotated_bounds(&self, m: &Mat3) -> Aabb {
        let inner = Aabb::around(self.center, self.inner());
        Aabb::from_points(inner.corners().iter().map(|c| m * c)).padded(self.radius)
    }
}

impl Kernel for RoundedBox {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        let c = self.center;
        let b = self.inner();
        box_eval((x - c.x).abs() - b.x, (y - c.y).abs() - b.y, (z - c.z).abs() - b.z) - self.radius
    }
}

impl Sdf for RoundedBox {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        let d = p - self.center;
        box_gradient(d, d.abs() - self.inner())
    }

    fn bounds(&self) -> Aabb {
        Aabb::around(self.center, self.half_extents)
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        kernel_batch(self, p, out);
    }
}
