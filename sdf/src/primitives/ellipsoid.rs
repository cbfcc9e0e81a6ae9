use crate::error::{finite, positive_vec};
use crate::kernel::{Kernel, kernel_batch, len3, unit_or};
use crate::{Aabb, Mat3, Points, Result, Sdf, Vec3};

/// An axis-aligned ellipsoid with semi-axes `radii` about `center`. Its exact distance has no
/// closed form, so this is a **bound**:
///
/// `f(p) = max(r_min (|q / r| - 1), |q| - r_max)` with `q = p - c`.
///
/// Both terms are 1-Lipschitz (`|grad|q/r|| <= 1 / r_min`) and zero on or inside the surface
/// where the other is, so `f` is 1-Lipschitz ([`Sdf::lipschitz`] = 1), zero exactly on the
/// surface, and `|f|` never exceeds the true distance: a sphere tracer may step by `f` unchanged.
/// It is exact when all radii are equal and underestimates by up to the ratio `r_max / r_min` otherwise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid {
    /// Centre.
    pub center: Vec3,
    /// Semi-axis lengths along x, y, z (each > 0).
    pub radii: Vec3,
}

impl Ellipsoid {
    /// An ellipsoid; panics on radii that are not > 0 (see [`Ellipsoid::try_new`]).
    pub fn new(center: Vec3, radii: Vec3) -> Self {
        Self::try_new(center, radii).unwrap_or_else(|e| panic!("Ellipsoid::new: {e}"))
    }

    /// An ellipsoid, or an error naming the bad parameter.
    pub fn try_new(center: Vec3, radii: Vec3) -> Result<Self> {
        Ok(Self { center: finite("center", center)?, radii: positive_vec("radii", radii)? })
    }

    /// Exact box of the ellipsoid with radii `radii` after the rotation `m`:
    /// half extent `sqrt(sum_j (m_ij r_j)^2)` on axis i.
    pub(crate) fn rotated_ellipsoid_bounds(m: &Mat3, center: Vec3, radii: Vec3) -> Aabb {
        let half = Vec3::from_fn(|i, _| m.row(i).transpose().component_mul(&radii).norm());
        Aabb::around(m * center, half)
    }

    /// Exact box after the rotation `m`.
    pub(crate) fn rotated_bounds(&self, m: &Mat3) -> Aabb {
        Self::rotated_ellipsoid_bounds(m, self.center, self.radii)
    }

    /// Box holding `f <= level` after the rotation `m`: `f <= level` needs both
    /// `|q / r| <= 1 + level / r_min` (a grown ellipsoid) and `|q| <= r_max + level` (a ball).
    pub(crate) fn rotated_sublevel_bounds(&self, m: &Mat3, level: f32) -> Aabb {
        let level = level.max(0.0);
        let grown = Self::rotated_ellipsoid_bounds(m, self.center, self.radii * (1.0 + level / self.radii.min()));
        let ball = Aabb::around(m * self.center, Vec3::repeat(self.radii.max() + level));
        grown.intersection(&ball)
    }

    /// A box `B` with `f >= B.signed_distance` everywhere after the rotation `m`, for BVH pruning:
    /// the ball of radius `r_max` (since `f >= |q| - r_max`), not the tight box, because `f`
    /// underestimates the distance to the tight box.
    pub(crate) fn rotated_prune_bounds(&self, m: &Mat3) -> Aabb {
        Aabb::around(m * self.center, Vec3::repeat(self.radii.max()))
    }
}

impl Kernel for Ellipsoid {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        let (qx, qy, qz) = (x - self.center.x, y - self.center.y, z - self.center.z);
        let (r, rmin, rmax) = (self.radii, self.radii.min(), self.radii.max());
        let scaled = rmin * (len3(qx / r.x, qy / r.y, qz / r.z) - 1.0);
        let ball = len3(qx, qy, qz) - rmax;
        // `max` would drop a NaN; the select keeps it.
        if scaled >= ball || scaled.is_nan() { scaled } else { ball }
    }
}

impl Sdf for Ellipsoid {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }

    /// Gradient of the active term; at the centre, the axis of the smallest radius.
    fn gradient(&self, p: Vec3) -> Vec3 {
        let q = p - self.center;
        if q.iter().any(|c| c.is_nan()) {
            return Vec3::repeat(f32::NAN);
        }
        let (r, rmin, rmax) = (self.radii, self.radii.min(), self.radii.max());
        let k = q.component_div(&r);
        let scaled = rmin * (k.norm() - 1.0);
        let ball = q.norm() - rmax;
        let mut axis = Vec3::zeros();
        axis[r.imin()] = 1.0;
        if scaled >= ball {
            let g = k.component_div(&r) * rmin;
            let kn = k.norm();
            if kn > 0.0 && kn.is_finite() { g / kn } else { unit_or(g, axis) }
        } else {
            unit_or(q, axis)
        }
    }

    fn bounds(&self) -> Aabb {
        Aabb::around(self.center, self.radii)
    }

    fn sublevel_bounds(&self, level: f32) -> Aabb {
        self.rotated_sublevel_bounds(&Mat3::identity(), level)
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        kernel_batch(self, p, out);
    }
}
