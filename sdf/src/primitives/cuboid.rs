use crate::error::{finite, positive_vec};
use crate::kernel::{Kernel, kernel_batch};
use crate::{Aabb, Mat3, Points, Result, Sdf, Vec3};

/// An axis-aligned box (the "box" primitive; `Box` is taken by Rust): `center ± half_extents`. Exact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    /// Centre.
    pub center: Vec3,
    /// Half the side lengths (each > 0).
    pub half_extents: Vec3,
}

impl Cuboid {
    /// A box; panics on half extents that are not > 0 (see [`Cuboid::try_new`]).
    pub fn new(center: Vec3, half_extents: Vec3) -> Self {
        Self::try_new(center, half_extents).unwrap_or_else(|e| panic!("Cuboid::new: {e}"))
    }

    /// A box, or an error naming the bad parameter.
    pub fn try_new(center: Vec3, half_extents: Vec3) -> Result<Self> {
        Ok(Self { center: finite("center", center)?, half_extents: positive_vec("half_extents", half_extents)? })
    }

    /// Exact box after the rotation `m`: the rotated corners.
    pub(crate) fn rotated_bounds(&self, m: &Mat3) -> Aabb {
        Aabb::from_points(self.bounds().corners().iter().map(|c| m * c))
    }
}

/// Signed distance to the origin-centred box with half extents `b`, from `q = |p| - b`:
/// the length of the positive part outside, the largest (negative) component inside.
/// `max`/`min` drop NaN, so a NaN input is passed through explicitly (`q >= -b`, so the sum
/// is NaN only for a NaN input, never for infinite coordinates).
#[inline(always)]
pub(crate) fn box_eval(qx: f32, qy: f32, qz: f32) -> f32 {
    let (ox, oy, oz) = (qx.max(0.0), qy.max(0.0), qz.max(0.0));
    let d = (ox * ox + oy * oy + oz * oz).sqrt() + qx.max(qy).max(qz).min(0.0);
    if (qx + qy + qz).is_nan() { f32::NAN } else { d }
}

/// Gradient of [`box_eval`] at the offset `d = p - centre` with `q = |d| - b`: outside, the unit
/// vector from the nearest box point; inside, the outward normal of the nearest face (the first
/// such axis on a tie, which is a valid subgradient on the medial planes).
pub(crate) fn box_gradient(d: Vec3, q: Vec3) -> Vec3 {
    let s = d.map(|c| if c < 0.0 { -1.0 } else { 1.0 });
    if q.iter().any(|c| c.is_nan()) {
        return Vec3::repeat(f32::NAN);
    }
    if q.max() > 0.0 {
        let o = q.sup(&Vec3::zeros()).component_mul(&s);
        crate::kernel::unit_or(o, Vec3::x())
    } else {
        let i = q.imax();
        let mut g = Vec3::zeros();
        g[i] = s[i];
        g
    }
}

impl Kernel for Cuboid {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        let (c, b) = (self.center, self.half_extents);
        box_eval((x - c.x).abs() - b.x, (y - c.y).abs() - b.y, (z - c.z).abs() - b.z)
    }
}

impl Sdf for Cuboid {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        let d = p - self.center;
        box_gradient(d, d.abs() - self.half_extents)
    }

    fn bounds(&self) -> Aabb {
        Aabb::around(self.center, self.half_extents)
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        kernel_batch(self, p, out);
    }
}
